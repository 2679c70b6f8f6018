// Diagnosis on virtual-apparatus logs whose effects the log does not declare: the truth
// is the simulator's configuration, never read by the diagnosis.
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

class Diagnosis : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { FLAGS_minloglevel = 3; }
};

}  // namespace

TEST_F(Diagnosis, NamesTheUndeclaredEffectAndUnbiasesE) {
  const auto cases = effect_cases();
  int right = 0, e_ok = 0, biased_before = 0;
  std::string misses;  // counted: the suite asks for >= 90 %
  for (const auto& c : cases) {
    const auto r = diagnose(simulate_apparatus(c.config).log);
    ASSERT_TRUE(r.usable) << r.message;
    bool ok = r.effects_found.size() == c.expect.size();
    for (const auto& e : c.expect) ok = ok && has(r.effects_found, e);
    right += ok;
    const double before = param(r.before, "E_Pa") / c.config.pair.E_Pa, after = param(r.after, "E_Pa") / c.config.pair.E_Pa;
    e_ok += std::abs(after - 1) < 0.03;
    biased_before += std::abs(before - 1) > std::abs(after - 1);
    EXPECT_LE(r.error_after.rmse_N, r.error_before.rmse_N * 1.0001) << c.label;
    if (!ok || std::abs(after - 1) >= 0.03) {
      std::string found;
      for (const auto& e : r.effects_found) found += e + " ";
      misses += "\n  " + c.label + " seed " + std::to_string(c.config.seed) + ": found [" + found + "] E/E_true " +
                std::to_string(before) + " -> " + std::to_string(after);
    }
  }
  const double n = double(cases.size());
  EXPECT_GE(right / n, 0.9) << right << " of " << cases.size() << misses;
  EXPECT_GE(e_ok / n, 0.9) << e_ok << " of " << cases.size() << misses;
  std::printf("normal effects: %d of %zu named right, E within 3 %% in %d%s\n", right, cases.size(), e_ok, misses.c_str());
  EXPECT_GE(biased_before / n, 0.9) << "the base fit should be biased by the effect";
}

TEST_F(Diagnosis, CleanLogsNameNothingAndAreWhite) {
  int none = 0, white = 0, total = 0;
  for (std::uint64_t seed = 21; seed <= 30; ++seed) {
    const Config c = seed % 2 ? lbs_normal_test(seed) : with_hold(lbs_normal_test(seed));
    const auto r = diagnose(simulate_apparatus(c).log);
    ++total;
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
  const auto r = diagnose(simulate_apparatus(c).log, s);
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
