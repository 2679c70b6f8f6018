#include "lib/diagnosis/stack_fit.hpp"

#include "lib/fit/goodness.hpp"

#include <ceres/ceres.h>

#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace graincal::diagnosis {

namespace {

// All samples' residuals (y − model)/σ in one evaluation; z = p/scale.
template <int N>
struct StackResiduals {
  const effects::Layer* layer;
  const effects::Data* data;
  const std::vector<fit::Sample>* samples;
  const double* scale;
  template <class T>
  bool operator()(const T* z, T* r) const {
    T p[N];
    for (int i = 0; i < N; ++i) p[i] = z[i] * scale[i];
    const std::size_t n = samples->size();
    for (std::size_t k = 0; k < n; ++k) {
      const fit::Sample& s = (*samples)[k];
      const effects::Row& row = data->rows[static_cast<std::size_t>(s.group)];
      const effects::Point<T> q{T(row.x), T(row.carried), T(0), T(0), &row, data};
      r[k] = (T(s.y) - layer->eval(p, q)) / s.sigma;
    }
    return true;
  }
};

template <int N>
StackFit fit_n(const effects::Layer& layer, const std::vector<fit::FitParameterSpec>& specs, const effects::Data& data,
               const std::vector<fit::Sample>& samples, const StackFitOptions& options) {
  StackFit out;
  fit::FitSummary& summary = out.summary;
  std::array<double, N> scale{}, z{};
  for (int i = 0; i < N; ++i) {
    const auto& s = specs[std::size_t(i)];
    scale[i] = s.scale;
    z[i] = (s.fixed ? s.initial : std::clamp(s.initial, s.lower, s.upper)) / s.scale;
  }
  const std::size_t n = samples.size();
  ceres::Problem problem;
  auto* cost = new ceres::AutoDiffCostFunction<StackResiduals<N>, ceres::DYNAMIC, N>(
      new StackResiduals<N>{&layer, &data, &samples, scale.data()}, static_cast<int>(n));
  problem.AddResidualBlock(cost, nullptr, z.data());
  std::vector<int> fixed, free_index;
  for (int i = 0; i < N; ++i) (specs[std::size_t(i)].fixed ? fixed : free_index).push_back(i);
  if (!fixed.empty()) problem.SetManifold(z.data(), new ceres::SubsetManifold(N, fixed));
  for (int i = 0; i < N; ++i) {
    const auto& s = specs[std::size_t(i)];
    if (s.fixed) continue;
    problem.SetParameterLowerBound(z.data(), i, s.lower / s.scale);
    problem.SetParameterUpperBound(z.data(), i, s.upper / s.scale);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;  // N × p with p ≤ 10
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.max_num_line_search_step_size_iterations = 0;  // no projected line search (header)
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary ss;
  ceres::Solve(so, &problem, &ss);
  out.residual_evaluations = ss.num_residual_evaluations;
  out.jacobian_evaluations = ss.num_jacobian_evaluations;
  summary.iterations = static_cast<int>(ss.iterations.size());
  summary.converged = ss.termination_type == ceres::CONVERGENCE;
  if (!summary.converged) summary.message = fit::termination_text(ss.termination_type, summary.iterations);

  const std::size_t p = free_index.size();
  std::array<double, N> phys{};
  for (int i = 0; i < N; ++i) phys[i] = z[i] * scale[i];
  // Residuals and, when asked, the Jacobian at the solution in one evaluation.
  std::vector<double> wr(n), jac(options.compute_covariance ? n * N : 0);
  {
    const double* blocks[] = {z.data()};
    double* jblocks[] = {jac.data()};
    cost->Evaluate(blocks, wr.data(), options.compute_covariance ? jblocks : nullptr);
  }
  summary.residuals.resize(n);
  for (std::size_t k = 0; k < n; ++k) summary.residuals[k] = wr[k] * samples[k].sigma;
  // no robust loss here: s² = χ²/(N − p)
  fit::fill_goodness(summary.goodness, summary.residuals, samples, std::size_t(p), std::nullopt,
                     options.autocorrelation_correction);
  const auto& g = summary.goodness;
  const double dof = double(n) - double(p);
  for (int i = 0; i < N; ++i) {
    fit::FittedParameter fp;
    fp.name = specs[std::size_t(i)].name;
    fp.unit = specs[std::size_t(i)].unit;
    fp.value = phys[i];
    fp.fixed = specs[std::size_t(i)].fixed;
    fp.std_error = fp.ci95_low = fp.ci95_high = std::nan("");
    if (fp.fixed) fp.std_error = 0, fp.ci95_low = fp.ci95_high = fp.value;
    summary.parameters.push_back(fp);
    out.values.push_back(phys[i]);
  }
  if (!options.compute_covariance) {
    summary.usable = summary.converged;
    return out;
  }
  bool have_cov = false;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(Eigen::Index(p), Eigen::Index(p), std::nan(""));
  if (dof > 0 && p > 0) {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::Map<const RowMajor> J(jac.data(), static_cast<Eigen::Index>(n), N);
    Eigen::MatrixXd J_free(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(p));
    for (std::size_t a = 0; a < p; ++a) J_free.col(Eigen::Index(a)) = J.col(free_index[a]);
    if (J_free.allFinite()) {
      // JᵀJ = RᵀR: the covariance of J is the covariance of R (p × p).
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(J_free);
      const Eigen::MatrixXd R = qr.matrixQR().topRows(Eigen::Index(p)).triangularView<Eigen::Upper>();
      Eigen::MatrixXd c;
      if (fit::covariance_from_jacobian(R, 1e-14, &c)) {
        for (std::size_t a = 0; a < p; ++a)
          for (std::size_t b = 0; b < p; ++b)
            cov(Eigen::Index(a), Eigen::Index(b)) = c(Eigen::Index(a), Eigen::Index(b)) * scale[free_index[a]] *
                                                   scale[free_index[b]] * g.residual_scale * g.variance_inflation;
        have_cov = cov.allFinite();
      }
    }
  }
  if (have_cov) {
    fit::fill_uncertainty(summary, free_index, cov, specs, dof);
  } else {
    summary.message += std::string(summary.message.empty() ? "" : "; ") +
                       "covariance could not be computed (parameters not identifiable from this window)";
  }
  bool any_at_bound = false;
  std::string names;
  for (const auto& fp : summary.parameters)
    if (fp.at_bound) any_at_bound = true, names += (names.empty() ? "" : ", ") + fp.name;
  if (any_at_bound) summary.message += std::string(summary.message.empty() ? "" : "; ") + "parameter(s) at a bound: " + names;
  summary.usable = summary.converged && have_cov && !any_at_bound;
  return out;
}

}  // namespace

StackFit fit_stack(const effects::Layer& layer, const std::vector<fit::FitParameterSpec>& specs,
                   const effects::Data& data, const std::vector<fit::Sample>& samples, const StackFitOptions& options) {
  const int n = static_cast<int>(specs.size());
  if (n != layer.parameter_count() || n < 1 || n > effects::kMaxParameters)
    throw std::invalid_argument("fit_stack: " + std::to_string(n) + " parameter specs for a stack of " +
                                std::to_string(layer.parameter_count()) + " parameters (1.." +
                                std::to_string(effects::kMaxParameters) + " supported)");
  switch (n) {
#define GRAINCAL_FIT_CASE(N) \
  case N:                    \
    return fit_n<N>(layer, specs, data, samples, options);
    GRAINCAL_FOR_EACH_JET_WIDTH(GRAINCAL_FIT_CASE)
#undef GRAINCAL_FIT_CASE
  }
  throw std::logic_error("fit_stack: unreachable");
}

}  // namespace graincal::diagnosis
