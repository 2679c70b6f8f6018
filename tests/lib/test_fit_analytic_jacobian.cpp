// The fits evaluate their models through hand-written derivatives (AnalyticBatch,
// lib/fit/fit_problem.hpp) and lean solver settings (lean_pass_options). Both are checked
// against the reference: the templated kernels differentiated by Ceres' Jets, and a whole
// fit solved with autodiff and Ceres' default settings.
#include <gtest/gtest.h>
#include <ceres/jet.h>

#include <random>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"

using namespace graincal;

namespace {

// value and dvalue/dp of a model at p for one sample, through Jets.
template <class Model>
std::vector<double> jet_value_and_gradient(const Model& model, const double* p, const fit::Sample& s) {
  constexpr int kP = Model::kParameters;
  using Jet = ceres::Jet<double, kP>;
  Jet q[kP];
  for (int i = 0; i < kP; ++i) q[i] = Jet(p[i], i);
  const Jet v = model(q, s);
  std::vector<double> out = {v.a};
  for (int i = 0; i < kP; ++i) out.push_back(v.v[i]);
  return out;
}

template <class Model>
void expect_batch_matches_jets(const Model& model, const std::vector<fit::Sample>& samples, const double* p) {
  constexpr int kP = Model::kParameters;
  typename Model::AnalyticBatch batch(model, samples);
  std::vector<double> value(samples.size()), gradient(samples.size() * kP);
  batch.evaluate(p, value.data(), gradient.data());
  std::vector<double> value_only(samples.size());
  batch.evaluate(p, value_only.data(), nullptr);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const auto ref = jet_value_and_gradient(model, p, samples[k]);
    EXPECT_NEAR(value[k], ref[0], 1e-12 * (std::abs(ref[0]) + 1e-12)) << "sample " << k;
    EXPECT_EQ(value_only[k], value[k]);
    for (int i = 0; i < kP; ++i)
      EXPECT_NEAR(gradient[k * kP + i], ref[1 + i], 1e-9 * std::abs(ref[1 + i]) + 1e-300)
          << "sample " << k << " parameter " << i;
  }
}

}  // namespace

TEST(FitAnalyticJacobian, HertzPlasticOffsetBatchMatchesJets) {
  fit::HertzPlasticOffsetModel model;
  model.poisson = 0.12;
  model.R_star_m = 0.38e-3;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> force(0.0, 10.0);
  std::vector<fit::Sample> samples(200);
  for (auto& s : samples) s.x = force(rng);
  samples[0].x = 0.0;    // at the contact point
  samples[1].x = -0.01;  // below it
  for (const auto& p : {std::array<double, 4>{62e9, 0.45e-6, 2.1e-6, 0.3}, std::array<double, 4>{8e9, 3e-6, -1e-6, 2.5},
                        std::array<double, 4>{300e9, 0.0, 0.0, 1e-3}})
    expect_batch_matches_jets(model, samples, p.data());
}

TEST(FitAnalyticJacobian, MindlinLegBatchMatchesJetsOnVirginMasingAndCoulombRows) {
  fit::MindlinLegModel model;
  fit::ShearLeg virgin, masing;
  virgin.virgin = true, virgin.origin_disp_m = 1e-6, virgin.origin_force_N = 0.01, virgin.normal_force_N = 5.0;
  masing.virgin = false, masing.origin_disp_m = 41e-6, masing.origin_force_N = 1.04, masing.normal_force_N = 5.1;
  model.legs = {virgin, masing};
  std::vector<fit::Sample> samples;
  for (int i = 0; i < 120; ++i) {  // virgin leg from before its origin to far past δ_slip
    fit::Sample s;
    s.x = -1e-6 + 0.1e-6 * i;
    s.group = 0;
    samples.push_back(s);
  }
  for (int i = 0; i < 120; ++i) {  // Masing leg back from the reversal point
    fit::Sample s;
    s.x = 41e-6 - 0.15e-6 * i;
    s.group = 1;
    samples.push_back(s);
  }
  const double p[3] = {0.21, 3.7e-6, 2e-8};
  expect_batch_matches_jets(model, samples, p);
}

// A whole normal fit: analytic derivatives + lean settings against autodiff + Ceres'
// defaults (projected line search, Jacobi scaling, tight tolerance in every pass).
// A virtual-apparatus normal test fitted by the default path, its model, and parameter specs
// started `factor` × off the fitted values (the contact point, index 2, kept, bounded ±5 µm).
struct FittedNormalTest {
  fit::NormalFitResult fast;
  fit::HertzPlasticOffsetModel model;
  std::vector<fit::FitParameterSpec> specs_started_off(double factor) const {
    const auto& desc = laws::hertz_plastic_offset_parameters();
    std::vector<fit::FitParameterSpec> specs;
    for (std::size_t i = 0; i < 4; ++i) {
      const auto& fp = fast.summary.parameters[i];
      const double lo = i == 2 ? fp.value - 5e-6 : desc[i].lower, hi = i == 2 ? fp.value + 5e-6 : desc[i].upper;
      specs.push_back({fp.name, fp.unit, fp.value * (i == 2 ? 1.0 : factor), lo, hi, desc[i].scale, false});
    }
    return specs;
  }
};

static FittedNormalTest fitted_normal_test() {
  FittedNormalTest t{fit::fit_normal_test(apparatus::simulate_apparatus(apparatus::lbs_normal_test(7)).log), {}};
  t.model.poisson = t.fast.poisson;
  t.model.R_star_m = t.fast.R_star_m;
  return t;
}

TEST(FitAnalyticJacobian, NormalFitAgreesWithAutodiffAndDefaultSolver) {
  const FittedNormalTest t = fitted_normal_test();
  const auto& fast = t.fast;
  ASSERT_TRUE(fast.summary.usable) << fast.summary.message;
  // Same weighted samples, started 5 % off the solution, solved both ways.
  const auto specs = t.specs_started_off(1.05);
  const fit::FitProblem<fit::HertzPlasticOffsetModel> problem(t.model, specs, fast.samples);
  fit::FitOptions reference;  // Ceres defaults
  reference.analytic_jacobian = false;
  const auto a = problem.solve(fit::lean_pass_options({}, true));
  const auto b = problem.solve(reference);
  ASSERT_TRUE(a.usable && b.usable) << a.message << " / " << b.message;
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(a.parameters[i].value, b.parameters[i].value, 1e-4 * b.parameters[i].std_error) << specs[i].name;
    EXPECT_NEAR(a.parameters[i].std_error / b.parameters[i].std_error, 1.0, 1e-5) << specs[i].name;
  }
  // and the fit itself returned that minimum
  EXPECT_NEAR(fast.summary.parameters[0].value, b.parameters[0].value, 1e-3 * b.parameters[0].std_error);
}

// A tangential fit of the same log with the default settings against `reference`: the same
// legs, μ, δ_slip and k_t0 within value_sigmas of the reference's standard error, and
// standard errors within stderr_ratio of its.
static void expect_same_tangential_fit(const fit::TangentialFitSettings& reference, double value_sigmas, double stderr_ratio) {
  const auto run = apparatus::simulate_apparatus(apparatus::lbs_tangential_test(10.0, 3));
  const auto a = fit::fit_tangential_test(run.log);
  const auto b = fit::fit_tangential_test(run.log, reference);
  ASSERT_EQ(a.legs.size(), b.legs.size());
  ASSERT_TRUE(a.combined.usable && b.combined.usable) << a.combined.message;
  for (const char* name : {"mu", "delta_slip_m", "kt0_N_per_m"}) {
    const auto *pa = a.combined.find(name), *pb = b.combined.find(name);
    EXPECT_NEAR(pa->value, pb->value, value_sigmas * pb->std_error) << name;
    EXPECT_NEAR(pa->std_error / pb->std_error, 1.0, stderr_ratio) << name;
  }
}

TEST(FitAnalyticJacobian, TangentialFitAgreesWithAutodiff) {
  fit::TangentialFitSettings autodiff;
  autodiff.options.analytic_jacobian = false;
  expect_same_tangential_fit(autodiff, 1e-3, 1e-4);
}

// The compressed residuals (FitOptions::compress_residuals: p + 1 rows with the same JᵀJ,
// Jᵀr and rᵀr) against the N rows themselves: the same trust-region steps, so the same
// iterations and the same minimum to rounding; also with parameters held fixed.
TEST(FitAnalyticJacobian, CompressedResidualsTakeTheSameStepsAsAllRows) {
  const FittedNormalTest t = fitted_normal_test();
  ASSERT_TRUE(t.fast.summary.usable) << t.fast.summary.message;
  for (const bool hold_offset : {false, true}) {
    auto specs = t.specs_started_off(1.1);
    if (hold_offset) specs[1].initial = 0, specs[1].fixed = true, specs[3].fixed = true;  // pure Hertz
    const fit::FitProblem<fit::HertzPlasticOffsetModel> problem(t.model, specs, t.fast.samples);
    fit::FitOptions rows = fit::lean_pass_options({}, true), compressed = rows;
    rows.compress_residuals = false;
    const auto a = problem.solve(compressed);
    const auto b = problem.solve(rows);
    ASSERT_TRUE(a.converged && b.converged) << a.message << " / " << b.message;
    EXPECT_EQ(a.iterations, b.iterations) << "hold_offset " << hold_offset;
    EXPECT_NEAR(a.goodness.rss_weighted / b.goodness.rss_weighted, 1.0, 1e-12);
    for (std::size_t i = 0; i < 4; ++i) {
      const double sigma = b.parameters[i].fixed ? 1.0 : b.parameters[i].std_error;
      EXPECT_NEAR(a.parameters[i].value, b.parameters[i].value, 1e-6 * sigma) << specs[i].name;
      if (!b.parameters[i].fixed) {
        EXPECT_NEAR(a.parameters[i].std_error / b.parameters[i].std_error, 1.0, 1e-9) << specs[i].name;
      }
    }
  }
  // Whole tangential fits (three re-weighted passes per leg, the Masing leg's origin held).
  fit::TangentialFitSettings all_rows;
  all_rows.options.compress_residuals = false;
  expect_same_tangential_fit(all_rows, 1e-6, 1e-8);
}
