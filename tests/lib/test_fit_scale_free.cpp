// Metamorphic tests of the fits' scale-freedom: the same log with every force × 10^k and
// every displacement × 10^m (k from −9 to +3, m from −3 to +3) must give the same fit,
// each parameter scaled by the power its unit implies, to 1e-6 relative. The reference is
// the fit of the unscaled log and dimensional analysis, not the code's own arithmetic:
//   Hertz F = (4/3) E* √R δ^{3/2} with R held → E ∝ 10^k / 10^{1.5 m};
//   displacements (plastic_offset_m, contact_disp_m, delta_slip_m, origin and reversal
//   shifts) ∝ 10^m; forces (soft_start_force_N, leg origin forces) ∝ 10^k; mu invariant;
//   kt0 = 3μN/(2δ_slip) ∝ 10^k / 10^m; reduced χ² and lag-1 autocorrelation invariant.
// The logs: the bench's (tests/data/bench) and virtual-apparatus ones with effects. The
// phases are the unscaled log's (segmentation is not under test here), so a difference can
// only come from the fit's own starts, bounds, steps and thresholds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/diagnosis/diagnosis.hpp"
#include "lib/diagnosis/log_rows.hpp"
#include "lib/fit/log_scales.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "tests/test_data.hpp"

using namespace graincal;

namespace {

// The log in other units: forces × 10^k, displacements × 10^m; declared resolutions with them.
ApparatusLog rescaled(const ApparatusLog& log, int k, int m) {
  ApparatusLog out = log;
  const double f = std::pow(10.0, k), d = std::pow(10.0, m);
  for (double& v : out.normal_force_N) v *= f;
  for (double& v : out.tangential_force_N) v *= f;
  for (double& v : out.normal_disp_m) v *= d;
  for (double& v : out.tangential_disp_m) v *= d;
  if (out.normal_force_setpoint_N) *out.normal_force_setpoint_N *= f;
  auto scale_key = [&](const char* key, double factor) {
    const auto it = out.metadata.find(key);
    if (it == out.metadata.end()) return;
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", std::stod(it->second) * factor);
    it->second = text;
  };
  scale_key("force_resolution_N", f);
  scale_key("disp_resolution_um", d);
  return out;
}

// The power of ten a parameter's value scales with, from its unit (dimensional analysis).
double exponent_of(const std::string& name, int k, int m) {
  if (name == "E_Pa") return k - 1.5 * m;
  if (name == "mu") return 0;
  if (name == "kt0_N_per_m") return k - m;
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "_N") == 0) return k;
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "_m") == 0) return m;
  ADD_FAILURE() << "no scaling known for parameter " << name;
  return 0;
}

void expect_scaled(const fit::FitSummary& reference, const fit::FitSummary& scaled, int k, int m,
                   const std::string& what) {
  ASSERT_EQ(reference.usable, scaled.usable) << what << ": " << scaled.message;
  ASSERT_EQ(reference.parameters.size(), scaled.parameters.size()) << what;
  for (std::size_t i = 0; i < reference.parameters.size(); ++i) {
    const auto& a = reference.parameters[i];
    const auto& b = scaled.parameters[i];
    ASSERT_EQ(a.name, b.name) << what;
    EXPECT_EQ(a.fixed, b.fixed) << what << " " << a.name;
    const double factor = std::pow(10.0, exponent_of(a.name, k, m));
    // Values near zero (an origin shift of a few nm) are compared against their own error.
    const double tolerance = 1e-6 * std::max(std::abs(a.value), 1e-3 * std::abs(a.std_error));
    EXPECT_NEAR(b.value / factor, a.value, tolerance) << what << " " << a.name;
    if (std::isfinite(a.std_error) && a.std_error > 0) {
      EXPECT_NEAR(b.std_error / factor / a.std_error, 1.0, 1e-6) << what << " " << a.name << " stderr";
    }
  }
  EXPECT_NEAR(scaled.goodness.reduced_chi2 / reference.goodness.reduced_chi2, 1.0, 1e-6) << what;
  EXPECT_EQ(reference.notes.size(), scaled.notes.size()) << what;
}

std::vector<std::pair<int, int>> full_grid() {
  std::vector<std::pair<int, int>> g;
  for (int k = -9; k <= 3; ++k)
    for (int m = -3; m <= 3; ++m) g.push_back({k, m});
  return g;
}

// The axes and the corners of the grid (for the logs that are not run over all of it).
std::vector<std::pair<int, int>> axes_and_corners() {
  std::vector<std::pair<int, int>> g;
  for (int k = -9; k <= 3; ++k) g.push_back({k, 0});
  for (int m = -3; m <= 3; ++m) g.push_back({0, m});
  for (int k : {-9, 3})
    for (int m : {-3, 3}) g.push_back({k, m});
  return g;
}

void check_normal(const ApparatusLog& log, const std::vector<std::pair<int, int>>& grid, const std::string& name) {
  const auto reference = fit::fit_normal_test(log);
  ASSERT_TRUE(reference.summary.usable || reference.summary.point_estimate) << name << ": " << reference.summary.message;
  for (const auto& [k, m] : grid) {
    const auto scaled = fit::fit_normal_test(rescaled(log, k, m));
    const std::string what = name + " force x 1e" + std::to_string(k) + ", displacement x 1e" + std::to_string(m);
    expect_scaled(reference.summary, scaled.summary, k, m, what);
    EXPECT_EQ(reference.summary.window.n_points, scaled.summary.window.n_points) << what;
    EXPECT_EQ(reference.scales.force_resolution.source, scaled.scales.force_resolution.source) << what;
    EXPECT_NEAR(scaled.scales.force_resolution.step, reference.scales.force_resolution.step * std::pow(10.0, k),
                1e-9 * reference.scales.force_resolution.step * std::pow(10.0, k)) << what;
  }
}

void check_tangential(const ApparatusLog& log, const std::vector<std::pair<int, int>>& grid, const std::string& name) {
  const auto reference = fit::fit_tangential_test(log);
  ASSERT_TRUE(reference.combined.usable) << name << ": " << reference.combined.message;
  for (const auto& [k, m] : grid) {
    const auto scaled = fit::fit_tangential_test(rescaled(log, k, m));
    const std::string what = name + " force x 1e" + std::to_string(k) + ", displacement x 1e" + std::to_string(m);
    expect_scaled(reference.combined, scaled.combined, k, m, what);
    ASSERT_EQ(reference.legs.size(), scaled.legs.size()) << what;
    for (std::size_t l = 0; l < reference.legs.size(); ++l)
      expect_scaled(reference.legs[l].summary, scaled.legs[l].summary, k, m, what + " leg " + std::to_string(l));
  }
}

ApparatusLog bench(const std::string& name) { return read_apparatus_log(test::bench_log(name)); }

}  // namespace

TEST(FitScaleFree, BenchNormalLogOverTheWholeGrid) { check_normal(bench("LBS-N01.csv"), full_grid(), "LBS-N01"); }

TEST(FitScaleFree, OtherBenchNormalLogsOverTheAxes) {
  check_normal(bench("LBS-N02.csv"), axes_and_corners(), "LBS-N02");
  check_normal(bench("LBS-N03.csv"), axes_and_corners(), "LBS-N03");
}

TEST(FitScaleFree, BenchTangentialLogWithAReversalOverTheWholeGrid) {
  check_tangential(bench("LBS-T10.csv"), full_grid(), "LBS-T10");
}

TEST(FitScaleFree, OtherBenchTangentialLogsOverTheAxes) {
  check_tangential(bench("LBS-T02.csv"), axes_and_corners(), "LBS-T02");
  check_tangential(bench("LBS-T05.csv"), axes_and_corners(), "LBS-T05");
}

// Generated logs with apparatus effects (frame compliance, a load-cell offset, drift): the
// structured-residual note and the pure-Hertz fallback must survive a change of units too.
TEST(FitScaleFree, VirtualLogsWithEffectsOverTheAxes) {
  for (std::uint64_t seed : {1u, 2u}) {
    auto c = apparatus::lbs_normal_test(seed);
    c.pair.E_Pa = 70e9;
    c.grain.plastic_offset_m = 0.3e-6;
    c.effects.normal_compliance_m_per_N = 6e-8;
    auto run = apparatus::simulate_apparatus(c);
    run.log.phases = apparatus::phase_ranges(run.true_phase, run.true_direction);
    check_normal(run.log, axes_and_corners(), "compliance seed " + std::to_string(seed));
  }
  auto c = apparatus::lbs_normal_test(5);
  c.effects.normal_force_baseline_N = 0.04;
  c.effects.normal_drift_m_per_s = 2e-11;
  auto run = apparatus::simulate_apparatus(c);
  run.log.phases = apparatus::phase_ranges(run.true_phase, run.true_direction);
  check_normal(run.log, axes_and_corners(), "offset + drift");
}

// The diagnosis starts from the same scales: its base specs (start, bounds, step) scale
// with the log's units, each by its parameter's power.
TEST(FitScaleFree, DiagnosisBaseSpecsScaleWithTheUnits) {
  for (const char* name : {"LBS-N01.csv", "LBS-T10.csv"}) {
    const ApparatusLog log = bench(name);
    const auto reference = diagnosis::prepare_log(log);
    ASSERT_TRUE(reference.message.empty()) << reference.message;
    for (const auto& [k, m] : axes_and_corners()) {
      const auto scaled = diagnosis::prepare_log(rescaled(log, k, m));
      ASSERT_EQ(reference.base_specs.size(), scaled.base_specs.size());
      ASSERT_EQ(reference.samples.size(), scaled.samples.size()) << name << " " << k << " " << m;
      for (std::size_t i = 0; i < reference.base_specs.size(); ++i) {
        const auto& a = reference.base_specs[i];
        const auto& b = scaled.base_specs[i];
        const double f = std::pow(10.0, exponent_of(a.name, k, m));
        for (auto [x, y, what] : {std::tuple{a.initial, b.initial, "initial"}, std::tuple{a.lower, b.lower, "lower"},
                                  std::tuple{a.upper, b.upper, "upper"}})
          EXPECT_NEAR(y / f, x, 1e-9 * std::max(std::abs(x), std::abs(a.upper - a.lower)))
              << name << " " << a.name << " " << what << " at k " << k << ", m " << m;
      }
    }
  }
}

// The resolution lattice: inferred from the readings when not declared, declared wins.
TEST(FitScaleFree, ResolutionIsInferredFromTheReadingsAndDeclaredWins) {
  const ApparatusLog log = bench("LBS-N01.csv");
  ASSERT_EQ(log.metadata.count("force_resolution_N"), 0u);
  const auto inferred = fit::log_scales(log);
  EXPECT_EQ(inferred.force_resolution.source, fit::SensorResolution::Source::inferred);
  EXPECT_DOUBLE_EQ(inferred.force_resolution.step, 0.02);   // tests/data/README: 0.02 N, 0.01 um
  EXPECT_DOUBLE_EQ(inferred.disp_resolution.step, 0.01e-6);
  ApparatusLog declared = log;
  declared.metadata["force_resolution_N"] = "0.005";
  const auto d = fit::log_scales(declared);
  EXPECT_EQ(d.force_resolution.source, fit::SensorResolution::Source::declared);
  EXPECT_DOUBLE_EQ(d.force_resolution.step, 0.005);
  const auto fitted = fit::fit_normal_test(declared);
  EXPECT_NE(fitted.summary.window.rule.find("declared"), std::string::npos) << fitted.summary.window.rule;
  // Readings with no lattice (Gaussian values): continuous.
  std::vector<double> continuous;
  double x = 0.1;
  for (int i = 0; i < 500; ++i) x = std::fmod(x * 3.7 + 0.123456789, 1.0), continuous.push_back(x);
  EXPECT_FALSE(fit::infer_lattice_step(continuous).has_value());
  // A lattice of 0.25 with an offset, read back through a unit conversion.
  std::vector<double> lattice;
  for (int i = 0; i < 200; ++i) lattice.push_back((0.37 + 0.25 * ((i * 7) % 13)) * 1e-3 / 1e-3);
  const auto step = fit::infer_lattice_step(lattice);
  ASSERT_TRUE(step.has_value());
  EXPECT_DOUBLE_EQ(*step, 0.25);
}

// The diagnosis as a whole (its effects in lib/effects included): the same effects found
// for the same log in other units, and the parameters after them scaled as their units say
// (the effects' starts, bounds, steps and plausible ranges are in the log's sensor steps,
// lib/effects/effect_scales.hpp). Run on a log with effects (compliance, an offset) at the
// grid's corners; the reference is the unscaled log's diagnosis and dimensional analysis.
namespace {
void expect_same_diagnosis_in_other_units(apparatus::Config c, const std::vector<std::string>& simulated) {
  auto run = apparatus::simulate_apparatus(c);
  run.log.phases = apparatus::phase_ranges(run.true_phase, run.true_direction);
  const auto reference = diagnosis::diagnose(run.log);
  ASSERT_TRUE(reference.usable) << reference.message;
  std::string found;
  for (const auto& e : reference.effects_found) found += " " + e;
  std::printf("%s: effects found in the log's own units:%s\n", c.pair.specimen.c_str(), found.c_str());
  // The log's effects are found in its own units, or the test would test nothing.
  for (const auto& effect : simulated)
    EXPECT_NE(std::find(reference.effects_found.begin(), reference.effects_found.end(), effect),
              reference.effects_found.end())
        << effect;
  // Powers of ten beyond the unit of the name's end (exponent_of): a compliance m/N.
  const auto power = [](const std::string& name, int k, int m) {
    if (name.size() > 8 && name.compare(name.size() - 8, 8, "_m_per_N") == 0) return double(m - k);
    return exponent_of(name, k, m);
  };
  for (const auto& [k, m] : std::vector<std::pair<int, int>>{{-6, 0}, {0, -3}, {-9, -3}, {3, 3}}) {
    const auto scaled = diagnosis::diagnose(rescaled(run.log, k, m));
    const std::string what = c.pair.specimen + ", force x 1e" + std::to_string(k) + ", displacement x 1e" + std::to_string(m);
    ASSERT_TRUE(scaled.usable) << what << ": " << scaled.message;
    EXPECT_EQ(reference.effects_found, scaled.effects_found) << what;
    EXPECT_EQ(reference.unexplained_structure, scaled.unexplained_structure) << what;
    ASSERT_EQ(reference.after.parameters.size(), scaled.after.parameters.size()) << what;
    for (std::size_t i = 0; i < reference.after.parameters.size(); ++i) {
      const auto& a = reference.after.parameters[i];
      const auto& b = scaled.after.parameters[i];
      ASSERT_EQ(a.name, b.name) << what;
      const double factor = std::pow(10.0, power(a.name, k, m));
      // To a part in 1e4 of the value or 1e-2 of its standard error (the solver's tolerances).
      const double tolerance = std::max(1e-4 * std::abs(a.value), 1e-2 * std::abs(a.std_error));
      EXPECT_NEAR(b.value / factor, a.value, tolerance) << what << " " << a.name;
    }
  }
}
}  // namespace

TEST(FitScaleFree, DiagnosisFindsTheSameEffectsInOtherUnits) {
  auto normal = apparatus::lbs_normal_test(3);
  normal.effects.normal_compliance_m_per_N = 3e-8;
  normal.effects.normal_force_baseline_N = 0.04;
  expect_same_diagnosis_in_other_units(normal, {"normal_compliance", "force_offset"});
  auto tangential = apparatus::lbs_tangential_test(10.0, 5);
  tangential.effects.sled_friction_N = 0.05;
  tangential.effects.tangential_compliance_m_per_N = 1e-7;
  expect_same_diagnosis_in_other_units(tangential, {"sled_friction", "tangential_compliance"});
}

// A parameter left no range (its lower bound above its upper: what a bench constant did to
// a record in µN) is said in the project's words, and Ceres is never handed the problem.
TEST(FitScaleFree, AnEmptyParameterRangeIsSaidInOwnWords) {
  fit::HertzPlasticOffsetModel model;
  std::vector<fit::Sample> samples(30);
  for (std::size_t i = 0; i < samples.size(); ++i) samples[i].x = 1e-9 * double(i + 1), samples[i].y = 1e-9 * double(i);
  std::vector<fit::FitParameterSpec> specs = {{"E_Pa", "Pa", 1e9, 1e8, 1e10, 1e9, false},
                                              {"plastic_offset_m", "m", 0, 0, 1e-6, 1e-6, false},
                                              {"contact_disp_m", "m", 0, -1e-6, 1e-6, 1e-6, false},
                                              {"soft_start_force_N", "N", 1e-4, 1e-4, 9.78e-9, 1.0, false}};
  const fit::FitProblem<fit::HertzPlasticOffsetModel> problem(model, specs, samples);
  const auto s = problem.solve(fit::FitOptions{});
  EXPECT_FALSE(s.converged);
  EXPECT_FALSE(s.usable || s.point_estimate);
  EXPECT_NE(s.message.find("soft_start_force_N"), std::string::npos) << s.message;
  EXPECT_NE(s.message.find("--column"), std::string::npos) << s.message;
  for (const char* foreign : {"ParameterBlock", "infeasible", "Ceres", "0x"})
    EXPECT_EQ(s.message.find(foreign), std::string::npos) << s.message;
}
