// The robust-loss option of the normal fit (FitOptions::loss, `graincal fit --robust`):
// on a virtual log with one-sided displacement spikes injected into the loading branch
// (a sensor glitch every ~10 rows), plain least squares is pulled off the truth; Huber and
// Cauchy losses (scale 3σ) bring E back close to it, and without outliers all agree.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/normal_fit.hpp"

using namespace graincal;

namespace {

fit::NormalFitResult fit_with(const ApparatusLog& log, fit::RobustLoss loss) {
  fit::NormalFitSettings settings;
  settings.options.loss = loss;
  return fit::fit_normal_test(log, settings);
}

double relative_error(const fit::NormalFitResult& r, double truth) {
  return std::abs(r.summary.find("E_Pa")->value / truth - 1.0);
}

}  // namespace

TEST(FitRobust, RobustLossResistsDisplacementSpikes) {
  auto run = apparatus::simulate_apparatus(apparatus::lbs_normal_test(21));
  const double E_true = run.truth["E_Pa"];
  // spikes of +0.3 µm (≈ 60 σ of the displacement noise) on ~10 % of the loading rows above 5 N
  std::mt19937_64 rng(4);
  std::bernoulli_distribution glitch(1.0 / 10.0);
  std::size_t injected = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i)
    if (run.true_phase[i] == PhaseKind::load && run.log.normal_force_N[i] > 5.0 && glitch(rng))
      run.log.normal_disp_m[i] += 0.3e-6, ++injected;
  ASSERT_GT(injected, 10u);

  const auto plain = fit_with(run.log, fit::RobustLoss::none);
  const auto huber = fit_with(run.log, fit::RobustLoss::huber);
  const auto cauchy = fit_with(run.log, fit::RobustLoss::cauchy);
  ASSERT_TRUE(huber.summary.converged) << huber.summary.message;
  ASSERT_TRUE(cauchy.summary.converged) << cauchy.summary.message;
  const double e_plain = relative_error(plain, E_true), e_huber = relative_error(huber, E_true),
               e_cauchy = relative_error(cauchy, E_true);
  std::cout << "E relative error: plain " << e_plain << ", huber " << e_huber << ", cauchy " << e_cauchy << "\n";
  EXPECT_GT(e_plain, 0.005);  // the spikes matter for least squares
  EXPECT_LT(e_huber, 0.3 * e_plain);
  EXPECT_LT(e_cauchy, 0.3 * e_plain);
  EXPECT_LT(e_cauchy, 0.02);  // the accuracy bound holds again
}

TEST(FitRobust, RobustLossChangesNothingOnCleanData) {
  const auto run = apparatus::simulate_apparatus(apparatus::lbs_normal_test(22));
  const double E_true = run.truth["E_Pa"];
  const auto plain = fit_with(run.log, fit::RobustLoss::none);
  const auto huber = fit_with(run.log, fit::RobustLoss::huber);
  ASSERT_TRUE(plain.summary.usable && huber.summary.usable) << huber.summary.message;
  EXPECT_LT(relative_error(huber, E_true), 0.02);
  const auto *a = plain.summary.find("E_Pa"), *b = huber.summary.find("E_Pa");
  EXPECT_NEAR(a->value, b->value, 0.5 * a->std_error);
  EXPECT_NEAR(b->std_error / a->std_error, 1.0, 0.2);
}
