// Diagnosis on virtual-apparatus logs whose effects the log does not declare: the truth
// is the simulator's configuration, never read by the diagnosis. Two references besides the
// names of the effects: the size the simulator gave each hidden effect (it must lie inside
// the interval the diagnosis reports for it), and the noise the simulator drew for this very
// log (the residual a right model leaves is that noise, so error_after must come down to it).
#include <gtest/gtest.h>

#include <glog/logging.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <string>
#include <vector>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/diagnosis/diagnosis.hpp"
#include "lib/diagnosis/diagnosis_json.hpp"
#include "tests/lib/interval_coverage.hpp"
#include "tests/lib/virtual_log_noise.hpp"

using namespace graincal;
using namespace graincal::apparatus;
using namespace graincal::diagnosis;

namespace {

double param(const fit::FitSummary& s, const char* name) {
  const auto* p = s.find(name);
  return p ? p->value : std::nan("");
}
bool has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

struct Case {
  std::string label;
  std::vector<std::string> expect;
  Config config;
};

Config with_hold(Config c) {
  c.normal.hold_top_s = 120;
  return c;
}

std::vector<Case> effect_cases() {
  std::vector<Case> out;
  for (std::uint64_t seed : {11u, 12u}) {
    for (double m : {1.0, 2.5}) {
      Config c = lbs_normal_test(seed);
      c.effects.normal_compliance_m_per_N = 2e-8 * m;
      out.push_back({"compliance", {"normal_compliance"}, c});
      c = lbs_normal_test(seed);
      c.effects.normal_drift_m_per_s = 1e-10 * m;
      out.push_back({"drift", {"displacement_drift"}, c});
      c = lbs_normal_test(seed);
      c.effects.normal_force_baseline_N = 0.04 * m;
      out.push_back({"offset", {"force_offset"}, c});
      c = with_hold(lbs_normal_test(seed));
      c.effects.creep_law = CreepLaw::logarithmic;
      c.effects.creep_amplitude_m = 15e-9 * m;
      out.push_back({"creep", {"creep"}, c});
    }
    Config c = lbs_normal_test(seed);
    c.effects.normal_compliance_m_per_N = 3e-8;
    c.effects.normal_drift_m_per_s = 2e-10;
    out.push_back({"compliance+drift", {"normal_compliance", "displacement_drift"}, c});
    c = with_hold(lbs_normal_test(seed));
    c.effects.normal_force_baseline_N = 0.08;
    c.effects.creep_law = CreepLaw::logarithmic;
    c.effects.creep_amplitude_m = 25e-9;
    out.push_back({"offset+creep", {"force_offset", "creep"}, c});
    c = lbs_normal_test(seed);
    c.effects.normal_drift_m_per_s = -1.5e-10;
    c.effects.normal_force_baseline_N = -0.06;
    out.push_back({"drift+offset", {"displacement_drift", "force_offset"}, c});
    // the other pairs of the normal effects
    c = lbs_normal_test(seed);
    c.effects.normal_compliance_m_per_N = 3e-8;
    c.effects.normal_force_baseline_N = 0.08;
    out.push_back({"compliance+offset", {"normal_compliance", "force_offset"}, c});
    c = with_hold(lbs_normal_test(seed));
    c.effects.normal_compliance_m_per_N = 3e-8;
    c.effects.creep_law = CreepLaw::logarithmic;
    c.effects.creep_amplitude_m = 25e-9;
    out.push_back({"compliance+creep", {"normal_compliance", "creep"}, c});
    c = with_hold(lbs_normal_test(seed));
    c.effects.normal_drift_m_per_s = 2e-10;
    c.effects.creep_law = CreepLaw::logarithmic;
    c.effects.creep_amplitude_m = 25e-9;
    out.push_back({"drift+creep", {"displacement_drift", "creep"}, c});
  }
  return out;
}

// The hidden effects of a config: the diagnosis' parameter for each and the size the
// simulator used (data_formats/apparatus_config/virtual_apparatus_config.hpp).
struct Hidden {
  std::string effect, parameter;
  double truth;
};
std::vector<Hidden> hidden_effects(const Config& c) {
  std::vector<Hidden> h;
  const auto& e = c.effects;
  if (e.normal_compliance_m_per_N != 0)
    h.push_back({"normal_compliance", "normal_compliance_m_per_N", e.normal_compliance_m_per_N});
  if (e.normal_drift_m_per_s != 0) h.push_back({"displacement_drift", "disp_drift_m_per_s", e.normal_drift_m_per_s});
  if (e.normal_force_baseline_N != 0) h.push_back({"force_offset", "force_offset_N", e.normal_force_baseline_N});
  if (e.creep_law == CreepLaw::logarithmic) {
    h.push_back({"creep", "creep_amplitude_m", e.creep_amplitude_m});
    h.push_back({"creep", "creep_time_s", e.creep_time_s});
  }
  return h;
}

using test::realised_noise_rms_N;


// The binomial floor of interval_coverage.hpp at a 1 % false-alarm rate.
int min_hits(int n) { return test::min_hits(n, 0.01); }

class Diagnosis : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { FLAGS_minloglevel = 3; }
};

}  // namespace

namespace {
// Every normal-test effect: named, E unbiased, hidden sizes inside their intervals, the error
// down to the log's own noise. `creep_sizes_must_hold`: see the known defect below.
void check_effect_cases(bool creep_sizes_must_hold) {
  const auto cases = effect_cases();
  int right = 0, e_ok = 0, biased_before = 0, at_noise = 0;
  int sizes[2] = {0, 0}, sizes_inside[2] = {0, 0};  // [0] compliance, drift, offset; [1] creep
  std::string misses, outside, off_noise;  // counted: the suite asks for >= 90 %
  for (const auto& c : cases) {
    const VirtualRun run = simulate_apparatus(c.config);
    const auto r = diagnose(run.log);
    ASSERT_TRUE(r.usable) << r.message;
    bool ok = r.effects_found.size() == c.expect.size();
    for (const auto& e : c.expect) ok = ok && has(r.effects_found, e);
    right += ok;
    const double before = param(r.before, "E_Pa") / c.config.pair.E_Pa, after = param(r.after, "E_Pa") / c.config.pair.E_Pa;
    e_ok += std::abs(after - 1) < 0.03;
    biased_before += std::abs(before - 1) > std::abs(after - 1);
    const std::string label = c.label + " seed " + std::to_string(c.config.seed);
    if (ok) {
      // the size of each hidden effect: the simulator's value inside the reported interval
      for (const auto& h : hidden_effects(c.config)) {
        const auto* p = r.after.find(h.parameter);
        ASSERT_NE(p, nullptr) << label << ": " << h.parameter;
        const int g = h.effect == "creep" ? 1 : 0;
        ++sizes[g];
        const bool inside = p->ci95_low <= h.truth && h.truth <= p->ci95_high;
        sizes_inside[g] += inside;
        if (!inside) {
          char line[256];
          std::snprintf(line, sizeof line, "\n  %s: %s true %.4g, found %.4g [%.4g, %.4g]", label.c_str(),
                        h.parameter.c_str(), h.truth, p->value, p->ci95_low, p->ci95_high);
          outside += line;
        }
      }
      // and the error comes down to the noise this log was given (±10 %: the fit's few
      // parameters take ~0.3 % of 2000 rows' variance; k by central differences, ~1 %)
      const double noise = realised_noise_rms_N(run, c.config);
      const double ratio = r.error_after.rmse_N / noise;
      at_noise += ratio > 0.9 && ratio < 1.1;
      if (!(ratio > 0.9 && ratio < 1.1))
        off_noise += "\n  " + label + ": error before " + std::to_string(r.error_before.rmse_N) + " N, after " +
                     std::to_string(r.error_after.rmse_N) + " N, the log's noise " + std::to_string(noise) + " N";
    }
    if (!ok || std::abs(after - 1) >= 0.03) {
      std::string found;
      for (const auto& e : r.effects_found) found += e + " ";
      misses += "\n  " + label + ": found [" + found + "] E/E_true " + std::to_string(before) + " -> " + std::to_string(after);
    }
  }
  const double n = double(cases.size());
  EXPECT_GE(right / n, 0.9) << right << " of " << cases.size() << misses;
  EXPECT_GE(e_ok / n, 0.9) << e_ok << " of " << cases.size() << misses;
  std::printf("normal effects: %d of %zu named right, E within 3 %% in %d%s\n", right, cases.size(), e_ok, misses.c_str());
  EXPECT_GE(biased_before / n, 0.9) << "the base fit should be biased by the effect";
  EXPECT_GE(sizes_inside[0], min_hits(sizes[0]))
      << "compliance, drift, offset: hidden sizes inside the 95 % interval in " << sizes_inside[0] << " of " << sizes[0]
      << outside;
  // creep is timed from the hold's start, which the diagnosis takes from the log's phases
  // (inferred here: the virtual log has no phase column); see CreepSizeIsRecoveredWhenTheHoldIsKnown.
  // The segmentation once put a hold's start 3-8 rows late (6 of 20 creep sizes inside); it
  // now places a hold's ends at the force's and the arm's corner (issue 16). Asserted in
  // CreepSizesAreInsideTheirIntervalsWithInferredPhases.
  if (creep_sizes_must_hold)
    EXPECT_GE(sizes_inside[1], min_hits(sizes[1]))
      << "creep: hidden sizes (amplitude, time) inside the 95 % interval in " << sizes_inside[1] << " of " << sizes[1]
      << outside;
  EXPECT_EQ(at_noise, right) << "error after within 10 % of the log's own noise in " << at_noise << " of " << right
                             << " rightly named logs" << off_noise;
  std::printf("hidden sizes inside their 95 %% interval: %d of %d (creep %d of %d)%s\nerror after at the noise level: "
              "%d of %d%s\n", sizes_inside[0], sizes[0], sizes_inside[1], sizes[1], outside.c_str(), at_noise, right,
              off_noise.c_str());
}

}  // namespace

TEST_F(Diagnosis, NamesTheUndeclaredEffectAndUnbiasesE) { check_effect_cases(false); }

// The same cases with the creep sizes checked: the hold's start comes from the inferred phases.
TEST_F(Diagnosis, CreepSizesAreInsideTheirIntervalsWithInferredPhases) { check_effect_cases(true); }

// The same creep logs with the true phases written into the log (as a bench that logs its
// phase column does): the hold starts where the simulator's creep starts, and amplitude and
// time must come back inside their intervals. Against NamesTheUndeclaredEffectAndUnbiasesE's
// creep cases (phases inferred from the data) this separates the creep model from the
// phase inference.
TEST_F(Diagnosis, CreepSizeIsRecoveredWhenTheHoldIsKnown) {
  int n = 0, inside = 0;
  std::string outside;
  for (std::uint64_t seed : {11u, 12u})
    for (double m : {1.0, 2.5}) {
      Config c = with_hold(lbs_normal_test(seed));
      c.effects.creep_law = CreepLaw::logarithmic;
      c.effects.creep_amplitude_m = 15e-9 * m;
      VirtualRun run = simulate_apparatus(c);
      run.log.phases = phase_ranges(run.true_phase, run.true_direction);
      run.log.phases_from_column = true;
      const auto r = diagnose(run.log);
      ASSERT_TRUE(has(r.effects_found, "creep")) << "seed " << seed;
      for (const auto& h : hidden_effects(c)) {
        const auto* p = r.after.find(h.parameter);
        ASSERT_NE(p, nullptr) << h.parameter;
        ++n;
        const bool in = p->ci95_low <= h.truth && h.truth <= p->ci95_high;
        inside += in;
        if (!in) outside += "\n  seed " + std::to_string(seed) + " " + h.parameter + ": " + std::to_string(p->value);
      }
    }
  EXPECT_GE(inside, min_hits(n)) << inside << " of " << n << outside;
}

TEST_F(Diagnosis, CleanLogsNameNothingAndAreWhite) {
  int none = 0, white = 0, total = 0;
  for (std::uint64_t seed = 21; seed <= 30; ++seed) {
    const Config c = seed % 2 ? lbs_normal_test(seed) : with_hold(lbs_normal_test(seed));
    const VirtualRun run = simulate_apparatus(c);
    const auto r = diagnose(run.log);
    ++total;
    // nothing to find: the residual is the log's own noise (±10 %)
    if (r.effects_found.empty()) {
      EXPECT_NEAR(r.error_after.rmse_N / realised_noise_rms_N(run, c), 1.0, 0.1) << "seed " << seed;
      EXPECT_DOUBLE_EQ(r.error_after.rmse_N, r.error_before.rmse_N) << "seed " << seed << ": nothing added";
    }
    none += r.effects_found.empty();
    white += !r.unexplained_structure;
    EXPECT_NEAR(param(r.after, "E_Pa") / c.pair.E_Pa, 1.0, 0.01);
  }
  EXPECT_GE(double(none) / total, 0.95);
  EXPECT_GE(double(white) / total, 0.9);
}

TEST_F(Diagnosis, RippleAndStepAreReportedUnexplainedNotForcedOntoAnEffect) {
  Config ripple = lbs_normal_test(31);
  ripple.disturbances.ripple_amplitude_N = 0.05;
  ripple.disturbances.ripple_period_s = 40;
  const auto r1 = diagnose(simulate_apparatus(ripple).log);
  EXPECT_TRUE(r1.unexplained_structure);
  EXPECT_TRUE(r1.effects_found.empty());
  EXPECT_NE(r1.unexplained_where.find("periodic"), std::string::npos) << r1.unexplained_where;
  const auto j = to_json(r1);
  EXPECT_TRUE(j.at("unexplained_structure").get<bool>());
  EXPECT_TRUE(j.contains("unexplained_where"));

  Config step = lbs_normal_test(32);
  step.disturbances.step_m = 0.1e-6;
  step.disturbances.step_at_force_N = 4.0;
  const auto r2 = diagnose(simulate_apparatus(step).log);
  EXPECT_TRUE(r2.unexplained_structure);
  EXPECT_TRUE(r2.effects_found.empty());
  EXPECT_FALSE(r2.unexplained_where.empty());
}

TEST_F(Diagnosis, PlainHertzLeavesLowForceStructureTracedToTheAsperityLayer) {
  const Config c = lbs_normal_test(41);
  DiagnosisSettings s;
  s.base_law = "hertz";
  const VirtualRun run = simulate_apparatus(c);
  const auto r = diagnose(run.log, s);
  const auto& base = r.steps.front().verdict;
  ASSERT_FALSE(base.white);
  // the worst force bin of the plain Hertz residual is at low force (the layer's range, ~3 F_c)
  const BinMean* worst = nullptr;
  for (const auto& b : base.force_bins)
    if (!worst || std::abs(b.mean_z) > std::abs(worst->mean_z)) worst = &b;
  ASSERT_NE(worst, nullptr);
  EXPECT_LT(worst->lo, 3 * c.grain.asperity_crush_force_N);
  ASSERT_FALSE(r.effects_found.empty());
  EXPECT_EQ(r.effects_found.front(), "asperity_layer");
  EXPECT_FALSE(r.unexplained_structure);
  EXPECT_LT(r.error_after.rmse_N, 0.5 * r.error_before.rmse_N);
  EXPECT_NEAR(param(r.after, "plastic_offset_m") / c.grain.plastic_offset_m, 1.0, 0.1);
  EXPECT_NEAR(param(r.after, "E_Pa") / c.pair.E_Pa, 1.0, 0.03);
  // the layer the simulator built (δ0 (1 − e^{−F/F_c})): its two sizes inside their intervals
  for (const auto& [name, truth] : {std::pair{"plastic_offset_m", c.grain.plastic_offset_m},
                                    std::pair{"soft_start_force_N", c.grain.asperity_crush_force_N}}) {
    const auto* p = r.after.find(name);
    ASSERT_NE(p, nullptr) << name;
    EXPECT_LE(p->ci95_low, truth) << name << " " << p->value;
    EXPECT_GE(p->ci95_high, truth) << name << " " << p->value;
  }
  // and the error down to this log's own noise (±10 %)
  EXPECT_NEAR(r.error_after.rmse_N / realised_noise_rms_N(run, c), 1.0, 0.1)
      << "after " << r.error_after.rmse_N << " N, noise " << realised_noise_rms_N(run, c) << " N";
}

TEST_F(Diagnosis, TangentialSlipHardeningIsFoundAndMuUnbiased) {
  Config c = lbs_tangential_test(10.0, 51);
  c.effects.slip_hardening_per_m = 1000;
  const auto r = diagnose(simulate_apparatus(c).log);
  EXPECT_TRUE(has(r.effects_found, "slip_hardening"));
  EXPECT_GT(std::abs(param(r.before, "mu") - c.grain.mu), 0.01);
  EXPECT_NEAR(param(r.after, "mu"), c.grain.mu, 0.01);
}

TEST_F(Diagnosis, ReportsWhyItCannotDiagnose) {
  ApparatusLog log = simulate_apparatus(lbs_normal_test(1)).log;
  log.time_s.resize(30), log.normal_disp_m.resize(30), log.normal_force_N.resize(30);
  log.tangential_disp_m.resize(30), log.tangential_force_N.resize(30);
  const auto r = diagnose(log);
  EXPECT_FALSE(r.usable);
  EXPECT_FALSE(r.message.empty());
}
