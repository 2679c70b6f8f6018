#include "lib/fit/fit_problem.hpp"

#include <Eigen/SVD>

#include <charconv>

namespace graincal::fit {

void mark_bounds(FitSummary& summary, const std::vector<int>& free_index, const std::vector<FitParameterSpec>& specs) {
  for (const int i : free_index) {
    auto& fp = summary.parameters[i];
    const double span = specs[i].upper - specs[i].lower;
    fp.at_bound = std::abs(fp.value - specs[i].lower) <= 1e-7 * span || std::abs(fp.value - specs[i].upper) <= 1e-7 * span;
  }
}

void fill_uncertainty(FitSummary& summary, const std::vector<int>& free_index, const Eigen::MatrixXd& covariance,
                      const std::vector<FitParameterSpec>& specs, double dof) {
  const double t = t_quantile_975(dof);
  const std::size_t p = free_index.size();
  mark_bounds(summary, free_index, specs);
  summary.correlation_names.clear();
  summary.correlation = Eigen::MatrixXd::Identity(p, p);
  for (std::size_t a = 0; a < p; ++a) {
    auto& fp = summary.parameters[free_index[a]];
    fp.std_error = std::sqrt(std::max(0.0, covariance(a, a)));
    fp.ci95_low = fp.value - t * fp.std_error;
    fp.ci95_high = fp.value + t * fp.std_error;
    summary.correlation_names.push_back(fp.name);
    for (std::size_t b = 0; b < p; ++b) {
      const double d = std::sqrt(covariance(a, a) * covariance(b, b));
      summary.correlation(a, b) = d > 0 ? covariance(a, b) / d : (a == b ? 1.0 : 0.0);
    }
  }
}

void add_derived_parameter(FitSummary& summary, const std::string& name, const std::string& unit, double value,
                           const Eigen::VectorXd& gradient_free, const Eigen::MatrixXd& covariance, double dof) {
  FittedParameter fp;
  fp.name = name;
  fp.unit = unit;
  fp.value = value;
  fp.derived = true;
  const double var = gradient_free.dot(covariance * gradient_free);
  fp.std_error = std::isfinite(var) ? std::sqrt(std::max(0.0, var)) : std::nan("");
  const double t = t_quantile_975(dof);
  fp.ci95_low = value - t * fp.std_error;
  fp.ci95_high = value + t * fp.std_error;
  // correlation of the derived parameter with the free ones
  const std::size_t p = summary.correlation.rows();
  if (p == static_cast<std::size_t>(gradient_free.size()) && std::isfinite(var) && var > 0) {
    Eigen::MatrixXd c = Eigen::MatrixXd::Identity(p + 1, p + 1);
    c.topLeftCorner(p, p) = summary.correlation;
    const Eigen::VectorXd cross = covariance * gradient_free;
    for (std::size_t a = 0; a < p; ++a) {
      const double r = cross(a) / std::sqrt(covariance(a, a) * var);
      c(a, p) = c(p, a) = r;
    }
    summary.correlation = c;
    summary.correlation_names.push_back(name);
  }
  summary.parameters.push_back(fp);
}

}  // namespace graincal::fit

namespace graincal::fit {

bool covariance_from_jacobian(const Eigen::MatrixXd& jacobian, double min_reciprocal_condition_number,
                              Eigen::MatrixXd* covariance) {
  if (jacobian.cols() == 0 || jacobian.rows() < jacobian.cols() || !jacobian.allFinite()) return false;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(jacobian, Eigen::ComputeThinV);
  const Eigen::VectorXd& singular = svd.singularValues();  // descending
  const double largest = singular(0);
  if (!(largest > 0)) return false;
  const double min_ratio = std::sqrt(min_reciprocal_condition_number);
  Eigen::VectorXd inverse_squared(singular.size());
  for (Eigen::Index i = 0; i < singular.size(); ++i) {
    if (singular(i) / largest < min_ratio) return false;  // rank deficient: not identifiable
    inverse_squared(i) = 1.0 / (singular(i) * singular(i));
  }
  *covariance = svd.matrixV() * inverse_squared.asDiagonal() * svd.matrixV().transpose();
  return true;
}

}  // namespace graincal::fit

namespace graincal::fit {

std::string number_text(double v) {
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, v, std::chars_format::general, 4);
  return std::string(text, written.ptr);
}

std::string termination_text(ceres::TerminationType type, int iterations) {
  const std::string after = " after " + std::to_string(iterations) + " iterations";
  switch (type) {
    case ceres::NO_CONVERGENCE:
      return "the fit did not settle" + after +
             ": the window's data may not follow the law (run graincal diagnose), or outliers pull it (try --robust huber)";
    case ceres::USER_FAILURE:
      return "the law could not be evaluated on this window" + after +
             " (a value left the range where it is defined): the window's forces or displacements are not what the "
             "law expects (check the column units, --column NAME:UNIT)";
    case ceres::FAILURE:
    default:
      return "the fit failed numerically" + after +
             ": the window's data give the law no well-defined slope (too few distinct readings, or a unit off by "
             "orders of magnitude; check --column NAME:UNIT and the resolutions force_resolution_N, disp_resolution_um)";
  }
}

}  // namespace graincal::fit
