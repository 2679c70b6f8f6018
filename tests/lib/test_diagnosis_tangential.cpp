// Tangential diagnosis on virtual-apparatus logs (truth = the simulator's configuration,
// never read by the diagnosis): clean logs name nothing and test white although the
// load cell reads in 0.02 N steps (the plateau at mu N sits on one or two levels);
// an undeclared series compliance of the tangential arm is named on logs with a reversal
// and mu comes out within 0.01 of the truth.
#include <gtest/gtest.h>

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/diagnosis/diagnosis.hpp"

using namespace graincal;
using namespace graincal::apparatus;
using namespace graincal::diagnosis;

namespace {
double mu_of(const fit::FitSummary& s) {
  const auto* p = s.find("mu");
  return p ? p->value : std::nan("");
}
std::string found(const DiagnosisResult& r) {
  std::string f;
  for (const auto& e : r.effects_found) f += e + " ";
  return f;
}
class DiagnosisTangential : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { FLAGS_minloglevel = 3; }
};
}  // namespace

TEST_F(DiagnosisTangential, CleanLogsNameNothingAndAreWhiteDespiteForceQuantisation) {
  int none = 0, white = 0, total = 0;
  std::string misses;
  for (std::uint64_t seed = 300; seed < 340; ++seed) {
    const double N = seed % 2 ? 10.0 : 5.0;  // 10 N: with a reversal
    const Config c = lbs_tangential_test(N, seed);
    const auto r = diagnose(simulate_apparatus(c).log);
    ASSERT_TRUE(r.usable) << r.message;
    ++total;
    none += r.effects_found.empty();
    white += !r.unexplained_structure;
    if (!r.effects_found.empty() || r.unexplained_structure)
      misses += "\n  seed " + std::to_string(seed) + " found [" + found(r) + "] " + r.unexplained_where;
    EXPECT_NEAR(mu_of(r.after), c.grain.mu, 0.005) << "seed " << seed;
  }
  EXPECT_GE(double(none) / total, 0.95) << none << " of " << total << misses;
  EXPECT_GE(double(white) / total, 0.9) << white << " of " << total << misses;
}

TEST_F(DiagnosisTangential, TangentialComplianceIsNamedOnReversalLogsAndMuUnbiased) {
  int right = 0, mu_ok = 0, total = 0;
  for (std::uint64_t seed = 350; seed < 360; ++seed) {
    Config c = lbs_tangential_test(10.0, seed);
    c.effects.tangential_compliance_m_per_N = 1e-7 * double(1 + seed % 3);
    const auto r = diagnose(simulate_apparatus(c).log);
    ASSERT_TRUE(r.usable) << r.message;
    ++total;
    const bool ok = !r.effects_found.empty() && r.effects_found.front() == "tangential_compliance";
    right += ok;
    mu_ok += std::abs(mu_of(r.after) - c.grain.mu) < 0.01;
    if (!ok) ADD_FAILURE() << "seed " << seed << " found " << found(r) << " (counted; >= 90 % asked)";
    if (ok) {
      const auto* C = r.after.find("tangential_compliance_m_per_N");
      ASSERT_NE(C, nullptr);
      EXPECT_NEAR(C->value / c.effects.tangential_compliance_m_per_N, 1.0, 0.3) << "seed " << seed;
    }
  }
  EXPECT_GE(double(right) / total, 0.9) << right << " of " << total;
  EXPECT_GE(double(mu_ok) / total, 0.9) << mu_ok << " of " << total;
}
