// Hardin power-law fit: exact recovery without noise, the coverage of the 95% intervals over
// many synthetic pressure series with a known multiplicative noise (the frequentist
// definition of the interval: it must contain the truth ~95% of the time), and, on one noisy
// series, the second method: the least-squares line from its normal equations written out
// here, with Student-t quantiles from the tables (not from GSL's inverse CDF).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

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

TEST(HardinFit, IsTheNormalEquationsLineWithStudentTIntervals) {
  const std::vector<double> p = {25e3, 50e3, 100e3, 200e3, 400e3};
  const std::vector<double> G = {41.2e6, 57.9e6, 77.0e6, 108.3e6, 146.1e6};
  // y = ln G = c0 + c1 x, x = ln(p/p_a): c1 = Sxy/Sxx, c0 = ȳ − c1 x̄, s² = SSR/(m − 2),
  // se(c1) = s/√Sxx, se(c0) = s √(1/m + x̄²/Sxx)
  const double m = 5;
  double mx = 0, my = 0;
  for (int i = 0; i < 5; ++i) { mx += std::log(p[i] / 1e5) / m; my += std::log(G[i]) / m; }
  double sxx = 0, sxy = 0;
  for (int i = 0; i < 5; ++i) {
    sxx += std::pow(std::log(p[i] / 1e5) - mx, 2);
    sxy += (std::log(p[i] / 1e5) - mx) * (std::log(G[i]) - my);
  }
  const double c1 = sxy / sxx, c0 = my - c1 * mx;
  double ssr = 0;
  for (int i = 0; i < 5; ++i) ssr += std::pow(std::log(G[i]) - c0 - c1 * std::log(p[i] / 1e5), 2);
  const double s = std::sqrt(ssr / 3), se1 = s / std::sqrt(sxx), se0 = s * std::sqrt(1 / m + mx * mx / sxx);
  ASSERT_GT(s, 0.01);  // a noisy series: the intervals have a width to check
  // t_{0.975, 3} and t_{0.95, 3} (two-sided 95% and 90%, 3 degrees of freedom)
  for (const auto& [conf, t] : {std::pair{0.95, 3.182446305284263}, std::pair{0.90, 2.353363434801823}}) {
    const auto f = fit_hardin(p, G, 1e5, conf);
    ASSERT_TRUE(f.has_intervals);
    EXPECT_EQ(f.points, 5u);
    EXPECT_EQ(f.confidence, conf);
    EXPECT_NEAR(f.n, c1, 1e-12);
    EXPECT_NEAR(f.A_Pa, std::exp(c0), 1e-12 * std::exp(c0));
    EXPECT_NEAR(f.relative_scatter, s, 1e-12);
    EXPECT_NEAR(f.n_low, c1 - t * se1, 1e-10) << conf;
    EXPECT_NEAR(f.n_high, c1 + t * se1, 1e-10) << conf;
    // A's interval is exp of ln A's: asymmetric about A, symmetric in ln A
    EXPECT_NEAR(f.A_low_Pa, std::exp(c0 - t * se0), 1e-10 * std::exp(c0)) << conf;
    EXPECT_NEAR(f.A_high_Pa, std::exp(c0 + t * se0), 1e-10 * std::exp(c0)) << conf;
    EXPECT_NEAR(std::log(f.A_high_Pa / f.A_Pa), std::log(f.A_Pa / f.A_low_Pa), 1e-10);
  }
  // another reference pressure moves A along the law and leaves n
  const auto f = fit_hardin(p, G, 1e3);
  EXPECT_NEAR(f.n, c1, 1e-12);
  EXPECT_NEAR(f.A_Pa, std::exp(c0) * std::pow(1e3 / 1e5, c1), 1e-10 * f.A_Pa);
  EXPECT_NEAR(hardin_G(f, 123e3), std::exp(c0 + c1 * std::log(1.23)), 1e-9 * std::exp(c0));
}

TEST(HardinFit, RejectsBadInput) {
  EXPECT_THROW(fit_hardin({1e5}, {1e8}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 2e5}, {1e8}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, -2e5}, {1e8, 1e8}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 1e5, 1e5}, {1e8, 1.1e8, 0.9e8}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 2e5}, {1e8, std::nan("")}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 2e5}, {1e8, 0.0}), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 2e5}, {1e8, 2e8}, 0.0), std::invalid_argument);
  EXPECT_THROW(fit_hardin({1e5, 2e5}, {1e8, 2e8}, 1e5, 1.0), std::invalid_argument);
  const auto two = fit_hardin({1e5, 4e5}, {1e8, 2e8});
  EXPECT_FALSE(two.has_intervals);
  EXPECT_NEAR(two.n, 0.5, 1e-12);
  EXPECT_NEAR(two.A_Pa, 1e8, 1e-6);  // the line through both points: G(p_a) = 1e8
  EXPECT_EQ(two.n_low, two.n);
  EXPECT_EQ(two.n_high, two.n);
}
