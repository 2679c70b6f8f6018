#pragma once
// Small helpers shared by the text writers (engine decks, data files, the commands' JSON).
#include <cstdio>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "data_formats/text/atomic_write.hpp"

namespace graincal::formats {

// %.17g keeps every double exactly (round trip), which a comparison of engines needs.
inline std::string exact_decimal(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The writer streams into the returned file; it is written, atomically, when the writer
// returns (OutputFile), and a failed write throws WriteError naming the file.
inline OutputFile open_for_writing(const std::string& path) { return OutputFile(path); }

// A JSON document as an output file: indented, ending in a newline, written atomically.
inline void write_json_file(const std::filesystem::path& path, const nlohmann::json& j, int indent = 1) {
  write_file_atomically(path, j.dump(indent) + "\n");
}

}  // namespace graincal::formats
