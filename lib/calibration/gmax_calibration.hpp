#pragma once
// Calibration of the contact parameters the grain tests leave open against a G_max–p′
// target, with NLopt (C API). The objective is a callback — one evaluation is one G_max
// of every DEM sample (linear response of the frozen packings, lib/pipeline/
// network_stiffness.hpp, so each is cheap) — and returns the RMS of ln G_max against the
// target (lib/pipeline/gmax_target.hpp).
// Method: NLOPT_LN_BOBYQA (Powell 2009, bounded, derivative-free, quadratic models) in
// scaled coordinates x̂ = (x − lo)/(hi − lo) ∈ [0, 1], started from the grain-test values.
// BOBYQA is local; the objective here is smooth in (E, roughness) with one basin (E
// shifts ln G evenly, roughness tilts it), so a local method from the measured start is
// the right tool. Bounds come from the grain tests: E within its fitted range across
// grains, roughness between 0 and a multiple of the asperity layer the normal tests show.
// Reference: Powell, M.J.D. (2009) The BOBYQA algorithm for bound constrained optimization
// without derivatives, Cambridge NA Report NA2009/06; Johnson, S.G., The NLopt package.
#include <functional>
#include <string>
#include <vector>

namespace graincal::calibration {

struct CalibratedParameter {
  std::string name;  // with unit: "E_Pa", "roughness_m"
  double lower = 0, upper = 0, start = 0;
  double value = 0;  // result
  std::string source;  // where the bounds came from (stated in the report)
  // The result sits on a bound (within `bound_tolerance` of the range): the target wants
  // the parameter beyond what the grain tests allow, and its value says only "at least /
  // at most this" — not a calibrated value.
  bool at_lower_bound = false, at_upper_bound = false;
};

struct GmaxCalibrationSettings {
  double relative_tolerance = 1e-4;  // on the objective
  double x_tolerance = 1e-4;         // on the scaled parameters
  int max_evaluations = 60;
  double bound_tolerance = 1e-3;     // of the scaled range: closer than this is "on the bound"
};

struct CalibrationStep {
  std::vector<double> x;
  double error = 0;
};

struct GmaxCalibrationResult {
  std::vector<CalibratedParameter> parameters;
  double initial_error = 0, final_error = 0;
  int evaluations = 0;
  std::string algorithm = "NLOPT_LN_BOBYQA";
  int nlopt_code = 0;
  std::string stop_reason;
  std::vector<CalibrationStep> history;
};

using GmaxObjective = std::function<double(const std::vector<double>& x)>;

// Throws std::invalid_argument for empty or inverted bounds, a start outside them, or a
// non-finite objective at the start.
GmaxCalibrationResult calibrate_to_gmax(std::vector<CalibratedParameter> parameters, const GmaxObjective& objective,
                                        const GmaxCalibrationSettings& settings = {});

}  // namespace graincal::calibration
