#pragma once
// Joint fit of one grain pair's shear legs at several normal forces, testing Mindlin's
// scaling δ_slip = δ_ref (N/N_ref)^{β} with β = 2/3 (δ_slip = 3μN/(16G*a), a ∝ N^{1/3})
// against a free exponent β. μ is shared. Nested models, so:
//   likelihood ratio  Λ = (χ²_mindlin − χ²_free) / s²_free  ~ χ²(1) under Mindlin,
//   p = 1 − F_χ²(1)(Λ) (GSL), and BIC of each (N ln(χ²/N) + p ln N).
// Mindlin is preferred unless p < 0.05 AND BIC favours the free exponent.
#include <string>
#include <vector>

#include "lib/fit/fit_summary.hpp"
#include "lib/fit/tangential_fit.hpp"

namespace graincal::fit {

struct SlipScalingResult {
  FitSummary mindlin;  // mu, delta_slip_ref_m, slip_exponent (fixed 2/3)
  FitSummary free;     // mu, delta_slip_ref_m, slip_exponent (free)
  double reference_force_N = 1.0;
  double likelihood_ratio = 0, p_value = 1;
  std::string preferred;  // "mindlin_2/3" or "free_exponent"
  std::string message;
};

SlipScalingResult fit_slip_scaling(const std::vector<ShearLeg>& legs, double reference_force_N = 1.0,
                                   const FitOptions& options = {});

}  // namespace graincal::fit
