// From fit / diagnosis results to DEM ranges: statistics against hand values, the k_t
// ratio against the bench's set values (truth.json: the bench was set to k_t0 = 0.2·8G*a),
// the ratio written only when its interval excludes 1, diagnoses superseding fits, the
// asperity layer, and the per-particle E draws against their distribution's moments.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>

#include "lib/calibration/parameter_ranges.hpp"
#include "tests/test_data.hpp"

namespace graincal::calibration {
namespace {

using nlohmann::json;

json truth() {
  std::ifstream in(graincal::test::bench_log("truth.json"));
  return json::parse(in);
}

json parameter(double value, double se, const char* unit) {
  return {{"value", value}, {"stderr", se}, {"ci95", {value - 1.96 * se, value + 1.96 * se}}, {"unit", unit}};
}

// Fit results as `graincal fit` writes them, values from the bench's truth (stderr given).
std::vector<RangeInput> bench_fits(double kt_rel_se = 0.02) {
  std::vector<RangeInput> out;
  const json all = truth();
  for (const auto& [name, t] : all.items()) {
    json d;
    d["test"] = t["test"];
    d["log"] = {{"file", name}, {"sha256", "sha-" + name}, {"radius1_m", t["radius1_m"]}, {"radius2_m", t["radius2_m"]},
                {"poisson", t["poisson"]}};
    if (t["test"] == "normal") {
      d["parameters"]["E_Pa"] = parameter(t["E_Pa"], 1.0e9, "Pa");
      d["parameters"]["plastic_offset_m"] = parameter(t["plastic_offset_m"], 1e-8, "m");
    } else {
      d["log"]["normal_force_N"] = t["normal_force_N"];
      d["parameters"]["mu"] = parameter(t["mu"], 0.002, "1");
      d["parameters"]["delta_slip_m"] = parameter(t["delta_slip_m"], 5e-8, "m");
      const double kt = t["kt0_N_per_m"];
      d["parameters"]["kt0_N_per_m"] = parameter(kt, kt_rel_se * kt, "N/m");
    }
    out.push_back({name + ".fit.json", "hash-" + name, d});
  }
  return out;
}

TEST(ParameterRanges, SummaryMatchesHandValues) {
  const formats::RangeSummary r = summarize({84e9, 51e9, 62e9}, {1e9, 2e9, 2e9});
  EXPECT_EQ(r.n, 3u);
  EXPECT_NEAR(r.mean, 197e9 / 3, 1);
  // sample std: sqrt(((84-65.667)^2 + (51-65.667)^2 + (62-65.667)^2)/2) GPa
  const double m = 197.0 / 3;
  const double s = std::sqrt((std::pow(84 - m, 2) + std::pow(51 - m, 2) + std::pow(62 - m, 2)) / 2) * 1e9;
  EXPECT_NEAR(r.std, s, 1);
  EXPECT_DOUBLE_EQ(r.min, 51e9);
  EXPECT_DOUBLE_EQ(r.median, 62e9);
  EXPECT_NEAR(r.q1, 56.5e9, 1);  // linear interpolation between order statistics
  EXPECT_NEAR(r.q3, 73e9, 1);
  EXPECT_NEAR(r.std_measurement, std::sqrt(3e18), 1);
}

TEST(ParameterRanges, StiffnessRatioRecoversTheBenchSetting) {
  const json all = truth();
  for (const auto& [name, t] : all.items()) {
    if (t["test"] != "tangential") continue;
    StiffnessRatio s;
    const double r = mindlin_stiffness_ratio(t["kt0_N_per_m"], t["normal_force_N"], t["radius1_m"], t["radius2_m"],
                                             t["E_Pa"], t["poisson"], &s);
    EXPECT_NEAR(r, 0.2, 1e-9) << name;
    // Independent closed form: a = (3 N R* / (4 E*))^{1/3}, k = 8 G* a.
    const double E = t["E_Pa"], nu = t["poisson"], R1 = t["radius1_m"], R2 = t["radius2_m"], N = t["normal_force_N"];
    const double Rs = R1 * R2 / (R1 + R2), Es = E / (2 * (1 - nu * nu)), Gs = E / (2 * (1 + nu)) / (2 * (2 - nu));
    EXPECT_NEAR(s.contact_radius_m, std::cbrt(3 * N * Rs / (4 * Es)), 1e-15) << name;
    EXPECT_NEAR(s.mindlin_kt_N_per_m, 8 * Gs * std::cbrt(3 * N * Rs / (4 * Es)), 1e-6) << name;
  }
  EXPECT_THROW(mindlin_stiffness_ratio(1e5, 0, 1e-3, 1e-3, 5e10, 0.12), std::invalid_argument);
  EXPECT_THROW(mindlin_stiffness_ratio(1e5, 1, 1e-3, 1e-3, 5e10, 0.5), std::invalid_argument);
}

TEST(ParameterRanges, BenchFitsGiveTheirRanges) {
  const ParameterRanges r = derive_parameter_ranges(bench_fits(), {});
  const formats::DemParams& p = r.params;
  EXPECT_NEAR(p.ranges.at("E_Pa").mean, (62e9 + 84e9 + 51e9) / 3, 1);
  EXPECT_EQ(p.ranges.at("E_Pa").n, 3u);
  EXPECT_EQ(p.E.kind, formats::ModulusDistribution::Kind::lognormal);
  const double s = p.ranges.at("E_Pa").std;
  EXPECT_NEAR(p.E.std_Pa, std::sqrt(s * s - 1e18), 1);  // fits' own error (1 GPa) removed
  EXPECT_LT(p.E.min_Pa, 51e9);
  EXPECT_GT(p.E.max_Pa, 84e9);
  EXPECT_NEAR(p.mu, 0.21, 1e-12);
  EXPECT_DOUBLE_EQ(p.poisson, 0.12);
  // The tangential grains are N01's pair (same radii): its E is used for the ratio.
  ASSERT_EQ(r.stiffness_ratios.size(), 3u);
  for (const auto& k : r.stiffness_ratios) {
    EXPECT_NEAR(k.ratio, 0.2, 1e-9) << k.file;
    EXPECT_DOUBLE_EQ(k.E_Pa, 62e9) << k.file;
    EXPECT_NE(k.E_source.find("LBS-N01"), std::string::npos) << k.E_source;
  }
  EXPECT_NEAR(p.tangential.kt_ratio, 0.2, 1e-9);  // the interval excludes 1: written
  ASSERT_TRUE(p.ranges.at("kt_ratio").ci95.has_value());
  EXPECT_LT((*p.ranges.at("kt_ratio").ci95)[1], 1.0);
  EXPECT_FALSE(p.roughness.has_value());  // no diagnosis found an asperity layer
  EXPECT_EQ(p.provenance.inputs.size(), 6u);
  // The file the ranges make reads back with the one reader.
  EXPECT_NO_THROW(formats::parse_dem_params(formats::format_dem_params(p), "ranges.toml"));
}

TEST(ParameterRanges, RatioConsistentWithOneKeepsMindlin) {
  // k_t0 scaled to 8 G* a itself (ratio 1) with a wide error: nothing to write.
  auto fits = bench_fits(0.5);
  for (auto& f : fits)
    if (f.document["test"] == "tangential") {
      auto& kt = f.document["parameters"]["kt0_N_per_m"];
      kt["value"] = kt["value"].get<double>() * 5.0;
      kt["stderr"] = kt["value"].get<double>() * 0.5;
    }
  const ParameterRanges r = derive_parameter_ranges(fits, {});
  ASSERT_TRUE(r.kt_ratio_measured.has_value());
  EXPECT_NEAR(*r.kt_ratio_measured, 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(r.params.tangential.kt_ratio, 1.0);
}

TEST(ParameterRanges, DiagnosisSupersedesFitAndFindsTheAsperityLayer) {
  auto fits = bench_fits();
  json diag;
  diag["log"] = {{"file", "LBS-N01.csv"}, {"sha256", "sha-LBS-N01.csv"}};
  diag["test"] = "normal";
  diag["parameters_after"]["E_Pa"] = parameter(70e9, 1e9, "Pa");
  diag["parameters_after"]["plastic_offset_m"] = parameter(4.0e-7, 1e-8, "m");
  diag["effects_found"] = json::array({{{"name", "asperity_layer"}}});
  fits.push_back({"LBS-N01.diagnosis.json", "hash-d", diag});
  const ParameterRanges r = derive_parameter_ranges(fits, {});
  EXPECT_NEAR(r.params.ranges.at("E_Pa").mean, (70e9 + 84e9 + 51e9) / 3, 1);
  ASSERT_TRUE(r.params.roughness.has_value());
  EXPECT_NEAR(r.params.roughness->plastic_offset_m, (4.0e-7 + 2.5e-7 + 5.5e-7) / 3, 1e-15);
  // The superseded log's radii come from the fit; the ratio now uses the diagnosis' E.
  for (const auto& k : r.stiffness_ratios) EXPECT_DOUBLE_EQ(k.E_Pa, 70e9);
}

TEST(ParameterRanges, MissingInputsAreErrors) {
  auto fits = bench_fits();
  std::vector<RangeInput> tangential_only;
  for (auto& f : fits)
    if (f.document["test"] == "tangential") tangential_only.push_back(f);
  EXPECT_THROW(derive_parameter_ranges(tangential_only, {}), std::invalid_argument);
  std::vector<RangeInput> normal_only;
  for (auto& f : fits)
    if (f.document["test"] == "normal") normal_only.push_back(f);
  EXPECT_THROW(derive_parameter_ranges(normal_only, {}), std::invalid_argument);
}

TEST(ParameterRanges, DrawnModuliFollowTheirDistribution) {
  for (auto kind : {formats::ModulusDistribution::Kind::normal, formats::ModulusDistribution::Kind::lognormal}) {
    formats::ModulusDistribution d;
    d.kind = kind;
    d.mean_Pa = 6e10;
    d.std_Pa = 1e10;
    d.seed = 11;
    const auto e = draw_moduli(d, 40000);
    const double mean = std::accumulate(e.begin(), e.end(), 0.0) / e.size();
    double ss = 0;
    for (double x : e) ss += (x - mean) * (x - mean);
    const double sd = std::sqrt(ss / (e.size() - 1));
    EXPECT_NEAR(mean, 6e10, 4 * 1e10 / std::sqrt(40000.0));  // 4 standard errors
    EXPECT_NEAR(sd, 1e10, 0.02e10);
    EXPECT_EQ(e, draw_moduli(d, 40000));  // same seed, same draws
    d.min_Pa = 5e10;
    d.max_Pa = 7e10;
    for (double x : draw_moduli(d, 5000)) {
      EXPECT_GT(x, 5e10);
      EXPECT_LE(x, 7e10);
    }
  }
}

}  // namespace
}  // namespace graincal::calibration
