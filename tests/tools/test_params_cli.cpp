// End to end: `graincal params` turns fit (and diagnosis) JSONs into the DEM parameter file
// (tools/commands/params.cpp, lib/calibration/parameter_ranges.hpp). The file is read here
// with toml++ directly (not the project's reader) and every number is checked against
//  - what the input JSONs say, aggregated here by the rules the format documents
//    (E: the mean of the grains' E and the between-grain std √max(0, s² − s_meas²),
//    truncated at ∓2 std; μ: the mean of the tangential fits' μ; k_t ratio: k_t0 / (8 G* a)
//    per tangential log with Mindlin's 8 G* a written out here, inverse-variance mean);
//  - the bench's truth.json (the values the bench was set to: E per grain pair, μ, k_t0);
//  - sha256sum(1) for the provenance hashes.
#include <gtest/gtest.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/test_data.hpp"
#include "tests/tools/run_command.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kBench = graincal::test::bench_data_dir().string() + "/";

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal_test_params_cli_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

json load(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

template <class View>
double num(const View& v) {
  if (auto d = v.template value<double>()) return *d;
  ADD_FAILURE() << "not a number in the TOML";
  return NAN;
}

// Fits the six bench logs into `dir` (graincal fit).
void fit_bench(const fs::path& dir) {
  std::string args = "fit";
  for (const char* n : {"LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv", "LBS-T02.csv", "LBS-T05.csv", "LBS-T10.csv"})
    args += " " + kBench + n;
  const auto r = graincal::testing::run_graincal(args + " --out " + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
}

double p_value(const json& doc, const char* name) { return doc["parameters"][name]["value"].get<double>(); }
double p_stderr(const json& doc, const char* name) { return doc["parameters"][name]["stderr"].get<double>(); }

// Mindlin's no-slip stiffness of a smooth Hertz contact of two grains of one material
// carrying N (Johnson 1985, §4.2 and §7.2): 8 G* a, a = (3 N R*/(4 E*))^{1/3},
// E* = E/(2(1 − ν²)), G* = E/(2(1 + ν)) / (2(2 − ν)), 1/R* = 1/R1 + 1/R2.
double mindlin_kt(double E, double nu, double R1, double R2, double N) {
  const double E_star = E / (2 * (1 - nu * nu)), G_star = E / (2 * (1 + nu)) / (2 * (2 - nu));
  const double R_star = 1.0 / (1.0 / R1 + 1.0 / R2);
  return 8 * G_star * std::cbrt(3 * N * R_star / (4 * E_star));
}

}  // namespace

TEST(ParamsCli, BenchFitsGiveTheFileTheirStatisticsAndTheBenchTruthSay) {
  const fs::path dir = fresh_dir("bench");
  fit_bench(dir);
  const std::vector<std::string> normal = {"LBS-N01", "LBS-N02", "LBS-N03"}, shear = {"LBS-T02", "LBS-T05", "LBS-T10"};
  std::string inputs;
  for (const auto& n : normal) inputs.append(" ").append((dir / (n + ".fit.json")).string());
  for (const auto& n : shear) inputs.append(" ").append((dir / (n + ".fit.json")).string());
  const fs::path out = dir / "params.toml";
  const auto r = graincal::testing::run_graincal("params" + inputs + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const toml::table t = toml::parse_file(out.string());
  EXPECT_EQ(t["format"].value<std::string>(), "graincal-dem-params");
  const auto truth = load(kBench + "truth.json");

  // E across the three grain pairs, from the fit JSONs
  std::vector<double> E, E_se;
  for (const auto& n : normal) {
    const auto j = load(dir / (n + ".fit.json"));
    E.push_back(p_value(j, "E_Pa"));
    E_se.push_back(p_stderr(j, "E_Pa"));
  }
  double m = 0, ss = 0, se2 = 0;
  for (double e : E) m += e / 3.0;
  for (double e : E) ss += (e - m) * (e - m);
  for (double s : E_se) se2 += s * s / 3.0;
  const double sd = std::sqrt(ss / 2.0), between = std::sqrt(std::max(0.0, sd * sd - se2));
  ASSERT_GT(between, 0.0);
  EXPECT_EQ(t["material"]["E_Pa"]["distribution"].value<std::string>(), "lognormal");  // >= 2 grains, a spread
  EXPECT_NEAR(num(t["material"]["E_Pa"]["mean"]) / m, 1.0, 1e-12);
  EXPECT_NEAR(num(t["material"]["E_Pa"]["std"]) / between, 1.0, 1e-9);
  EXPECT_NEAR(num(t["material"]["E_Pa"]["min"]) / std::max(m - 2 * between, 0.1 * m), 1.0, 1e-9);
  EXPECT_NEAR(num(t["material"]["E_Pa"]["max"]) / (m + 2 * between), 1.0, 1e-9);
  EXPECT_EQ(num(t["ranges"]["E_Pa"]["n"]), 3.0);
  EXPECT_NEAR(num(t["ranges"]["E_Pa"]["min"]), *std::min_element(E.begin(), E.end()), 1e-3);
  EXPECT_NEAR(num(t["ranges"]["E_Pa"]["median"]), E[0] + E[1] + E[2] - *std::min_element(E.begin(), E.end()) -
                                                      *std::max_element(E.begin(), E.end()), 1e-3);
  // and against the bench: the three grains were set to 62, 84, 51 GPa; the file's mean within
  // the fits' own error of their mean (1 %, the normal-fit tolerance of tests/lib/test_fit_normal)
  const double E_truth_mean =
      (truth["LBS-N01.csv"]["E_Pa"].get<double>() + truth["LBS-N02.csv"]["E_Pa"].get<double>() +
       truth["LBS-N03.csv"]["E_Pa"].get<double>()) / 3.0;
  EXPECT_NEAR(num(t["material"]["E_Pa"]["mean"]) / E_truth_mean, 1.0, 0.01);
  EXPECT_NEAR(num(t["material"]["poisson"]), truth["LBS-N01.csv"]["poisson"].get<double>(), 1e-15);

  // μ: the mean of the tangential fits; the bench was set to 0.21
  double mu = 0;
  for (const auto& n : shear) mu += p_value(load(dir / (n + ".fit.json")), "mu") / 3.0;
  EXPECT_NEAR(num(t["friction"]["mu"]), mu, 1e-15);
  EXPECT_NEAR(num(t["friction"]["mu"]), truth["LBS-T05.csv"]["mu"].get<double>(), 0.002);

  // k_t0 / (8 G* a) per tangential log, E of the same grain pair (LBS-N01: 0.72/0.81 mm),
  // inverse-variance mean; (σ_r/r)² = (σ_kt/kt)² + (2/3 σ_E/E)²
  const auto n01 = load(dir / "LBS-N01.fit.json");
  const double E01 = p_value(n01, "E_Pa"), E01_se = p_stderr(n01, "E_Pa"), nu = 0.12;
  double w = 0, wr = 0;
  std::vector<double> ratios;
  for (const auto& n : shear) {
    const auto j = load(dir / (n + ".fit.json"));
    const double kt = p_value(j, "kt0_N_per_m"), kt_se = p_stderr(j, "kt0_N_per_m");
    const double ratio = kt / mindlin_kt(E01, nu, 0.72e-3, 0.81e-3, j["normal_force_N"].get<double>());
    const double se = ratio * std::hypot(kt_se / kt, 2.0 / 3.0 * E01_se / E01);
    ratios.push_back(ratio);
    w += 1 / (se * se), wr += ratio / (se * se);
  }
  const double kt_mean = wr / w;
  double rs = 0, rm = (ratios[0] + ratios[1] + ratios[2]) / 3;
  for (double x : ratios) rs += (x - rm) * (x - rm);
  const double kt_se = std::max(std::sqrt(1 / w), std::sqrt(rs / 2) / std::sqrt(3.0));
  EXPECT_NEAR(num(t["tangential"]["kt_ratio"]) / kt_mean, 1.0, 1e-9);  // its interval excludes 1: written
  ASSERT_TRUE(t["ranges"]["kt_ratio"]["ci95"].is_array());
  const double lo = num(t["ranges"]["kt_ratio"]["ci95"][0]), hi = num(t["ranges"]["kt_ratio"]["ci95"][1]);
  EXPECT_NEAR(lo, kt_mean - 1.959963984540054 * kt_se, 1e-9);
  EXPECT_NEAR(hi, kt_mean + 1.959963984540054 * kt_se, 1e-9);
  // against the bench: its k_t0 at the set E is 8 G* a / 5 (real grains slip later than a smooth
  // Hertz contact); the stated 95 % interval must hold that ratio
  const double kt_truth = truth["LBS-T05.csv"]["kt0_N_per_m"].get<double>() /
                          mindlin_kt(truth["LBS-T05.csv"]["E_Pa"].get<double>(), nu, 0.72e-3, 0.81e-3, 5.0);
  EXPECT_NEAR(kt_truth, 0.2, 1e-9);
  EXPECT_LE(lo, kt_truth) << "k_t ratio interval [" << lo << ", " << hi << "] per log: " << ratios[0] << " "
                          << ratios[1] << " " << ratios[2];
  EXPECT_GE(hi, kt_truth) << "k_t ratio interval [" << lo << ", " << hi << "]";

  // provenance: each input's SHA-256 as sha256sum computes it
  const auto* ins = t["provenance"]["inputs"].as_array();
  ASSERT_NE(ins, nullptr);
  EXPECT_EQ(ins->size(), 6u);
  for (const auto& node : *ins) {
    const auto& in = *node.as_table();
    const std::string file = in["file"].value_or(std::string());
    const auto sum = graincal::testing::run_shell("sha256sum '" + file + "'");
    ASSERT_EQ(sum.exit_code, 0) << sum.output;
    EXPECT_EQ(in["sha256"].value_or(std::string()), sum.output.substr(0, 64)) << file;
  }
  EXPECT_FALSE(t.contains("roughness")) << "no diagnosis among the inputs: no asperity layer is claimed";
}

// A diagnosis that found the asperity layer on LBS-N01 (plain Hertz base, the seed's case)
// supersedes that log's fit: E of N01 comes from its parameters_after, and the file claims the
// layer with the mean plastic offset of the normal results it used.
TEST(ParamsCli, ADiagnosisSupersedesTheFitOfItsLogAndBringsTheAsperityLayer) {
  const fs::path dir = fresh_dir("diagnosis");
  fit_bench(dir);
  const auto d = graincal::testing::run_graincal("diagnose " + kBench + "LBS-N01.csv --base hertz --no-plot --out " +
                                                 dir.string());
  ASSERT_EQ(d.exit_code, 0) << d.output;
  const auto diag = load(dir / "LBS-N01.diagnosis.json");
  ASSERT_EQ(diag["effects_found"][0], "asperity_layer") << diag["effects_found"].dump();
  std::string inputs;
  for (const char* n : {"LBS-N01.fit.json", "LBS-N01.diagnosis.json", "LBS-N02.fit.json", "LBS-N03.fit.json",
                        "LBS-T02.fit.json", "LBS-T05.fit.json"})
    inputs.append(" ").append((dir / n).string());
  const fs::path out = dir / "params.toml";
  const auto r = graincal::testing::run_graincal("params" + inputs + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const toml::table t = toml::parse_file(out.string());
  const double E01 = diag["parameters_after"]["E_Pa"]["value"].get<double>();
  const auto n02 = load(dir / "LBS-N02.fit.json"), n03 = load(dir / "LBS-N03.fit.json");
  const double m = (E01 + p_value(n02, "E_Pa") + p_value(n03, "E_Pa")) / 3.0;
  EXPECT_NEAR(num(t["material"]["E_Pa"]["mean"]) / m, 1.0, 1e-12);
  ASSERT_TRUE(t.contains("roughness")) << r.output;
  EXPECT_EQ(t["roughness"]["model"].value<std::string>(), "asperity_layer");
  const double offset = (diag["parameters_after"]["plastic_offset_m"]["value"].get<double>() +
                         p_value(n02, "plastic_offset_m") + p_value(n03, "plastic_offset_m")) / 3.0;
  EXPECT_NEAR(num(t["roughness"]["roughness_m"]) / offset, 1.0, 1e-12);
  // the bench's layers: 0.45, 0.25, 0.55 um (truth.json)
  EXPECT_NEAR(num(t["roughness"]["roughness_m"]) / ((0.45e-6 + 0.25e-6 + 0.55e-6) / 3), 1.0, 0.1);
  // five results, not six: the diagnosis and the fit of N01 are one log
  const auto* ins = t["provenance"]["inputs"].as_array();
  ASSERT_NE(ins, nullptr);
  EXPECT_EQ(ins->size(), 5u);
  EXPECT_NE(r.output.find("supersedes"), std::string::npos) << r.output;
}

TEST(ParamsCli, WithoutATangentialResultItRefusesAndWritesNothing) {
  const fs::path dir = fresh_dir("refuse");
  fit_bench(dir);
  const fs::path out = dir / "params.toml";
  const auto r = graincal::testing::run_graincal("params " + (dir / "LBS-N01.fit.json").string() + " " +
                                                 (dir / "LBS-N02.fit.json").string() + " --out " + out.string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no tangential-test result with mu"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  std::ofstream(dir / "broken.json") << "{\"parameters\": ";
  const auto b = graincal::testing::run_graincal("params " + (dir / "LBS-N01.fit.json").string() + " " +
                                                 (dir / "broken.json").string() + " --out " + out.string());
  EXPECT_NE(b.exit_code, 0);
  EXPECT_NE(b.output.find("not JSON"), std::string::npos) << b.output;
  EXPECT_FALSE(fs::exists(out));
}
