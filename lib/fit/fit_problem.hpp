#pragma once
// A bounded, weighted least-squares fit of a model to samples with Ceres, and its
// uncertainty from the final Jacobian rescaled by s² = 2·cost/(N − p).
//
// A Model is a small functor, templated on the scalar so Ceres' Jets flow through the
// same lib/laws kernels the DEM core uses:
//   struct MyModel {
//     static constexpr int kParameters = 3;
//     template <class T> T operator()(const T* p, const Sample& s) const;  // predicted y
//   };
// p holds the parameters in PHYSICAL units (E_Pa, m, ...), in the order of the specs;
// internally the solver works on p/scale so the problem is well conditioned.
// Residual of a sample: (y − model(p, s)) / σ_s. A diagnosis "effect" wraps a base model
// in another Model with more parameters and reuses FitProblem unchanged.
//
// Analytic fast path (optional). A model may also name a batch evaluator
//   using AnalyticBatch = B;   with
//   B(const MyModel&, const std::vector<Sample>&);     // per-sample constants, once per solve
//   void B::evaluate(const double* p, double* value, double* dvalue_dp) const;
//        // value[k] = model(p, sample k); dvalue_dp: N × kP row-major, or null
// FitProblem then evaluates through it (FitOptions::analytic_jacobian, on by default)
// instead of autodiff; the templated operator() stays the reference, and
// tests/lib/test_fit_analytic_jacobian.cpp checks both agree to rounding.
//
// Speed: without a robust loss all N residuals are ONE Ceres residual block (autodiff with
// a dynamic residual count, or the analytic batch), so Ceres' per-block bookkeeping is
// paid once. The analytic batch goes further (FitOptions::compress_residuals): Ceres'
// trust-region step, its model cost change, the gradient and the Levenberg–Marquardt
// diagonal depend on the Jacobian J and residual r only through JᵀJ, Jᵀr and rᵀr, so the
// block hands Ceres p + 1 residuals with the same three: r̃ = (R⁻ᵀJᵀr, √(rᵀr − |R⁻ᵀJᵀr|²)),
// J̃ = (R; 0), RᵀR = JᵀJ over the free parameters (Cholesky). Ceres then takes the same
// steps as with the N rows (the residual-only evaluations of candidate points need just
// the cost), without copying, checking and multiplying an N × p matrix in every iteration;
// tests/lib/test_fit_analytic_jacobian.cpp checks both give the same fit. The covariance
// then comes straight from the full Jacobian at the solution, the covariance then comes straight from the Jacobian at the solution,
// C = V diag(1/s_i²) Vᵀ from the SVD J = U S Vᵀ, which is what ceres::Covariance
// (DENSE_SVD) computes for such a problem (tests/lib/test_fit_covariance.cpp checks both
// agree). A robust loss acts per sample, so with one the samples stay one block each and
// ceres::Covariance is used.
#include <ceres/ceres.h>
#include <gsl/gsl_cdf.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "lib/fit/fit_summary.hpp"
#include "lib/fit/goodness.hpp"

namespace graincal::fit {

struct Sample {
  double x = 0;      // independent variable (force for normal fits, displacement for shear)
  double y = 0;      // observed value
  double sigma = 1;  // its standard deviation (weight 1/σ)
  double t = 0;      // time, for effects such as drift
  int group = 0;     // e.g. shear leg index, for models with per-group constants
};

struct FitParameterSpec {
  std::string name, unit;
  double initial = 0, lower = 0, upper = 0;
  double scale = 1;  // typical magnitude
  bool fixed = false;
};

enum class RobustLoss { none, huber, cauchy };

struct FitOptions {
  RobustLoss loss = RobustLoss::none;
  double loss_scale = 3.0;  // in units of σ (residuals are already divided by σ)
  int max_iterations = 200;
  // Neighbouring residuals of a quantised sensor are not independent (a slowly varying
  // signal reads the same step for many rows). When on, the covariance is inflated by
  // (1 + ρ)/(1 − ρ), ρ > 0 the lag-1 autocorrelation of the weighted residuals in sample
  // order (the AR(1) effective-sample-size correction, N_eff = N (1 − ρ)/(1 + ρ)).
  bool autocorrelation_correction = true;
  bool compute_covariance = true;  // off for intermediate passes (re-weighting)
  // How the covariance is computed: from the final Jacobian's SVD (default, fast), or by
  // ceres::Covariance (DENSE_SVD) — the second method the tests compare against; always
  // ceres::Covariance under a robust loss.
  enum class CovarianceMethod { jacobian_svd, ceres_covariance };
  CovarianceMethod covariance_method = CovarianceMethod::jacobian_svd;
  // Evaluate through the model's AnalyticBatch when it has one (no Jets); off: autodiff.
  bool analytic_jacobian = true;
  // With the analytic batch, hand Ceres the p + 1 compressed residuals (header comment)
  // instead of all N; off: the N weighted residuals and their Jacobian, as with autodiff.
  bool compress_residuals = true;
  // Solver settings; the defaults are Ceres' own (lib/diagnosis uses them). The contact-law
  // fits use lean_pass_options() below.
  // Projected Armijo line search after every trust-region step of a bounded problem: extra
  // full evaluations per step; a fit whose minimum lies inside its bounds reaches the same
  // point without it (the trust-region step is still projected onto the bounds).
  bool bounds_line_search = true;
  // Ceres' Jacobian column scaling; FitProblem already solves for p/scale.
  bool jacobi_scaling = true;
  double function_tolerance = 1e-12;  // |Δcost|/cost at which the solver stops
};

// The contact-law fits' settings for one pass of a re-weighted fit: no line search, no
// column scaling, and for an intermediate pass (its solution only sets the next pass's
// weights, no covariance) a function tolerance of 1e-6 instead of 1e-12. The final pass
// converges as tightly as before; tests/lib/test_fit_analytic_jacobian.cpp checks the
// result against Ceres' default settings with autodiff.
inline FitOptions lean_pass_options(FitOptions options, bool final_pass) {
  options.bounds_line_search = false;
  options.jacobi_scaling = false;
  options.compute_covariance = final_pass;
  if (!final_pass) options.function_tolerance = std::max(options.function_tolerance, 1e-6);
  return options;
}

// Why the solver stopped without converging, in one sentence with what to try (the text
// of Ceres' own summary is not shown to users). Defined in fit_problem.cpp.
std::string termination_text(ceres::TerminationType type, int iterations);

// v as printf "%.4g" writes it.
std::string number_text(double v);

// A model with an analytic batch evaluator (see the header comment).
template <class Model>
concept HasAnalyticBatch = requires { typename Model::AnalyticBatch; };

// Covariance of z from the Jacobian J (rows = residuals, columns = free parameters) as
// ceres::Covariance DENSE_SVD with null_space_rank 0 does it: (JᵀJ)⁻¹ = V S⁻² Vᵀ, refused
// (false) when a singular value ratio s_i/s_max falls below √min_reciprocal_condition.
// Defined in fit_problem.cpp.
bool covariance_from_jacobian(const Eigen::MatrixXd& jacobian, double min_reciprocal_condition_number,
                              Eigen::MatrixXd* covariance);

// Two-sided 95 % Student-t quantile for `dof` degrees of freedom.
inline double t_quantile_975(double dof) { return dof > 0 ? gsl_cdf_tdist_Pinv(0.975, dof) : std::nan(""); }

// Fills std_error/ci95/at_bound/correlation from a covariance of the free parameters
// (physical units) already rescaled by s². Defined in fit_problem.cpp.
// Flags the free parameters that ended on a bound (within 1e-7 of the bound span). Done
// whether or not a covariance exists: a parameter on its bound is often why it does not.
void mark_bounds(FitSummary& summary, const std::vector<int>& free_index, const std::vector<FitParameterSpec>& specs);

void fill_uncertainty(FitSummary& summary, const std::vector<int>& free_index, const Eigen::MatrixXd& covariance,
                      const std::vector<FitParameterSpec>& specs, double dof);

// Appends a derived parameter g(p) with its delta-method standard error
// var g = ∇gᵀ C ∇g, C the covariance of the free parameters (same order as free_index).
void add_derived_parameter(FitSummary& summary, const std::string& name, const std::string& unit, double value,
                           const Eigen::VectorXd& gradient_free, const Eigen::MatrixXd& covariance, double dof);

// A derived parameter proportional to a measured input held fixed in the fit (k_t0 ∝ N):
// the input's relative error adds (k · σ_x/x)² to its variance, and its interval follows.
inline void add_proportional_input_error(FittedParameter& k, double relative_error, double dof) {
  k.std_error = std::sqrt(k.std_error * k.std_error + k.value * k.value * relative_error * relative_error);
  const double t = t_quantile_975(dof);
  k.ci95_low = k.value - t * k.std_error;
  k.ci95_high = k.value + t * k.std_error;
}

template <class Model>
class FitProblem {
 public:
  static constexpr int kP = Model::kParameters;

  FitProblem(Model model, std::vector<FitParameterSpec> specs, std::vector<Sample> samples)
      : model_(std::move(model)), specs_(std::move(specs)), samples_(std::move(samples)) {
    if constexpr (HasAnalyticBatch<Model>) batch_cache_.emplace(model_, samples_);
  }

  const std::vector<Sample>& samples() const { return samples_; }
  std::vector<Sample>& samples() {
    batch_cache_.reset();  // the caller may change anything, x included
    return samples_;
  }
  const std::vector<FitParameterSpec>& specs() const { return specs_; }

  // For re-weighted passes over the same data: new weights or new starting values and
  // bounds, keeping what the analytic batch precomputed from the samples' x (it does not
  // depend on σ or on the specs), so a pass does not copy and prepare the data again.
  void set_sigma(std::size_t k, double sigma) { samples_[k].sigma = sigma; }
  void set_specs(std::vector<FitParameterSpec> specs) { specs_ = std::move(specs); }
  const Model& model() const { return model_; }

  // Solves, then computes the covariance. The summary's parameters are in spec order;
  // `covariance_out` (if given) receives the s²-rescaled covariance of the free ones.
  FitSummary solve(const FitOptions& options, Eigen::MatrixXd* covariance_out = nullptr,
                   std::vector<int>* free_index_out = nullptr) const {
    FitSummary summary;
    std::array<double, kP> z{};
    for (int i = 0; i < kP; ++i) z[i] = clamp_initial(i) / specs_[i].scale;

    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    const bool batched = options.loss == RobustLoss::none && !samples_.empty();
    // Owned by the problem; kept to evaluate the final Jacobian for the covariance.
    ceres::CostFunction* batch_cost = nullptr;
    // The analytic batch when used; it also evaluates the N residuals and the full
    // Jacobian at the solution when Ceres sees only the compressed ones.
    const AnalyticBatchCost* analytic_cost = nullptr;
    std::optional<typename BatchOf<Model>::type> local_batch;
    if (batched) {
      if constexpr (HasAnalyticBatch<Model>) {
        if (options.analytic_jacobian) {
          // The problem's precomputed batch, or one for this solve if samples() was handed out.
          if (!batch_cache_) local_batch.emplace(model_, samples_);
          auto* cost = new AnalyticBatchCost(this, batch_cache_ ? &*batch_cache_ : &*local_batch,
                                             options.compress_residuals);
          analytic_cost = cost;
          batch_cost = cost;
        }
      }
      if (!batch_cost)
        batch_cost = new ceres::AutoDiffCostFunction<BatchResidual, ceres::DYNAMIC, kP>(
            new BatchResidual(this), static_cast<int>(samples_.size()));
      problem.AddResidualBlock(batch_cost, nullptr, z.data());
    } else {
      for (const Sample& s : samples_) {
        ceres::LossFunction* loss = nullptr;
        if (options.loss == RobustLoss::huber) loss = new ceres::HuberLoss(options.loss_scale);
        if (options.loss == RobustLoss::cauchy) loss = new ceres::CauchyLoss(options.loss_scale);
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Residual, 1, kP>(new Residual(this, s)), loss,
                                 z.data());
      }
    }
    std::vector<int> fixed, free_index;
    for (int i = 0; i < kP; ++i) (specs_[i].fixed ? fixed : free_index).push_back(i);
    if (!fixed.empty()) problem.SetManifold(z.data(), new ceres::SubsetManifold(kP, fixed));
    for (int i = 0; i < kP; ++i) {
      if (specs_[i].fixed) continue;
      problem.SetParameterLowerBound(z.data(), i, specs_[i].lower / specs_[i].scale);
      problem.SetParameterUpperBound(z.data(), i, specs_[i].upper / specs_[i].scale);
    }

    // A parameter with no room (its lower bound above its upper, or a bound that is not a
    // number) comes from data outside what its caller derived the bounds for: said here,
    // without handing Ceres a problem it would reject in its own words.
    for (int i = 0; i < kP; ++i) {
      if (specs_[i].fixed) continue;
      const double lo = specs_[i].lower, hi = specs_[i].upper, sc = specs_[i].scale;
      if (!(lo <= hi) || !std::isfinite(lo) || !std::isfinite(hi) || !(sc > 0) || !std::isfinite(sc)) {
        summary.message = "this window leaves " + specs_[i].name + " no range to search (from " + number_text(lo) +
                          " to " + number_text(hi) + " " + specs_[i].unit +
                          "): the log's scales are degenerate (check the column units, --column NAME:UNIT)";
        for (int j = 0; j < kP; ++j) {
          FittedParameter fp;
          fp.name = specs_[j].name, fp.unit = specs_[j].unit, fp.value = specs_[j].initial, fp.fixed = specs_[j].fixed;
          fp.std_error = fp.ci95_low = fp.ci95_high = std::nan("");
          summary.parameters.push_back(fp);
        }
        return summary;
      }
    }

    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;  // p is tiny, N ~ 10³
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.function_tolerance = options.function_tolerance;
    solver_options.jacobi_scaling = options.jacobi_scaling;
    solver_options.gradient_tolerance = 1e-14;
    solver_options.parameter_tolerance = 1e-12;
    solver_options.num_threads = 1;
    // No per-iteration log line: Ceres formats one (a dozen numbers through printf) for
    // every iteration even when nothing is printed.
    solver_options.logging_type = ceres::SILENT;
    if (!options.bounds_line_search) solver_options.max_num_line_search_step_size_iterations = 0;
    ceres::Solver::Summary solver_summary;
    ceres::Solve(solver_options, &problem, &solver_summary);

    summary.iterations = static_cast<int>(solver_summary.iterations.size());
    summary.converged = solver_summary.termination_type == ceres::CONVERGENCE;
    if (!summary.converged) summary.message = termination_text(solver_summary.termination_type, summary.iterations);

    const std::size_t n = samples_.size();
    const std::size_t p = free_index.size();
    summary.residuals.reserve(n);
    std::array<double, kP> phys{};
    for (int i = 0; i < kP; ++i) phys[i] = z[i] * specs_[i].scale;
    // One evaluation of the batch at the solution gives the residuals and, when the
    // covariance is wanted, ∂r/∂z (N × kP row-major) for it.
    const bool from_jacobian = batched && options.covariance_method == FitOptions::CovarianceMethod::jacobian_svd;
    const bool want_jacobian = from_jacobian && options.compute_covariance;
    std::vector<double> weighted_residuals, jacobian_values;
    bool have_jacobian = false;
    if (batched) {
      weighted_residuals.resize(n);
      if (want_jacobian) jacobian_values.resize(n * kP);
      const double* parameter_blocks[] = {z.data()};
      double* jacobian_blocks[] = {jacobian_values.data()};
      bool evaluated = false;
      if constexpr (HasAnalyticBatch<Model>) {
        if (analytic_cost)
          evaluated = analytic_cost->evaluate_rows(z.data(), weighted_residuals.data(),
                                                   want_jacobian ? jacobian_values.data() : nullptr);
      }
      if (!analytic_cost)
        evaluated = batch_cost->Evaluate(parameter_blocks, weighted_residuals.data(),
                                         want_jacobian ? jacobian_blocks : nullptr);
      if (evaluated)
        have_jacobian = want_jacobian;
      else
        weighted_residuals.clear();
    }
    for (std::size_t k = 0; k < n; ++k) {
      const Sample& s = samples_[k];
      const double r = weighted_residuals.empty() ? s.y - model_(phys.data(), s) : weighted_residuals[k] * s.sigma;
      summary.residuals.push_back(r);
    }
    // s² from the solver's cost (robust losses included), as the brief for this fit states.
    fill_goodness(summary.goodness, summary.residuals, samples_, std::size_t(p), 2.0 * solver_summary.final_cost,
                  options.autocorrelation_correction);
    const auto& g = summary.goodness;
    const double dof = double(n) - double(p);

    for (int i = 0; i < kP; ++i) {
      FittedParameter fp;
      fp.name = specs_[i].name;
      fp.unit = specs_[i].unit;
      fp.value = phys[i];
      fp.fixed = specs_[i].fixed;
      fp.std_error = fp.ci95_low = fp.ci95_high = std::nan("");
      if (fp.fixed) fp.std_error = 0, fp.ci95_low = fp.ci95_high = fp.value;
      summary.parameters.push_back(fp);
    }

    Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(p, p, std::nan(""));
    bool have_cov = false;
    constexpr double kMinReciprocalCondition = 1e-14;
    if (dof > 0 && p > 0 && options.compute_covariance && from_jacobian) {
      // The free columns of ∂r/∂z at the solution.
      const int rows = static_cast<int>(n);
      Eigen::MatrixXd c;
      if (have_jacobian) {
        using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
        const Eigen::Map<const RowMajorMatrix> J(jacobian_values.data(), rows, kP);
        Eigen::MatrixXd J_free(rows, static_cast<Eigen::Index>(p));
        for (std::size_t a = 0; a < p; ++a) J_free.col(static_cast<Eigen::Index>(a)) = J.col(free_index[a]);
        if (covariance_from_jacobian(J_free, kMinReciprocalCondition, &c)) {
          for (std::size_t a = 0; a < p; ++a)
            for (std::size_t b = 0; b < p; ++b) {
              const int ia = free_index[a], ib = free_index[b];
              cov(a, b) = c(a, b) * specs_[ia].scale * specs_[ib].scale * g.residual_scale * g.variance_inflation;
            }
          have_cov = cov.allFinite();
        }
      }
    } else if (dof > 0 && p > 0 && options.compute_covariance) {
      ceres::Covariance::Options cov_options;
      cov_options.algorithm_type = ceres::DENSE_SVD;
      cov_options.null_space_rank = 0;
      cov_options.min_reciprocal_condition_number = kMinReciprocalCondition;
      ceres::Covariance covariance(cov_options);
      std::vector<std::pair<const double*, const double*>> blocks = {{z.data(), z.data()}};
      if (covariance.Compute(blocks, &problem)) {
        std::array<double, kP * kP> c{};
        covariance.GetCovarianceBlock(z.data(), z.data(), c.data());
        for (std::size_t a = 0; a < p; ++a)
          for (std::size_t b = 0; b < p; ++b) {
            const int ia = free_index[a], ib = free_index[b];
            cov(a, b) = c[ia * kP + ib] * specs_[ia].scale * specs_[ib].scale * g.residual_scale * g.variance_inflation;
          }
        have_cov = cov.allFinite();
      }
    }
    if (!options.compute_covariance) {
      summary.usable = summary.converged;
      return summary;
    }
    if (have_cov) {
      fill_uncertainty(summary, free_index, cov, specs_, dof);
    } else {
      mark_bounds(summary, free_index, specs_);
      summary.message += std::string(summary.message.empty() ? "" : "; ") +
                         "no intervals: the covariance could not be computed (parameters not identifiable from this "
                         "window), so the values are a point estimate";
    }
    bool any_at_bound = false;
    for (const auto& fp : summary.parameters) any_at_bound = any_at_bound || fp.at_bound;
    if (any_at_bound) {
      std::string names;
      for (const auto& fp : summary.parameters)
        if (fp.at_bound) names += (names.empty() ? "" : ", ") + fp.name;
      summary.message += std::string(summary.message.empty() ? "" : "; ") + "parameter(s) at a bound: " + names;
    }
    summary.usable = summary.converged && have_cov && !any_at_bound;
    // Converged but without intervals (no covariance, or a parameter held by its bound):
    // the values are still the law's best account of this window, reported as such.
    summary.point_estimate = summary.converged && !summary.usable;
    if (covariance_out) *covariance_out = cov;
    if (free_index_out) *free_index_out = free_index;
    return summary;
  }

 private:
  // All samples' residuals and their Jacobian from the model's analytic batch evaluator:
  // the N rows themselves, or (compressed) the p + 1 rows of the header comment.
  class AnalyticBatchCost final : public ceres::CostFunction {
   public:
    AnalyticBatchCost(const FitProblem* owner, const typename Model::AnalyticBatch* batch, bool compressed)
        : owner_(owner), batch_(*batch), compressed_(compressed) {
      const std::vector<Sample>& samples = owner->samples_;
      set_num_residuals(compressed ? kP + 1 : static_cast<int>(samples.size()));
      mutable_parameter_block_sizes()->push_back(kP);
      values_.resize(samples.size());
      inverse_sigma_.reserve(samples.size());
      for (const Sample& s : samples) inverse_sigma_.push_back(1.0 / s.sigma);
      for (int i = 0; i < kP; ++i) {
        scale_[i] = owner->specs_[i].scale;
        column_factor_[i] = owner->specs_[i].fixed ? 0.0 : -scale_[i];
        if (!owner->specs_[i].fixed) free_[free_count_++] = i;
      }
      if (compressed)
        for (Slot& slot : slots_) {
          // Not zeroed: every entry is written before it is read.
          slot.values.reset(new double[samples.size()]);
          slot.dvalue.reset(new double[samples.size() * kP]);
        }
    }

    bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
      double* jacobian = jacobians ? jacobians[0] : nullptr;
      if (!compressed_) return evaluate_rows(parameters[0], residuals, jacobian);
      return evaluate_compressed(parameters[0], residuals, jacobian);
    }

    // The N weighted residuals r_k = (y_k − value_k)/σ_k and, when `jacobian` is given,
    // dr/dz (N × kP row-major), z = p/scale.
    bool evaluate_rows(const double* z, double* residuals, double* jacobian) const {
      if (const Slot* slot = compressed_ ? slot_at(z) : nullptr) {
        // The model was evaluated at this very point for the compressed rows (typically the
        // solution, whose rows Ceres asked for): the same values, not computed again.
        const std::vector<Sample>& samples = owner_->samples_;
        const std::size_t n = samples.size();
        for (std::size_t k = 0; k < n; ++k) {
          const double inv_sigma = inverse_sigma_[k];
          residuals[k] = (samples[k].y - slot->values[k]) * inv_sigma;
          if (jacobian)
            for (int i = 0; i < kP; ++i) jacobian[k * kP + i] = slot->dvalue[k * kP + i] * (-scale_[i] * inv_sigma);
        }
        return true;
      }
      double p[kP];
      for (int i = 0; i < kP; ++i) p[i] = z[i] * scale_[i];
      // The model's dvalue/dp goes straight into the row-major Jacobian and is then
      // turned into dr/dz = −dvalue/dp · scale / σ in place.
      batch_.evaluate(p, values_.data(), jacobian);
      const std::vector<Sample>& samples = owner_->samples_;
      const std::size_t n = samples.size();
      for (std::size_t k = 0; k < n; ++k) {
        const double inv_sigma = inverse_sigma_[k];
        residuals[k] = (samples[k].y - values_[k]) * inv_sigma;
        if (jacobian)
          for (int i = 0; i < kP; ++i) jacobian[k * kP + i] *= -scale_[i] * inv_sigma;
      }
      return true;
    }

   private:
    using SquareMatrix = Eigen::Matrix<double, kP, kP>;
    using Vector = Eigen::Matrix<double, kP, 1>;

    // p + 1 residuals (zero-padded to kP + 1) with the same JᵀJ, Jᵀr and rᵀr over the free
    // parameters as the N rows; the fixed parameters' columns are zero (Ceres' subset
    // manifold ignores them). Without a Jacobian only the cost counts: (|r|, 0, ...).
    //
    // Ceres evaluates the cost alone at each candidate point and, when the step is taken,
    // the residuals and Jacobian again at that same point. So a cost-only call computes the
    // compressed rows as well and keeps them with their point (the last two points are
    // kept); the Jacobian call at a bitwise-equal point returns them instead of evaluating
    // the model a second time, and so does evaluate_rows() at the solution. Every call
    // returns exactly what it would have computed on its own (same loops, same order), so
    // the solver's path and the results are unchanged; a rejected candidate costs one
    // Jacobian evaluation instead of a cost-only one.
    bool evaluate_compressed(const double* z, double* residuals, double* jacobian) const {
      const Slot* slot = slot_at(z);
      if (!slot) {
        newest_ ^= 1;  // overwrite the older of the two points
        Slot& fresh = slots_[newest_];
        fresh.valid = true;
        std::copy(z, z + kP, fresh.z.begin());
        fresh.ok = compute_compressed(z, fresh);
        slot = &fresh;
      }
      if (!jacobian) {
        std::fill(residuals, residuals + kP + 1, 0.0);
        residuals[0] = std::sqrt(slot->rr);
        return std::isfinite(slot->rr);
      }
      std::copy(slot->residuals.begin(), slot->residuals.end(), residuals);
      std::copy(slot->jacobian.begin(), slot->jacobian.end(), jacobian);
      return slot->ok;
    }

    // The last two points evaluated in compressed form, with the model's values and
    // derivatives there and the compressed rows (two: the solver's current point and its
    // latest candidate, so the solution is still held when a final candidate was rejected).
    struct Slot {
      bool valid = false, ok = false;
      std::array<double, kP> z{};
      double rr = 0;
      std::array<double, kP + 1> residuals{};
      std::array<double, (kP + 1) * kP> jacobian{};
      std::unique_ptr<double[]> values, dvalue;  // N and N × kP
    };
    const Slot* slot_at(const double* z) const {
      for (const Slot& slot : slots_)
        if (slot.valid && std::equal(z, z + kP, slot.z.begin())) return &slot;
      return nullptr;
    }

    // The compressed rows at z (Jacobian (kP + 1) × kP row-major) and rᵀr.
    bool compute_compressed(const double* z, Slot& slot) const {
      double* residuals = slot.residuals.data();
      double* jacobian = slot.jacobian.data();
      double* rr_out = &slot.rr;
      const double* values = slot.values.get();
      const double* dvalue = slot.dvalue.get();
      double p[kP];
      for (int i = 0; i < kP; ++i) p[i] = z[i] * scale_[i];
      const std::vector<Sample>& samples = owner_->samples_;
      const std::size_t n = samples.size();
      std::fill(residuals, residuals + kP + 1, 0.0);
      batch_.evaluate(p, slot.values.get(), slot.dvalue.get());
      // Normal equations, dr/dz_i = −dvalue/dp_i · scale_i / σ (zero for a fixed parameter),
      // over all kP columns so the loops have fixed bounds; the free block is taken below.
      // The whole square G is accumulated (its upper triangle is what is used) and the
      // column factors are local: the triangle alone made GCC pack j through the stack, a
      // store-forwarding stall per sample that cost 2-3x this loop. Same sums, same order.
      const int m = free_count_;
      double G[kP][kP] = {}, g[kP] = {}, rr = 0;
      double column_factor[kP];
      for (int a = 0; a < kP; ++a) column_factor[a] = column_factor_[a];
      for (std::size_t k = 0; k < n; ++k) {
        const double inv_sigma = inverse_sigma_[k];
        const double r = (samples[k].y - values[k]) * inv_sigma;
        const double* d = dvalue + k * kP;
        double j[kP];
        for (int a = 0; a < kP; ++a) j[a] = d[a] * column_factor[a] * inv_sigma;
        rr += r * r;
        for (int a = 0; a < kP; ++a) g[a] += j[a] * r;
        for (int a = 0; a < kP; ++a)
          for (int b = 0; b < kP; ++b) G[a][b] += j[a] * j[b];
      }
      std::fill(jacobian, jacobian + (kP + 1) * kP, 0.0);
      *rr_out = rr;
      if (m == 0) {
        residuals[0] = std::sqrt(rr);
        return std::isfinite(rr);
      }
      SquareMatrix normal = SquareMatrix::Identity();  // padded to kP × kP
      Vector gradient = Vector::Zero();
      for (int a = 0; a < m; ++a) {
        gradient(a) = g[free_[a]];
        for (int b = a; b < m; ++b) normal(a, b) = normal(b, a) = G[free_[a]][free_[b]];
      }
      if (!normal.allFinite() || !gradient.allFinite() || !std::isfinite(rr)) return false;
      // R with RᵀR = JᵀJ and the compressed residual c = R⁻ᵀJᵀr (so J̃ᵀr̃ = Jᵀr).
      SquareMatrix R = SquareMatrix::Zero();
      Vector c = Vector::Zero();
      const Eigen::LLT<SquareMatrix> cholesky(normal);
      if (cholesky.info() == Eigen::Success) {
        R = cholesky.matrixU();
        c = cholesky.matrixL().solve(gradient);
      } else {
        // Only semi-definite (a parameter without influence here, e.g. F_y while δ0 = 0):
        // JᵀJ = V Λ Vᵀ, R = Λ^½ Vᵀ; directions with no curvature carry no gradient either.
        const Eigen::MatrixXd free_block = normal.topLeftCorner(m, m);
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(free_block);
        const Eigen::VectorXd& lambda = eigen.eigenvalues();
        const double floor = std::max(lambda.maxCoeff(), 0.0) * 1e-15 * m;
        for (int a = 0; a < m; ++a) {
          if (!(lambda(a) > floor)) continue;
          const double root = std::sqrt(lambda(a));
          for (int b = 0; b < m; ++b) R(a, b) = root * eigen.eigenvectors()(b, a);
          double along = 0;
          for (int b = 0; b < m; ++b) along += eigen.eigenvectors()(b, a) * gradient(b);
          c(a) = along / root;
        }
      }
      // Rows 0..m-1: R and c; row m: the rest of the cost, with a zero Jacobian.
      for (int a = 0; a < m; ++a) {
        residuals[a] = c(a);
        for (int b = 0; b < m; ++b) jacobian[a * kP + free_[b]] = R(a, b);
      }
      double explained = 0;  // |c|² over the free rows (a plain loop: GCC 12 misreads c.head(m))
      for (int a = 0; a < m; ++a) explained += c(a) * c(a);
      residuals[m] = std::sqrt(std::max(0.0, rr - explained));
      return true;
    }

    const FitProblem* owner_;
    const typename Model::AnalyticBatch& batch_;  // the problem's cache
    bool compressed_;
    std::array<double, kP> scale_{}, column_factor_{};
    std::array<int, kP> free_{};
    int free_count_ = 0;
    std::vector<double> inverse_sigma_;
    mutable std::vector<double> values_;  // the model's values (evaluate_rows)
    mutable std::array<Slot, 2> slots_;    // compressed: the last two points (evaluate_compressed)
    mutable int newest_ = 0;
  };

  // All samples' residuals in one evaluation (Jets of kP derivatives through the model).
  struct BatchResidual {
    explicit BatchResidual(const FitProblem* owner) : owner(owner) {}
    template <class T>
    bool operator()(const T* z, T* r) const {
      T p[kP];
      for (int i = 0; i < kP; ++i) p[i] = z[i] * owner->specs_[i].scale;
      const std::vector<Sample>& samples = owner->samples_;
      for (std::size_t k = 0; k < samples.size(); ++k) {
        const Sample& s = samples[k];
        r[k] = (T(s.y) - owner->model_(p, s)) / s.sigma;
      }
      return true;
    }
    const FitProblem* owner;
  };

  struct Residual {
    Residual(const FitProblem* owner, const Sample& s) : owner(owner), sample(s) {}
    template <class T>
    bool operator()(const T* z, T* r) const {
      T p[kP];
      for (int i = 0; i < kP; ++i) p[i] = z[i] * owner->specs_[i].scale;
      r[0] = (T(sample.y) - owner->model_(p, sample)) / sample.sigma;
      return true;
    }
    const FitProblem* owner;
    Sample sample;
  };

  double clamp_initial(int i) const {
    const auto& s = specs_[i];
    if (s.fixed) return s.initial;
    return std::min(std::max(s.initial, s.lower), s.upper);
  }

  // The analytic batch's per-sample constants, built with the problem from the samples' x
  // (not their σ); dropped when samples() hands out the samples to change.
  template <class M, bool = HasAnalyticBatch<M>>
  struct BatchOf {
    using type = char;  // no batch
  };
  template <class M>
  struct BatchOf<M, true> {
    using type = typename M::AnalyticBatch;
  };

  Model model_;
  std::vector<FitParameterSpec> specs_;
  std::vector<Sample> samples_;
  std::optional<typename BatchOf<Model>::type> batch_cache_;
};

}  // namespace graincal::fit
