// End to end: `graincal diagnose` on the bench fixtures writes the JSON the schema
// promises and a PNG, and the seed's case (plain Hertz on a log with an asperity layer)
// is traced to the layer; on a log from `graincal simulate-apparatus` with a declared frame
// compliance the compliance is named with the simulator's value inside its interval and
// the error comes down to the noise the simulator drew for that log (computed here from
// the same run's true signals, lib/apparatus/virtual_apparatus.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "data_formats/apparatus_config/apparatus_config_toml.hpp"
#include "data_formats/log/log_reader.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "tests/lib/virtual_log_noise.hpp"
#include "tests/test_data.hpp"

namespace fs = std::filesystem;

namespace {
fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal-diagnose-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
int run(const std::string& args, const fs::path& out) {
  const std::string cmd = std::string(GRAINCAL_EXE) + " diagnose " + args + " --out " + out.string() + " > " +
                          (out / "stdout.txt").string() + " 2>&1";
  return std::system(cmd.c_str());
}
nlohmann::json read(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}
const std::string kBench = graincal::test::bench_data_dir().string() + "/";

using graincal::test::realised_noise_rms_N;
}  // namespace

TEST(DiagnoseCli, WritesTheSchemaForABenchLog) {
  const fs::path out = fresh_dir("schema");
  ASSERT_EQ(run(kBench + "LBS-N01.csv", out), 0) << std::ifstream(out / "stdout.txt").rdbuf();
  const auto j = read(out / "LBS-N01.diagnosis.json");
  for (const char* key : {"steps", "effects_found", "unexplained_structure", "error_before", "error_after", "parameters_before",
                          "parameters_after", "white_rule"})
    EXPECT_TRUE(j.contains(key)) << key;
  ASSERT_FALSE(j["steps"].empty());
  const auto& s0 = j["steps"][0];
  for (const char* key : {"effect_added", "parameters", "rmse_N", "bic", "verdict", "p_value", "tests"}) EXPECT_TRUE(s0.contains(key)) << key;
  const auto& E = j["parameters_after"]["E_Pa"];
  EXPECT_EQ(E["unit"], "Pa");
  EXPECT_EQ(E["ci95"].size(), 2u);
  EXPECT_LT(E["ci95"][0].get<double>(), E["value"].get<double>());
  // truth.json: 62 GPa; the bench log carries no apparatus effect the diagnosis should need
  EXPECT_NEAR(E["value"].get<double>() / 62e9, 1.0, 0.03);
  EXPECT_EQ(j["unexplained_structure"].get<bool>(), j.contains("unexplained_where"));
  // nothing to add on this log: no effect, and then the error after is the base fit's own
  EXPECT_TRUE(j["effects_found"].empty()) << j["effects_found"].dump();
  if (j["effects_found"].empty()) {
    EXPECT_EQ(j["error_after"]["rmse_N"].get<double>(), j["error_before"]["rmse_N"].get<double>());
  }
  // the bench reads in 0.02 N and 0.01 um steps: no fit can leave less than the load cell's
  // quantisation error (0.02/sqrt(12) = 5.8 mN on the rows where the force moves), and a right
  // one leaves about the noise of the two sensors (below 20 mN at 10 N: 4 nm x 2.8e6 N/m)
  std::printf("LBS-N01: error before %.4g N, after %.4g N\n", j["error_before"]["rmse_N"].get<double>(),
              j["error_after"]["rmse_N"].get<double>());
  EXPECT_GT(j["error_after"]["rmse_N"].get<double>(), 0.02 / std::sqrt(12.0) * 0.8);
  EXPECT_LT(j["error_after"]["rmse_N"].get<double>(), 0.02);
  EXPECT_TRUE(fs::exists(out / "LBS-N01.diagnosis.png"));
}

TEST(DiagnoseCli, ADeclaredComplianceIsNamedWithItsSizeAndTheErrorFallsToTheNoise) {
  const fs::path out = fresh_dir("compliance");
  const fs::path cfg = out / "va.toml";
  std::ofstream(cfg) << "test = \"normal\"\nseed = 17\nname = \"VA-C\"\n[pair]\nspecimen = \"VA-C\"\n"
                     << "[effects]\nnormal_compliance_m_per_N = 5.0e-8\n";
  const std::string sim = std::string(GRAINCAL_EXE) + " simulate-apparatus " + cfg.string() + " --out " +
                          (out / "logs").string() + " > " + (out / "sim.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(sim.c_str()), 0) << std::ifstream(out / "sim.txt").rdbuf();
  // the same run in process, for its true signals; the CLI's log must be that run's log
  const auto runs = graincal::apparatus::read_apparatus_config(cfg);
  ASSERT_EQ(runs.size(), 1u);
  const auto truth_run = graincal::apparatus::simulate_apparatus(runs[0].config);
  const auto csv = graincal::read_apparatus_log((out / "logs/VA-C.csv").string());
  ASSERT_EQ(csv.rows(), truth_run.log.rows());
  for (std::size_t i = 0; i < csv.rows(); i += 97) {
    ASSERT_NEAR(csv.normal_force_N[i], truth_run.log.normal_force_N[i], 1e-9) << i;
    ASSERT_NEAR(csv.normal_disp_m[i], truth_run.log.normal_disp_m[i], 1e-12) << i;
  }
  const auto truth = read(out / "logs/truth.json")["VA-C.csv"];
  const double C = truth["effects"]["normal_compliance_m_per_N"].get<double>();
  ASSERT_EQ(C, 5.0e-8) << truth.dump(1);

  ASSERT_EQ(run((out / "logs/VA-C.csv").string() + " --no-plot", out), 0) << std::ifstream(out / "stdout.txt").rdbuf();
  const auto j = read(out / "VA-C.diagnosis.json");
  ASSERT_EQ(j["effects_found"], nlohmann::json::array({"normal_compliance"})) << j["effects_found"].dump();
  const auto& p = j["parameters_after"]["normal_compliance_m_per_N"];
  EXPECT_LE(p["ci95"][0].get<double>(), C) << p.dump();
  EXPECT_GE(p["ci95"][1].get<double>(), C) << p.dump();
  const double noise = realised_noise_rms_N(truth_run, runs[0].config);
  const double before = j["error_before"]["rmse_N"].get<double>(), after = j["error_after"]["rmse_N"].get<double>();
  // a right model leaves the log's own noise (±10 %); the base law, which has no compliance,
  // cannot (the frame's 5e-8 m/N is 0.1 um at 2 N, 25 times the displacement noise)
  std::printf("declared compliance %.3g m/N: found %.4g [%.4g, %.4g]; error before %.4g N, after %.4g N, noise %.4g N\n", C,
              p["value"].get<double>(), p["ci95"][0].get<double>(), p["ci95"][1].get<double>(), before, after, noise);
  EXPECT_NEAR(after / noise, 1.0, 0.1) << "after " << after << " N, the log's noise " << noise << " N";
  EXPECT_GT(before / noise, 1.2) << "before " << before << " N, the log's noise " << noise << " N";
}

TEST(DiagnoseCli, PlainHertzOnTheBenchLogIsTracedToTheAsperityLayer) {
  const fs::path out = fresh_dir("seed");
  ASSERT_EQ(run(kBench + "LBS-N01.csv --base hertz --no-plot", out), 0) << std::ifstream(out / "stdout.txt").rdbuf();
  const auto j = read(out / "LBS-N01.diagnosis.json");
  EXPECT_EQ(j["steps"][0]["verdict"], "structured");
  ASSERT_FALSE(j["effects_found"].empty());
  EXPECT_EQ(j["effects_found"][0], "asperity_layer");
  EXPECT_LT(j["error_after"]["rmse_N"].get<double>(), 0.5 * j["error_before"]["rmse_N"].get<double>());
  // truth.json: plastic_offset_m = 0.45 um
  EXPECT_NEAR(j["parameters_after"]["plastic_offset_m"]["value"].get<double>() / 0.45e-6, 1.0, 0.15);
  std::ifstream table(out / "stdout.txt");
  const std::string text((std::istreambuf_iterator<char>(table)), {});
  EXPECT_NE(text.find("asperity_layer"), std::string::npos) << text;
}

TEST(DiagnoseCli, UnknownBaseLawIsRejectedWithTheKnownOnes) {
  const fs::path out = fresh_dir("bad");
  EXPECT_NE(run(kBench + "LBS-N01.csv --base kelvin", out), 0);
  std::ifstream f(out / "stdout.txt");
  const std::string text((std::istreambuf_iterator<char>(f)), {});
  EXPECT_NE(text.find("hertz_plastic_offset"), std::string::npos) << text;
}
