#pragma once
// Bounded weighted least squares of a run-time effect stack (lib/effects/effect_model.hpp)
// for the diagnosis search, on Ceres (autodiff), with the stack's own parameter count as
// the Jet width: a 5-parameter stack differentiates in 5 lanes, not kMaxParameters.
//
// Same statistics as lib/fit/fit_problem.hpp (χ², BIC = N ln(χ²/N) + p ln N, covariance
// (JᵀJ)⁻¹ rescaled by s² = 2·cost/(N − p) and by the AR(1) inflation (1+ρ)/(1−ρ), ρ > 0),
// so the two agree on any stack (tests/lib/test_diagnosis_stack_fit.cpp). What differs is
// what the diagnosis needs and no more:
//   - tolerances: BIC is compared at a threshold of 10, i.e. χ² to ~1e-2 of N ≈ 3·10³
//     rows; a relative cost change below 1e-8 per step is far below that (and far below
//     the parameter intervals);
//   - no projected line search in the trust region: the step is projected on the bounds
//     by Ceres' box-constrained Plus; the line search cost one cost evaluation per trial
//     on every iteration and a third of the time;
//   - the covariance from the QR factor R of the final Jacobian (p × p SVD, same singular
//     values as J) instead of an N × p SVD.
// Owned by the diagnosis (lib/fit is another engineer's; FitProblem needs a static count).
#include <cstddef>
#include <string>
#include <vector>

#include "lib/effects/effect_model.hpp"
#include "lib/fit/fit_problem.hpp"
#include "lib/fit/fit_summary.hpp"

namespace graincal::diagnosis {

struct StackFitOptions {
  int max_iterations = 100;
  double function_tolerance = 1e-8;   // |Δcost|/cost of a step
  double parameter_tolerance = 1e-8;  // |Δz|/(|z| + tol), z = p/scale
  double gradient_tolerance = 1e-12;
  bool compute_covariance = true;
  bool autocorrelation_correction = true;  // as fit::FitOptions
};

struct StackFit {
  fit::FitSummary summary;       // parameters in spec order; residuals per sample
  std::vector<double> values;    // physical parameter values, spec order
  int residual_evaluations = 0;  // what Ceres spent (profiling, bench)
  int jacobian_evaluations = 0;
};

// Fits `layer` (parameter_count() == specs.size() ≤ kMaxParameters) to `samples`
// (Sample.group = index into data.rows). Throws std::invalid_argument on a count mismatch.
StackFit fit_stack(const effects::Layer& layer, const std::vector<fit::FitParameterSpec>& specs,
                   const effects::Data& data, const std::vector<fit::Sample>& samples,
                   const StackFitOptions& options = {});

}  // namespace graincal::diagnosis
