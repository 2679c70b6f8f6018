// The fit's covariance comes from the final Jacobian (one batched residual block, SVD of J).
// Checked against two independent references: the closed-form ordinary-least-squares
// covariance of a straight line, and ceres::Covariance (DENSE_SVD) on the same problem —
// the method FitProblem used before, kept as FitOptions::CovarianceMethod::ceres_covariance.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "data_formats/log/log_reader.hpp"
#include "lib/fit/fit_problem.hpp"
#include "lib/fit/normal_fit.hpp"
#include "tests/test_data.hpp"

using namespace graincal;
using fit::FitOptions;

namespace {

struct LineModel {
  static constexpr int kParameters = 2;
  template <class T>
  T operator()(const T* p, const fit::Sample& s) const {
    return p[0] + p[1] * s.x;
  }
};

std::vector<fit::Sample> noisy_line(double a, double b, std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::vector<fit::Sample> samples(n);
  for (std::size_t i = 0; i < n; ++i) {
    samples[i].x = 0.01 * double(i);
    samples[i].y = a + b * samples[i].x + noise(rng);
  }
  return samples;
}

}  // namespace

TEST(FitCovariance, StraightLineMatchesClosedFormLeastSquares) {
  const auto samples = noisy_line(2.0, -3.0, 400, 7);
  std::vector<fit::FitParameterSpec> specs = {{"a", "1", 0.0, -100, 100, 1.0, false},
                                              {"b", "1", 0.0, -100, 100, 1.0, false}};
  FitOptions options;
  options.autocorrelation_correction = false;  // plain s² (XᵀX)⁻¹
  const auto s = fit::FitProblem<LineModel>(LineModel{}, specs, samples).solve(options);
  ASSERT_TRUE(s.usable) << s.message;
  // OLS by hand: slope Sxy/Sxx, var(b) = s²/Sxx, var(a) = s² (1/n + x̄²/Sxx).
  const double n = double(samples.size());
  double mx = 0, my = 0;
  for (const auto& p : samples) mx += p.x / n, my += p.y / n;
  double sxx = 0, sxy = 0;
  for (const auto& p : samples) sxx += (p.x - mx) * (p.x - mx), sxy += (p.x - mx) * (p.y - my);
  const double b = sxy / sxx, a = my - b * mx;
  double rss = 0;
  for (const auto& p : samples) rss += std::pow(p.y - a - b * p.x, 2);
  const double s2 = rss / (n - 2);
  EXPECT_NEAR(s.parameters[0].value, a, 1e-9);
  EXPECT_NEAR(s.parameters[1].value, b, 1e-9);
  EXPECT_NEAR(s.parameters[1].std_error / std::sqrt(s2 / sxx), 1.0, 1e-8);
  EXPECT_NEAR(s.parameters[0].std_error / std::sqrt(s2 * (1 / n + mx * mx / sxx)), 1.0, 1e-8);
  const double corr = -mx / std::sqrt(1 / n + mx * mx / sxx) / std::sqrt(sxx);  // cov(a,b)/(σa σb)
  EXPECT_NEAR(s.correlation(0, 1), corr, 1e-8);
}

TEST(FitCovariance, JacobianSvdEqualsCeresCovarianceOnBenchNormalLog) {
  // The bench log's own window and weights, solved once; covariance by both methods.
  const auto log = read_apparatus_log(graincal::test::bench_log("LBS-N01.csv"));
  const auto result = fit::fit_normal_test(log);
  ASSERT_TRUE(result.summary.usable) << result.summary.message;
  fit::HertzPlasticOffsetModel model;
  model.poisson = result.poisson;
  model.R_star_m = result.R_star_m;
  std::vector<fit::FitParameterSpec> specs;
  const double lower[] = {1e8, 0, -1e-3, 1e-4}, upper[] = {1e12, 1e-3, 1e-3, 100}, scale[] = {1e9, 1e-6, 1e-6, 1};
  for (int i = 0; i < 4; ++i) {
    const auto& p = result.summary.parameters[i];
    specs.push_back({p.name, p.unit, p.value, lower[i], upper[i], scale[i], false});
  }
  for (const bool hold_offset : {false, true}) {  // also through the SubsetManifold (fixed) path
    auto held = specs;
    held[1].fixed = hold_offset;
    const fit::FitProblem<fit::HertzPlasticOffsetModel> problem(model, held, result.samples);
    FitOptions a, b;
    b.covariance_method = FitOptions::CovarianceMethod::ceres_covariance;
    Eigen::MatrixXd cov_a, cov_b;
    const auto sa = problem.solve(a, &cov_a), sb = problem.solve(b, &cov_b);
    ASSERT_TRUE(sa.usable && sb.usable) << sa.message << " / " << sb.message;
    ASSERT_EQ(cov_a.rows(), hold_offset ? 3 : 4);
    ASSERT_EQ(cov_a.rows(), cov_b.rows());
    for (int i = 0; i < cov_a.rows(); ++i)
      for (int j = 0; j < cov_a.cols(); ++j)
        EXPECT_NEAR(cov_a(i, j) / std::sqrt(cov_b(i, i) * cov_b(j, j)), cov_b(i, j) / std::sqrt(cov_b(i, i) * cov_b(j, j)),
                    1e-9)
            << i << "," << j << (hold_offset ? " (offset held)" : "");
    for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(sa.parameters[i].value, sb.parameters[i].value);
  }
}

TEST(FitCovariance, RankDeficientJacobianIsRefused) {
  // Two identical columns: (JᵀJ) singular, so no covariance (as ceres::Covariance refuses).
  Eigen::MatrixXd J(50, 2);
  for (int i = 0; i < 50; ++i) J(i, 0) = J(i, 1) = 0.1 * i + 1;
  Eigen::MatrixXd c;
  EXPECT_FALSE(fit::covariance_from_jacobian(J, 1e-14, &c));
  J(3, 1) += 0.5;
  EXPECT_TRUE(fit::covariance_from_jacobian(J, 1e-14, &c));
  EXPECT_NEAR((c * (J.transpose() * J) - Eigen::MatrixXd::Identity(2, 2)).norm(), 0.0, 1e-9);
}
