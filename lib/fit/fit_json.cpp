#include "lib/fit/fit_json.hpp"

#include <cmath>

namespace graincal::fit {

namespace {
nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
}  // namespace

nlohmann::json to_json(const FitWindow& w) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& [b, e] : w.rows) rows.push_back({b, e});
  return {{"rule", w.rule}, {"rows", rows}, {"n_points", w.n_points},
          {"force_lower_N", number(w.force_lower_N)}, {"force_upper_N", number(w.force_upper_N)}};
}

nlohmann::json to_json(const Goodness& g) {
  return {{"n_points", g.n_points},
          {"n_parameters", g.n_parameters},
          {"rmse", number(g.rmse)},
          {"residual_unit", g.residual_unit},
          {"rss_weighted", number(g.rss_weighted)},
          {"reduced_chi2", number(g.reduced_chi2)},
          {"noise_sigma", number(g.noise_sigma)},
          {"noise_source", g.noise_source},
          {"residual_scale_s2", number(g.residual_scale)},
          {"residual_lag1_autocorrelation", number(g.residual_lag1_autocorrelation)},
          {"variance_inflation", number(g.variance_inflation)},
          {"aic", number(g.aic)},
          {"bic", number(g.bic)}};
}

nlohmann::json to_json(const FitSummary& s) {
  nlohmann::json j;
  j["law"] = s.law;
  j["converged"] = s.converged;
  j["usable"] = s.usable;
  j["message"] = s.message;
  j["point_estimate"] = s.point_estimate;
  j["notes"] = s.notes;
  j["iterations"] = s.iterations;
  nlohmann::json params = nlohmann::json::object();
  // An unusable fit (too few points, no plateau, not converged, a parameter on its bound)
  // gives its message and no numbers that look real. A point estimate (converged, no
  // covariance) gives its values with null errors and intervals.
  const bool values = s.usable || s.point_estimate;
  for (const auto& p : s.parameters)
    if (values) params[p.name] = {{"value", number(p.value)},
                      {"stderr", number(p.std_error)},
                      {"ci95", {number(p.ci95_low), number(p.ci95_high)}},
                      {"unit", p.unit},
                      {"fixed", p.fixed},
                      {"derived", p.derived},
                      {"at_bound", p.at_bound}};
  j["parameters"] = params;
  nlohmann::json matrix = nlohmann::json::array();
  for (Eigen::Index a = 0; s.usable && a < s.correlation.rows(); ++a) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index b = 0; b < s.correlation.cols(); ++b) row.push_back(number(s.correlation(a, b)));
    matrix.push_back(row);
  }
  j["correlation"] = {{"names", s.usable ? s.correlation_names : std::vector<std::string>{}}, {"matrix", matrix}};
  j["goodness"] = !values ? nlohmann::json::object() : to_json(s.goodness);
  j["fit_window"] = to_json(s.window);
  return j;
}

nlohmann::json to_json(const SensorResolution& r) {
  return {{"step", r.source == SensorResolution::Source::continuous ? nlohmann::json() : nlohmann::json(r.step)},
          {"source", r.source_name()},
          {"metadata_key", r.metadata_key}};
}

nlohmann::json to_json(const LogScales& s, bool tangential) {
  nlohmann::json j = {{"force_span_N", number(s.force_span_N)}, {"disp_span_m", number(s.disp_span_m)},
                      {"duration_s", number(s.duration_s)},
                      {"force_resolution_N", to_json(s.force_resolution)},
                      {"disp_resolution_m", to_json(s.disp_resolution)}};
  if (tangential) {
    j["tangential_force_span_N"] = number(s.tangential_force_span_N);
    j["tangential_disp_span_m"] = number(s.tangential_disp_span_m);
    j["tangential_force_resolution_N"] = to_json(s.tangential_force_resolution);
    j["tangential_disp_resolution_m"] = to_json(s.tangential_disp_resolution);
  }
  return j;
}

}  // namespace graincal::fit
