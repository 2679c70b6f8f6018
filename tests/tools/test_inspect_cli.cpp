// End to end: `graincal inspect` on the bench logs, a foreign export with and without
// its mapping, and a batch with one bad file (non-zero exit, one message, a count).
#include <gtest/gtest.h>

#include "tests/tools/run_command.hpp"

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include "tests/test_data.hpp"

namespace {

struct Result {
  int exit_code;
  std::string out;  // stdout and stderr together
};

Result run(const std::string& args) {
  auto r = graincal::testing::run_graincal(args);
  return {r.exit_code, r.output};
}

const std::string kBench = graincal::test::bench_data_dir().string() + "/";
const std::string kForeign = (graincal::test::foreign_data_dir() / "hysitron-steel" / "RobinSteel0000LC.txt").string();

std::size_t count(const std::string& text, const std::string& part) {
  std::size_t n = 0;
  for (std::size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
  return n;
}

std::string all_bench() {
  std::string s;
  for (const char* f : {"LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv", "LBS-T02.csv", "LBS-T05.csv", "LBS-T10.csv"})
    s += " '" + kBench + f + "'";
  return s;
}

}  // namespace

TEST(InspectCli, ReadsAllSixBenchLogsWithTheirPhases) {
  const Result r = run("inspect" + all_bench());
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(count(r.out, "  phases (from arm motion)"), 6u) << r.out;
  EXPECT_EQ(count(r.out, "    approach "), 3u) << r.out;
  EXPECT_EQ(count(r.out, "    load "), 3u) << r.out;
  EXPECT_EQ(count(r.out, "    unload "), 3u) << r.out;
  EXPECT_EQ(count(r.out, "    shear +1 "), 3u) << r.out;
  EXPECT_EQ(count(r.out, "    shear -1 "), 1u) << r.out;  // LBS-T10 reverses
  EXPECT_NE(r.out.find("R1 0.66 mm, R2 0.7 mm"), std::string::npos) << r.out;  // N03, from its sidecar
  EXPECT_NE(r.out.find("noise floor (approach)"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("missing radius"), std::string::npos) << r.out;
}

TEST(InspectCli, JsonHasOneObjectPerLog) {
  const Result r = run("inspect --json '" + kBench + "LBS-T10.csv'");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("\"test\":\"tangential\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"direction\":-1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"sample_rate_Hz\":2.0"), std::string::npos) << r.out;
}

TEST(InspectCli, BatchWithOneBadFileGoesOnAndFailsAtTheEnd) {
  const auto dir = std::filesystem::temp_directory_path() / ("graincal-inspect-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto bad = dir / "bad.csv";
  std::ofstream(bad) << "time_s,normal_disp_um,normal_force_N\n0,0,0\n1,zzz,0\n";
  const Result r = run("inspect '" + kBench + "LBS-N01.csv' '" + bad.string() + "' '" + kBench + "LBS-T02.csv'");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_EQ(count(r.out, bad.string() + ":3:3: "), 1u) << r.out;
  EXPECT_NE(r.out.find("1 of 3 files rejected"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("LBS-T02"), std::string::npos) << r.out;  // the batch went on
  std::filesystem::remove_all(dir);
}

TEST(CorpusInspectCli, ForeignExportNeedsItsMappingAndMissingRadiiWarn) {
  GRAINCAL_REQUIRE_FOREIGN(kForeign);
  const Result refused = run("inspect '" + kForeign + "'");
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.out.find("--column normal_force="), std::string::npos) << refused.out;
  const Result read = run(
      "inspect --column normal_disp=Depth:nm --column normal_force=Load:uN --column time=Time:s "
      "--skip-lines 3 --encoding latin1 --test normal '" + kForeign + "'");
  EXPECT_EQ(read.exit_code, 0) << read.out;
  EXPECT_NE(read.out.find("rows: 5304"), std::string::npos) << read.out;
  EXPECT_NE(read.out.find("warning: missing radius"), std::string::npos) << read.out;
}

// Issues 16 and 18: the command line around the reader.

TEST(InspectCli, RepeatedOptionsBeforeTheLogLeaveItAsTheLog) {
  const std::string log = "'" + kBench + "LBS-N01.csv'";
  const Result meta = run("inspect --meta a=1 --meta b=2 " + log + " --json");
  EXPECT_EQ(meta.exit_code, 0) << meta.out;
  EXPECT_NE(meta.out.find("LBS-N01"), std::string::npos) << meta.out;
  // (CLI11 leaves a last argument to a required positional; an option after the log did not.)
  const Result columns = run("inspect --column time=time_s --column normal_force=normal_force_N " + log + " --json");
  EXPECT_EQ(columns.exit_code, 0) << columns.out;
  EXPECT_NE(columns.out.find("\"phases_from\":\"arm motion\""), std::string::npos) << columns.out;
  // The report's case: fit with the log between repeated --meta and --out.
  const auto dir = std::filesystem::temp_directory_path() / ("graincal-inspect-meta-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const Result fit = run("fit --meta a=1 --meta b=2 " + log + " --out '" + dir.string() + "'");
  EXPECT_EQ(fit.out.find("logs is required"), std::string::npos) << fit.out;
  EXPECT_EQ(fit.exit_code, 0) << fit.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "LBS-N01.fit.json")) << fit.out;
  std::filesystem::remove_all(dir);
}

TEST(InspectCli, NegativeSkipLinesIsRefusedNamingTheOption) {
  const Result r = run("inspect --skip-lines -1 '" + kBench + "LBS-N01.csv'");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("--skip-lines"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("'-1' is not a number of lines; expected a whole number, 0 or more"), std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("18446744073709551615"), std::string::npos) << r.out;
}

TEST(InspectCli, DirectoryIsSaidToBeADirectory) {
  const auto dir = std::filesystem::temp_directory_path() / ("graincal-inspect-dir-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const Result r = run("inspect '" + dir.string() + "'");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find(dir.string() + ":0:0: is a directory, not a log file"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("bad_alloc"), std::string::npos) << r.out;
  std::filesystem::remove_all(dir);
}

TEST(InspectCli, ShowsTheUnitTheReaderAssumed) {
  const auto dir = std::filesystem::temp_directory_path() / ("graincal-inspect-unit-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto log = dir / "unitless.csv";
  std::ofstream(log) << "time_s,dn,normal_force_N,tangential_disp_um,tangential_force_N\n0,0,0,0,0\n1,1,1,0,0\n";
  const Result r = run("inspect '" + log.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("  warning: " + log.string() + ":1:8: column 'dn' names no unit; read as um"),
            std::string::npos)
      << r.out;
  std::filesystem::remove_all(dir);
}
