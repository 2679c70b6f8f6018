#include "lib/fit/slip_scaling.hpp"

#include <gsl/gsl_cdf.h>

#include <cmath>

namespace graincal::fit {

namespace {

constexpr int kMaxVirginLegs = 6;

struct SlipScalingModel {
  // mu, delta_slip_ref_m, slip_exponent, then one rest-origin shift per virgin leg
  static constexpr int kParameters = 3 + kMaxVirginLegs;
  std::vector<int> shift_index;  // per leg: parameter index of its origin shift, -1 if none
  std::vector<ShearLeg> legs;
  double reference_force_N = 1.0;
  template <class T>
  T operator()(const T* p, const Sample& s) const {
    using std::pow;
    const ShearLeg& leg = legs[static_cast<std::size_t>(s.group)];
    const T delta_slip = p[1] * pow(T(leg.normal_force_N / reference_force_N), p[2]);
    const int k = shift_index[static_cast<std::size_t>(s.group)];
    const T origin = k >= 0 ? T(leg.origin_disp_m) + p[k] : T(leg.origin_disp_m);
    return laws::mindlin_leg_force(T(s.x), origin, T(leg.origin_force_N), leg.virgin, p[0],
                                   T(leg.normal_force_N), delta_slip);
  }
};

}  // namespace

SlipScalingResult fit_slip_scaling(const std::vector<ShearLeg>& legs_in, double reference_force_N,
                                   const FitOptions& options) {
  SlipScalingResult result;
  result.reference_force_N = reference_force_N;
  std::vector<ShearLeg> legs = legs_in;
  double lo = 1e300, hi = 0;
  for (const auto& l : legs) lo = std::min(lo, l.normal_force_N), hi = std::max(hi, l.normal_force_N);
  if (legs.size() < 2 || !(hi > 1.2 * lo)) {
    result.message = "the slip-displacement scaling needs legs at two or more normal forces (at least 20 % apart)";
    result.mindlin.message = result.free.message = result.message;
    return result;
  }
  SlipScalingModel model;
  model.reference_force_N = reference_force_N;
  std::vector<Sample> samples;
  for (std::size_t k = 0; k < legs.size(); ++k)
    for (Sample s : legs[k].samples) s.group = int(k), samples.push_back(s);
  model.legs = legs;
  // Start from a fit with the legs' own weights (σ already set by the tangential fits).
  double mu0 = 0.3, ref0 = 1e-6;
  {
    double acc = 0, accmu = 0;
    for (const auto& l : legs) {
      double plateau = 0;
      for (std::size_t i = l.samples.size() * 4 / 5; i < l.samples.size(); ++i) plateau = std::max(plateau, std::abs(l.samples[i].y));
      accmu += plateau / l.normal_force_N;
      acc += 1.0;
    }
    mu0 = accmu / acc * (legs.front().virgin ? 1.0 : 1.0);
  }
  // The legs' own scales (not a bench's stiffness): their longest travel and mean normal
  // force. δ_slip starts at a tenth of the travel at the mean force, carried to the
  // reference force by Mindlin's N^{2/3}; its bounds allow any exponent in [0, 2].
  double travel = 0, N_mean = 0;
  for (const auto& l : legs) {
    double d_lo = 1e300, d_hi = -1e300;
    for (const Sample& s : l.samples) d_lo = std::min(d_lo, s.x), d_hi = std::max(d_hi, s.x);
    if (d_hi > d_lo) travel = std::max(travel, d_hi - d_lo);
    N_mean += l.normal_force_N / double(legs.size());
  }
  const double ratio = reference_force_N / N_mean;
  ref0 = 0.1 * travel * std::cbrt(ratio * ratio);
  const double ref_lo = 1e-6 * travel * std::min(1.0, ratio * ratio), ref_hi = 1e3 * travel * std::max(1.0, ratio * ratio);
  const double shift_room = 0.015 * travel, shift_scale = 5e-4 * travel;
  std::vector<FitParameterSpec> specs = {
      {"mu", "1", mu0, 1e-3, 3.0, 0.1, false},
      {"delta_slip_ref_m", "m", ref0, ref_lo, ref_hi, ref0, false},
      {"slip_exponent", "1", 2.0 / 3.0, 0.0, 2.0, 1.0, true},
  };
  int virgin = 0;
  for (const auto& leg : legs) {
    if (leg.virgin && virgin < kMaxVirginLegs) {
      model.shift_index.push_back(3 + virgin);
      ++virgin;
    } else {
      model.shift_index.push_back(-1);
    }
  }
  for (int k = 0; k < kMaxVirginLegs; ++k)
    specs.push_back({"origin_shift_" + std::to_string(k) + "_m", "m", 0.0, -shift_room, shift_room, shift_scale, k >= virgin});
  FitProblem<SlipScalingModel> fixed_problem(model, specs, samples);
  result.mindlin = fixed_problem.solve(options);
  specs[0].initial = result.mindlin.parameters[0].value;
  for (std::size_t k = 0; k < specs.size(); ++k) specs[k].initial = result.mindlin.parameters[k].value;
  specs[2].fixed = false;
  FitProblem<SlipScalingModel> free_problem(model, specs, samples);
  result.free = free_problem.solve(options);
  result.mindlin.law = "mindlin_deresiewicz, delta_slip = delta_ref (N/N_ref)^(2/3)";
  result.free.law = "mindlin_deresiewicz, delta_slip = delta_ref (N/N_ref)^beta";

  const double chi_m = result.mindlin.goodness.rss_weighted, chi_f = result.free.goodness.rss_weighted;
  const double dof_f = double(result.free.goodness.n_points) - double(result.free.goodness.n_parameters);
  const double s2 = chi_f / dof_f;
  result.likelihood_ratio = std::max(0.0, (chi_m - chi_f) / s2);
  result.p_value = gsl_cdf_chisq_Q(result.likelihood_ratio, 1.0);
  const bool bic_free = result.free.goodness.bic < result.mindlin.goodness.bic;
  result.preferred = (result.p_value < 0.05 && bic_free) ? "free_exponent" : "mindlin_2/3";
  if (!result.mindlin.converged || !result.free.converged)
    result.message = "one of the scaling fits did not converge; the comparison is not reliable";
  return result;
}

}  // namespace graincal::fit
