#include "lib/calibration/gmax_calibration.hpp"

#include <nlopt.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace graincal::calibration {

namespace {

struct Context {
  const std::vector<CalibratedParameter>* parameters;
  const GmaxObjective* objective;
  GmaxCalibrationResult* result;
};

std::vector<double> unscale(const std::vector<CalibratedParameter>& p, const double* xs) {
  std::vector<double> x(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) x[k] = p[k].lower + xs[k] * (p[k].upper - p[k].lower);
  return x;
}

double nlopt_objective(unsigned n, const double* xs, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free
  auto* c = static_cast<Context*>(data);
  const std::vector<double> x = unscale(*c->parameters, xs);
  double e = (*c->objective)(x);
  if (!std::isfinite(e)) e = std::numeric_limits<double>::max() / 4;  // a failed sample: far from any optimum
  c->result->history.push_back({x, e});
  ++c->result->evaluations;
  return e;
}

const char* reason(nlopt_result r) {
  switch (r) {
    case NLOPT_SUCCESS: return "success";
    case NLOPT_STOPVAL_REACHED: return "objective reached stopval";
    case NLOPT_FTOL_REACHED: return "relative change of the error below ftol_rel";
    case NLOPT_XTOL_REACHED: return "relative change of the parameters below xtol_rel";
    case NLOPT_MAXEVAL_REACHED: return "evaluation budget spent (maxeval)";
    case NLOPT_MAXTIME_REACHED: return "time budget spent";
    case NLOPT_ROUNDOFF_LIMITED: return "roundoff limited";
    case NLOPT_FORCED_STOP: return "forced stop";
    case NLOPT_OUT_OF_MEMORY: return "out of memory";
    case NLOPT_INVALID_ARGS: return "invalid arguments";
    default: return "failure";
  }
}

}  // namespace

GmaxCalibrationResult calibrate_to_gmax(std::vector<CalibratedParameter> parameters, const GmaxObjective& objective,
                                        const GmaxCalibrationSettings& settings) {
  if (parameters.empty()) throw std::invalid_argument("G_max calibration: no parameter to calibrate");
  for (const auto& p : parameters) {
    if (!(p.upper > p.lower))
      throw std::invalid_argument("G_max calibration: " + p.name + ": upper bound " + std::to_string(p.upper) +
                                  " is not above lower bound " + std::to_string(p.lower));
    if (!(p.start >= p.lower && p.start <= p.upper))
      throw std::invalid_argument("G_max calibration: " + p.name + ": start " + std::to_string(p.start) +
                                  " outside [" + std::to_string(p.lower) + ", " + std::to_string(p.upper) + "]");
  }
  GmaxCalibrationResult result;
  std::vector<double> start;
  for (const auto& p : parameters) start.push_back(p.start);
  result.initial_error = objective(start);
  ++result.evaluations;
  result.history.push_back({start, result.initial_error});
  if (!std::isfinite(result.initial_error))
    throw std::invalid_argument("G_max calibration: the error at the start is not finite");

  const unsigned n = unsigned(parameters.size());
  nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, n);
  std::vector<double> lo(n, 0.0), hi(n, 1.0), xs(n), step(n, 0.15);
  for (unsigned k = 0; k < n; ++k)
    xs[k] = (parameters[k].start - parameters[k].lower) / (parameters[k].upper - parameters[k].lower);
  Context ctx{&parameters, &objective, &result};
  nlopt_set_lower_bounds(opt, lo.data());
  nlopt_set_upper_bounds(opt, hi.data());
  nlopt_set_min_objective(opt, nlopt_objective, &ctx);
  nlopt_set_ftol_rel(opt, settings.relative_tolerance);
  nlopt_set_xtol_rel(opt, settings.x_tolerance);
  nlopt_set_maxeval(opt, settings.max_evaluations);
  nlopt_set_initial_step(opt, step.data());
  double best = 0;
  const nlopt_result code = nlopt_optimize(opt, xs.data(), &best);
  nlopt_destroy(opt);
  result.nlopt_code = int(code);
  result.stop_reason = reason(code);
  const std::vector<double> x = unscale(parameters, xs.data());
  if (code < 0 || !(best <= result.initial_error)) {
    // keep the start when NLopt failed or found nothing better (never report a worse point)
    for (auto& p : parameters) p.value = p.start;
    result.final_error = result.initial_error;
  } else {
    for (unsigned k = 0; k < n; ++k) parameters[k].value = x[k];
    result.final_error = best;
  }
  for (auto& p : parameters) {
    const double xs_k = (p.value - p.lower) / (p.upper - p.lower);
    p.at_lower_bound = xs_k <= settings.bound_tolerance;
    p.at_upper_bound = xs_k >= 1.0 - settings.bound_tolerance;
  }
  result.parameters = std::move(parameters);
  return result;
}

}  // namespace graincal::calibration
