// The data's tangent stiffness dF/dδ (lib/fit/tangent_stiffness.hpp): a moving-window
// least-squares slope from running sums, checked against GSL's gsl_fit_linear on every
// window (the second method), and against Hertz's 2E*a on a noiseless Hertz branch.
#include <gtest/gtest.h>
#include <gsl/gsl_fit.h>

#include <cmath>
#include <random>

#include "lib/fit/tangent_stiffness.hpp"
#include "lib/laws/hertz.hpp"

using namespace graincal;

TEST(FitTangentStiffness, RunningSumSlopeMatchesGslPerWindow) {
  // a bench-like loading branch: δ ~ 2–7 µm quantised at 0.01 µm, F to 10 N with noise
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.004);
  std::vector<double> d, f;
  for (int i = 0; i < 2500; ++i) {
    const double x = 2e-6 + 2e-9 * i;
    d.push_back(std::round(x / 1e-8) * 1e-8);
    f.push_back(std::round((10.0 * std::pow((x - 2e-6) / 5e-6, 1.5) + noise(rng)) / 0.02) * 0.02);
  }
  for (std::size_t hw : {5u, 62u}) {
    const auto k = fit::smoothed_derivative(d, f, hw);
    ASSERT_EQ(k.size(), d.size());
    for (std::size_t i = 0; i < d.size(); i += 7) {
      const std::size_t lo = i >= hw ? i - hw : 0, hi = std::min(d.size(), i + hw + 1);
      double c0, c1, cov00, cov01, cov11, sumsq;
      gsl_fit_linear(d.data() + lo, 1, f.data() + lo, 1, hi - lo, &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
      EXPECT_NEAR(k[i], c1, 1e-9 * std::abs(c1) + 1e-3) << "row " << i << " half width " << hw;
    }
  }
}

TEST(FitTangentStiffness, NoiselessHertzBranchGivesTwoEStarA) {
  const double E_star = 35e9, R_star = 0.38e-3;
  std::vector<double> d, f;
  for (int i = 1; i <= 2000; ++i) {
    const double delta = 2.5e-9 * i;
    d.push_back(delta);
    f.push_back(laws::hertz_force(delta, E_star, R_star));
  }
  const auto k = fit::smoothed_derivative(d, f, 10);
  // a ±10-row window on a curve that stiffens as √δ: the slope is exact to O((window/δ)²)
  for (std::size_t i = 100; i < d.size(); i += 100)
    EXPECT_NEAR(k[i] / laws::hertz_tangent_stiffness(d[i], E_star, R_star), 1.0, 1e-3) << "row " << i;
  EXPECT_TRUE(std::isnan(fit::smoothed_derivative({1.0, 2.0}, {1.0, 2.0}, 3)[0]));  // too few points: no slope
}
