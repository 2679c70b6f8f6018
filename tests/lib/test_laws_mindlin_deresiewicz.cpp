// Mindlin–Deresiewicz history law: the virgin stiffness 3μN/(2δ_slip) (Johnson 1985 §7.3),
// the Coulomb limit, Masing's doubled branch, and agreement with the virtual apparatus's
// independent Masing-memory implementation (lib/apparatus/masing_memory.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "lib/apparatus/masing_memory.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"

using namespace graincal::laws;

TEST(LawsMindlinDeresiewicz, InitialStiffnessAndCoulombLimit) {
  const double mu = 0.21, N = 5.0, ds = 3.7e-6;
  MindlinDeresiewiczHistory law(mu, N, ds);
  law.force(0.0);
  const double h = 1e-12;
  EXPECT_NEAR(law.force(h) / h / (3 * mu * N / (2 * ds)), 1.0, 1e-5);
  EXPECT_NEAR(law.initial_stiffness_N_per_m(), 3 * mu * N / (2 * ds), 1e-9);
  EXPECT_DOUBLE_EQ(law.force(2 * ds), mu * N);   // full sliding
  EXPECT_DOUBLE_EQ(law.force(40e-6), mu * N);    // stays at the limit
}

TEST(LawsMindlinDeresiewicz, MasingBranchIsVirgiCurveDoubled) {
  const double mu = 0.3, N = 2.0, ds = 2e-6;
  MindlinDeresiewiczHistory law(mu, N, ds);
  law.force(0.0);
  const double dr = 1.0e-6;  // reverse in partial slip
  const double Tr = law.force(dr);
  EXPECT_NEAR(Tr, mu * N * (1 - std::pow(1 - dr / ds, 1.5)), 1e-12);
  // going back by u: T = Tr − 2 f(u/2)
  const double u = 0.6e-6;
  const double T = law.force(dr - u);
  EXPECT_NEAR(T, Tr - 2 * mu * N * (1 - std::pow(1 - u / 2 / ds, 1.5)), 1e-12);
  // after a full-slip forward leg, reversing all the way reaches −μN
  MindlinDeresiewiczHistory full(mu, N, ds);
  for (double d = 0; d <= 10e-6; d += 0.1e-6) full.force(d);
  double last = 0;
  for (double d = 10e-6; d >= -5e-6; d -= 0.1e-6) last = full.force(d);
  EXPECT_NEAR(last, -mu * N, 1e-12);
}

TEST(LawsMindlinDeresiewicz, AgreesWithVirtualApparatusMasingMemory) {
  const double mu = 0.21, N = 10.0, ds = 5.9e-6;
  MindlinDeresiewiczHistory law(mu, N, ds);
  graincal::apparatus::MasingMemory memory;
  std::vector<double> path;
  for (double d = 0; d <= 20e-6; d += 0.05e-6) path.push_back(d);
  for (double d = 20e-6; d >= 0; d -= 0.05e-6) path.push_back(d);
  double prev = 0;
  int dir = 1;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const double d = path[i];
    if (i > 0) {
      const int now = d > prev ? 1 : -1;
      if (now != dir) memory.reverse(prev, ds), dir = now;
    }
    const double T = law.force(d);
    const double ref = mu * N * memory.ratio(d, ds);
    memory.commit(d);
    EXPECT_NEAR(T, ref, 1e-9 * mu * N) << "at " << d;
    prev = d;
  }
}

TEST(LawsMindlinDeresiewicz, RejectsBadParameters) {
  try {
    MindlinDeresiewiczHistory law(-0.1, 5.0, 1e-6);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mu = -0.1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MindlinDeresiewiczHistory(0.2, 0.0, 1e-6), std::invalid_argument);
  EXPECT_THROW(MindlinDeresiewiczHistory(0.2, 1.0, 0.0), std::invalid_argument);
}
