// Residual tests against their distributions under the null and against structure of
// known form (AR(1), a sine, a step in the mean).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "lib/diagnosis/residual_tests.hpp"

using namespace graincal::diagnosis;

namespace {
std::vector<double> gaussian(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  std::vector<double> z(n);
  for (double& v : z) v = g(rng);
  return z;
}
std::vector<double> ramp(std::size_t n) {
  std::vector<double> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = 0.5 * double(i);
  return t;
}
}  // namespace

TEST(ResidualTests, WhiteNoiseIsWhiteAtTheStatedFalseAlarmRate) {
  int white = 0;
  const std::size_t n = 800;
  const auto t = ramp(n);
  for (unsigned seed = 1; seed <= 200; ++seed) {
    const auto z = gaussian(n, seed);
    white += test_residuals(z, z, t, t).white ? 1 : 0;
  }
  // alpha = 0.01 overall (Bonferroni is conservative): expect <= ~2 false alarms in 200.
  EXPECT_GE(white, 195);
}

TEST(ResidualTests, RunsTestMatchesHandCountAndFlagsClusteredSigns) {
  // + + + - - - + + + - - - ... : n1 = n2 = 30, runs = 20; mean = 2·30·30/60 + 1 = 31,
  // var = 2·900·(1800−60)/(3600·59) = 14.746 → z = (20 − 31)/3.840 = −2.865.
  std::vector<double> z;
  for (int b = 0; b < 20; ++b)
    for (int i = 0; i < 3; ++i) z.push_back(b % 2 ? -1.0 : 1.0);
  const auto r = runs_test(z);
  EXPECT_NEAR(r.statistic, (20.0 - 31.0) / std::sqrt(2.0 * 900 * (1800 - 60) / (3600.0 * 59)), 1e-9);
  EXPECT_NEAR(r.p_value, 0.5 * std::erfc(2.8645 / std::sqrt(2.0)), 2e-4);
  // exact zeros (quantised readings) are dropped, not counted as a sign
  std::vector<double> with_zeros = z;
  with_zeros.insert(with_zeros.begin() + 5, 0.0);
  EXPECT_DOUBLE_EQ(runs_test(with_zeros).statistic, r.statistic);
}

TEST(ResidualTests, LjungBoxFlagsAutoregressiveNoise) {
  auto e = gaussian(1000, 7);
  std::vector<double> z(e.size());
  z[0] = e[0];
  for (std::size_t i = 1; i < z.size(); ++i) z[i] = 0.4 * z[i - 1] + e[i];
  const auto r = ljung_box_test(z, 20);
  EXPECT_LT(r.p_value, 1e-10);
  EXPECT_GT(ljung_box_test(e, 20).p_value, 1e-3);
}

TEST(ResidualTests, FisherGFindsASineAndItsPeriod) {
  const std::size_t n = 1200;
  auto z = gaussian(n, 11);
  const auto t = ramp(n);
  for (std::size_t i = 0; i < n; ++i) z[i] += 0.4 * std::sin(2 * std::numbers::pi * t[i] / 37.5);
  double period = 0;
  const auto r = fisher_g_test(z, 0.5, &period);
  EXPECT_LT(r.p_value, 1e-8);
  EXPECT_NEAR(period, 37.5, 0.03 * 37.5);
  // Under the null g's p-value is about uniform: the first-term bound is slightly
  // conservative, so about 5 % (not more) fall below 0.05.
  int below = 0;
  for (unsigned s = 1; s <= 300; ++s) below += fisher_g_test(gaussian(n, 1000 + s), 0.5).p_value < 0.05 ? 1 : 0;
  EXPECT_LE(below, 30);
  EXPECT_GE(below, 3);
}

TEST(ResidualTests, BinnedMeansFlagATrendAndSayWhere) {
  const std::size_t n = 1000;
  auto z = gaussian(n, 5);
  std::vector<double> force(n);
  for (std::size_t i = 0; i < n; ++i) force[i] = 10.0 * double(i) / double(n);
  for (std::size_t i = 0; i < n; ++i)
    if (force[i] < 1.0) z[i] += 1.0;  // a misfit below 1 N
  const auto v = test_residuals(z, z, force, ramp(n));
  EXPECT_FALSE(v.white);
  double worst = 0, where = -1;
  for (const auto& b : v.force_bins)
    if (std::abs(b.mean_z) > worst) worst = std::abs(b.mean_z), where = b.hi;
  EXPECT_LE(where, 1.0);
  EXPECT_NEAR(worst, 1.0, 0.3);
}
