// Hardin power-law fit: exact recovery without noise, and the coverage of the 95%
// intervals over many synthetic pressure series with a known multiplicative noise
// (the frequentist definition of the interval: it must contain the truth ~95% of the time).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lib/fit/hardin.hpp"

using graincal::fit::fit_hardin;
using graincal::fit::hardin_G;

TEST(HardinFit, RecoversExactPowerLaw) {
  const std::vector<double> p = {25e3, 50e3, 100e3, 200e3, 300e3};
  std::vector<double> G;
  for (double pi : p) G.push_back(80e6 * std::pow(pi / 1e5, 0.47));
  const auto f = fit_hardin(p, G);
  EXPECT_NEAR(f.A_Pa, 80e6, 80e6 * 1e-10);
  EXPECT_NEAR(f.n, 0.47, 1e-10);
  EXPECT_NEAR(hardin_G(f, 150e3), 80e6 * std::pow(1.5, 0.47), 1.0);
  EXPECT_EQ(f.reference_pressure_Pa, 1e5);
}

TEST(HardinFit, IntervalsCoverTruthAtNominalRate) {
  const std::vector<double> p = {25e3, 50e3, 100e3, 200e3, 300e3};
  const double A = 60e6, n = 0.5, sigma = 0.05;
  std::mt19937_64 rng(12345);
  std::normal_distribution<double> noise(0.0, sigma);
  const int trials = 4000;
  int cover_n = 0, cover_A = 0;
  double mean_n = 0;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> G;
    for (double pi : p) G.push_back(A * std::pow(pi / 1e5, n) * std::exp(noise(rng)));
    const auto f = fit_hardin(p, G);
    ASSERT_TRUE(f.has_intervals);
    cover_n += f.n_low <= n && n <= f.n_high;
    cover_A += f.A_low_Pa <= A && A <= f.A_high_Pa;
    mean_n += f.n / trials;
  }
  // binomial sd of the coverage at 4000 trials: 0.0034; allow 4 sd
  EXPECT_NEAR(double(cover_n) / trials, 0.95, 0.014);
  EXPECT_NEAR(double(cover_A) / trials, 0.95, 0.014);
  EXPECT_NEAR(mean_n, n, 0.005);  // unbiased slope
}

TEST(HardinFit, RejectsBadInput) {
  EXPECT_THROW(fit_hardin({1e5}, {1e8}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 2e5}, {1e8}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, -2e5}, {1e8, 1e8}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 1e5, 1e5}, {1e8, 1.1e8, 0.9e8}), std::invalid_argument);
  const auto two = fit_hardin({1e5, 4e5}, {1e8, 2e8});
  EXPECT_FALSE(two.has_intervals);
  EXPECT_NEAR(two.n, 0.5, 1e-12);
}
