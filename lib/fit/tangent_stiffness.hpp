#pragma once
// The normal TANGENT stiffness dF/dδ, from the data and from the fitted law.
// Data: slope of a local straight-line least-squares fit of F on δ over a moving window
// of ±half_width samples of the loading branch, i.e. a smoothed derivative (the slope
// gsl_fit_linear gives per window, here from running sums in O(n)). Law: 1/(dδ/dF) of the fitted curve, which is 2E*a once the asperity
// offset has given way (lib/laws/hertz.hpp).
#include <cstddef>
#include <vector>

namespace graincal::fit {

struct TangentStiffnessCurve {
  std::vector<double> disp_m;            // measured normal displacement
  std::vector<double> data_N_per_m;      // smoothed dF/dδ of the data
  std::vector<double> law_N_per_m;       // fitted law's tangent stiffness at the same points
  std::vector<double> hertz_2Ea_N_per_m;  // 2E*a with a = √(R* δ_H(F))
};

// Smoothed derivative dy/dx of samples ordered along the branch.
std::vector<double> smoothed_derivative(const std::vector<double>& x, const std::vector<double>& y,
                                        std::size_t half_width);

}  // namespace graincal::fit
