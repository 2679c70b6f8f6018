#pragma once
// Small helpers for the log-reader tests: a private temp folder and file writing.
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

namespace graincal::test {

inline std::filesystem::path temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("graincal-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::filesystem::path write_file(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  return path;
}

inline std::filesystem::path bench_dir() { return std::filesystem::path(GRAINCAL_TEST_DATA_DIR) / "bench"; }

}  // namespace graincal::test
