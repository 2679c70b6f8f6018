// G_max targets and error measures against hand-computed numbers.
#include <gtest/gtest.h>

#include <cmath>

#include "lib/pipeline/gmax_target.hpp"

using namespace graincal::pipeline;

TEST(PipelineTarget, HardinRichartRoundGrainedSand) {
  GmaxTarget t;  // 6908 (2.17 − e)²/(1 + e) p′^0.5, kPa
  t.validate();
  // e = 0.6, p′ = 100 kPa: 6908 · 1.57² / 1.6 · 10 = 106 422.1 kPa
  EXPECT_NEAR(t.G_Pa(100e3, 0.6), 6908.0 * 1.57 * 1.57 / 1.6 * 10.0 * 1e3, 1e-6 * 1e8);
  EXPECT_NEAR(t.G_Pa(100e3, 0.6) / 1e6, 106.4221, 1e-3);
  EXPECT_THROW(t.G_Pa(100e3, 2.5), std::invalid_argument);
}

TEST(PipelineTarget, PowerLawFitRecoversTheExponent) {
  std::vector<double> p = {50e3, 100e3, 200e3, 400e3}, G;
  for (double x : p) G.push_back(80e6 * std::pow(x / 1e5, 0.47));
  const auto f = fit_power_law(p, G);
  EXPECT_NEAR(f.n, 0.47, 1e-12);
  EXPECT_NEAR(f.A_Pa, 80e6, 1e-3);
  EXPECT_NEAR(f.rms_log_residual, 0.0, 1e-12);
}

TEST(PipelineTarget, ErrorsAreLogarithmicAndTheExponentIsLikeForLike) {
  GmaxTarget t;
  const std::vector<double> p = {50e3, 200e3}, e = {0.62, 0.60};
  std::vector<double> G = {1.1 * t.G_Pa(p[0], e[0]), 1.1 * t.G_Pa(p[1], e[1])};
  const auto c = compare_with_target(t, p, e, G);
  EXPECT_NEAR(c.rms_log_error, std::log(1.1), 1e-12);
  EXPECT_NEAR(c.n_error, 0.0, 1e-12);  // same void ratios in both: same slope
  EXPECT_EQ(c.n_target_nominal, 0.5);
  EXPECT_GT(c.n_target, 0.5);  // e falls with p′, so the target rises a little faster than p′^0.5
}

TEST(PipelineTarget, MeasuredPointsInterpolateLogLog) {
  GmaxTarget t;
  t.kind = GmaxTarget::Kind::points;
  t.points = {{100e3, 100e6, {}}, {400e3, 200e6, {}}};
  t.validate();
  EXPECT_NEAR(t.G_Pa(200e3, 0.0), 100e6 * std::sqrt(2.0), 1e-3);
  EXPECT_NEAR(t.exponent(), 0.5, 1e-12);
  t.points = {{100e3, 100e6, {}}};
  EXPECT_THROW(t.validate(), std::invalid_argument);
}
