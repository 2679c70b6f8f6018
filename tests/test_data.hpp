#pragma once
// Where the tests find their data.
//  - tests/data/ (in the repository): the bench logs and their truth, DEM states. Always
//    present; a test that needs them never skips.
//  - data/foreign/ of the shared folder (GRAINCAL_SHARED_DIR, beside the repository, not in it: the records' licences are
//    not the project's): real instrument records. Tests that read them belong to the
//    `corpus` group (test suites named Corpus*, labelled `corpus` by tests/CMakeLists.txt)
//    and skip visibly, saying what is missing, when the folder is absent.
//  - peer engines (lmp, liggghts, yade, mpirun): tests that run them skip with the reason
//    when one is missing, unless GRAINCAL_REQUIRE_PEERS is set (./tools/check sets it,
//    after tools/setup installed them): then a missing peer is a failure.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace graincal::test {

inline std::filesystem::path test_data_dir() { return GRAINCAL_TEST_DATA_DIR; }
inline std::filesystem::path bench_data_dir() { return test_data_dir() / "bench"; }
inline std::string bench_log(const std::string& name) { return (bench_data_dir() / name).string(); }

inline std::filesystem::path foreign_data_dir() {
  return std::filesystem::path(GRAINCAL_SHARED_DIR) / "data" / "foreign";
}

// Empty when the record is there; otherwise the one line that says what is missing.
inline std::string missing_foreign_record(const std::filesystem::path& record) {
  if (std::filesystem::exists(record)) return {};
  return "corpus: " + record.string() +
         " is absent (the foreign records stay in the shared folder beside the clone; "
         "their licences keep them out of the repository)";
}

inline bool peers_required() {
  const char* v = std::getenv("GRAINCAL_REQUIRE_PEERS");
  return v != nullptr && *v != '\0' && std::string(v) != "0";
}

// Empty when `program` is on PATH.
inline std::string missing_peer(const std::string& program) {
  const std::string probe = "command -v '" + program + "' >/dev/null 2>&1";
  if (std::system(probe.c_str()) == 0) return {};
  return "peer: `" + program + "` is not on PATH (tools/setup installs it)";
}

}  // namespace graincal::test

// Skips the test (visibly, with the reason) when a foreign record is absent.
#define GRAINCAL_REQUIRE_FOREIGN(record)                                              \
  do {                                                                                \
    const std::string graincal_missing_ = ::graincal::test::missing_foreign_record(record); \
    if (!graincal_missing_.empty()) GTEST_SKIP() << graincal_missing_;                \
  } while (0)

// A missing peer engine: a failure under ./tools/check (GRAINCAL_REQUIRE_PEERS), a visible
// skip with the reason elsewhere. Never a silent pass.
#define GRAINCAL_REQUIRE_PEER(program)                                                \
  do {                                                                                \
    const std::string graincal_missing_ = ::graincal::test::missing_peer(program);    \
    if (!graincal_missing_.empty()) {                                                 \
      if (::graincal::test::peers_required()) FAIL() << graincal_missing_ << " and GRAINCAL_REQUIRE_PEERS is set"; \
      GTEST_SKIP() << graincal_missing_;                                              \
    }                                                                                 \
  } while (0)
