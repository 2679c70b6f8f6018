// End to end: one rule for a log that gets no result, in every command that reads logs —
// it counts as rejected, is named with the reason, and the exit code says so (fit, diagnose,
// pipeline); and two logs with one file name, whose outputs would overwrite each other, are
// refused by fit and diagnose before anything is written, naming both.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/test_data.hpp"
#include "tests/tools/run_command.hpp"

namespace fs = std::filesystem;
using graincal::testing::run_graincal;

namespace {

const std::string kBench = graincal::test::bench_data_dir().string() + "/";
const fs::path kExampleLogs = fs::path(GRAINCAL_SOURCE_DIR) / "examples/pipeline/logs";

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("graincal_test_cli_rejected_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A normal test whose force never rises: it has no loading branch to fit or diagnose.
fs::path flat_log(const fs::path& dir) {
  const fs::path p = dir / "flat.csv";
  std::ofstream log(p);
  log << "# graincal-log: 1\n# test: normal\n# radius1_mm: 0.7\n# radius2_mm: 0.7\n# poisson: 0.12\n"
         "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N\n";
  for (int i = 0; i < 300; ++i) log << 0.5 * i << "," << 0.01 * i << ",0,0,0\n";
  return p;
}

nlohmann::json load(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

// Two copies of bench logs under one file name, in two folders.
std::pair<fs::path, fs::path> same_name_logs(const fs::path& d) {
  fs::create_directories(d / "a");
  fs::create_directories(d / "b");
  fs::copy_file(kBench + "LBS-N01.csv", d / "a/test.csv");
  fs::copy_file(kBench + "LBS-N02.csv", d / "b/test.csv");
  return {d / "a/test.csv", d / "b/test.csv"};
}

}  // namespace

TEST(CliRejectedLogs, DiagnoseCountsALogWithNoLoadingBranchAsRejected) {
  const fs::path d = fresh_dir("diagnose_flat");
  const fs::path flat = flat_log(d);
  const auto r = run_graincal("diagnose " + kBench + "LBS-N01.csv " + flat.string() + " --no-plot --out " +
                              (d / "out").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(flat.string() + ":0:0: cannot diagnose: no loading branch"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1 of 2 files rejected"), std::string::npos) << r.output;
  // the other log is diagnosed, and the rejected one's JSON says why (as fit's does)
  EXPECT_TRUE(load(d / "out/LBS-N01.diagnosis.json")["usable"].get<bool>());
  const auto j = load(d / "out/flat.diagnosis.json");
  EXPECT_FALSE(j["usable"].get<bool>());
  EXPECT_NE(j["message"].get<std::string>().find("no loading branch"), std::string::npos) << j["message"];
}

TEST(CliRejectedLogs, FitAndDiagnoseRefuseTwoLogsWithOneFileNameNamingBoth) {
  const fs::path d = fresh_dir("same_name");
  const auto [a, b] = same_name_logs(d);
  for (const std::string command : {"fit", "diagnose --no-plot"}) {
    const fs::path out = d / ("out_" + command.substr(0, 3));
    const auto r = run_graincal(command + " " + a.string() + " " + b.string() + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << command << ":\n" << r.output;
    EXPECT_NE(r.output.find(a.string()), std::string::npos) << command << ":\n" << r.output;
    EXPECT_NE(r.output.find(b.string()), std::string::npos) << command << ":\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << command << ": nothing is written when the names clash";
  }
}

// A pipeline over two good logs and one with no loading branch: the run goes on with the
// good ones, names the bad one on the fit, diagnose and params lines and in pipeline.json,
// and exits 1.
TEST(CliRejectedLogs, PipelineNamesTheLogItLeftOutAndWhyAndExitsNonZero) {
  const fs::path d = fresh_dir("pipeline");
  const fs::path flat = flat_log(d);
  const fs::path cfg = d / "tiny.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kExampleLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kExampleLogs / "tangential/PX-T05.csv").string() << "\", \"" << flat.string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = [100, 200]\nparticles = 200\nseed = 5\nthreads = 1\n"
                     << "max_steps = 60000\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 4\nrough_dem = false\n[uncertainty]\ndraws = 0\n";
  const auto r = run_graincal("pipeline " + cfg.string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  // each stage says in its own words what in the log stopped it: no change of force, no loading
  EXPECT_NE(r.output.find("2 of 3 logs fitted; REJECTED: flat (the normal force never changes"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("2 of 3 logs diagnosed; REJECTED: flat (no loading branch"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("LEFT OUT (no usable fit or diagnosis): flat"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1 of 3 logs rejected (flat)"), std::string::npos) << r.output;
  const auto j = load(d / "out/pipeline.json");
  ASSERT_EQ(j["rejected"].size(), 2u) << j["rejected"].dump(1);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(j["rejected"][k]["log"], "flat");
    EXPECT_EQ(j["rejected"][k]["stage"], k == 0 ? "fit" : "diagnose");
    EXPECT_NE(j["rejected"][k]["reason"].get<std::string>().find(k == 0 ? "never changes" : "no loading branch"),
              std::string::npos) << j["rejected"][k].dump();
  }
  EXPECT_EQ(j["params"]["left_out"], nlohmann::json::array({"flat"}));
}
