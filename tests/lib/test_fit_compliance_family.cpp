// Frame compliance alone (a spring in series with the contact, δ_measured = δ_contact + C·F)
// is outside the fit's law: the fit must still give its answer, biased, with a note that
// the residual is structured and that the diagnosis names the effect; never nothing.
// Reference: the generator's known truth (lib/apparatus, its own compliance model): the
// compliance adds C·F to every displacement, so the apparent contact is softer and the
// fitted modulus falls below the true one. A family of 20 seeds, and a control family
// without compliance in which the note is a false alarm.
#include <gtest/gtest.h>

#include <string>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/normal_fit.hpp"

using namespace graincal;

namespace {

// The case: E 70 GPa, R 0.8 and 0.9 mm, a 0.3 um asperity layer, C = 6e-8 m/N.
apparatus::Config compliance_case(std::uint64_t seed, double compliance_m_per_N) {
  auto c = apparatus::lbs_normal_test(seed);
  c.pair.E_Pa = 70e9;
  c.pair.radius1_m = 0.8e-3;
  c.pair.radius2_m = 0.9e-3;
  c.grain.plastic_offset_m = 0.3e-6;
  c.effects.normal_compliance_m_per_N = compliance_m_per_N;
  return c;
}

bool has_structured_note(const fit::FitSummary& s) {
  for (const auto& n : s.notes)
    if (n.find("residual is structured") != std::string::npos && n.find("graincal diagnose") != std::string::npos)
      return true;
  return false;
}

}  // namespace

TEST(FitComplianceFamily, GivesABiasedAnswerWithTheStructuredResidualNote) {
  constexpr int kSeeds = 20;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const auto run = apparatus::simulate_apparatus(compliance_case(seed, 6e-8));
    const auto r = fit::fit_normal_test(run.log);
    const std::string what = "seed " + std::to_string(seed) + ": " + r.summary.message;
    ASSERT_TRUE(r.summary.usable || r.summary.point_estimate) << what;
    const auto* E = r.summary.find("E_Pa");
    ASSERT_NE(E, nullptr) << what;
    EXPECT_TRUE(std::isfinite(E->value)) << what;
    // Softer than the truth: with 6e-8 m/N over 10 N the frame adds 0.6 um to some 5 um.
    EXPECT_LT(E->value, 0.95 * 70e9) << what;
    EXPECT_GT(E->value, 0.3 * 70e9) << what;
    EXPECT_TRUE(has_structured_note(r.summary)) << what;
  }
}

// Without the compliance the fit describes the data: the note is a false alarm, allowed in
// at most 2 of 20 seeds (the binomial tail of a rare event, not a tuned count).
TEST(FitComplianceFamily, NoStructuredNoteWithoutCompliance) {
  constexpr int kSeeds = 20;
  int alarms = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const auto run = apparatus::simulate_apparatus(compliance_case(seed, 0.0));
    const auto r = fit::fit_normal_test(run.log);
    ASSERT_TRUE(r.summary.usable) << "seed " << seed << ": " << r.summary.message;
    EXPECT_NEAR(r.summary.find("E_Pa")->value / 70e9, 1.0, 0.03) << "seed " << seed;
    alarms += has_structured_note(r.summary) ? 1 : 0;
  }
  EXPECT_LE(alarms, 2);
}
