#pragma once
// Hardin's power law for the small-strain shear modulus of a sand,
//   G_max = A (p′ / p_a)^n ,   p_a = 100 kPa (reference pressure; stated in every output),
// fitted by least squares on ln G = ln A + n ln(p′/p_a) (constant relative error: the
// scatter of G_max about the law is multiplicative). Intervals: Student-t on the two
// coefficients with the residual variance (ν = m − 2), A's interval as exp of ln A's
// (asymmetric). Needs ≥ 3 points for intervals (2 points: the line, no interval).
// References: Hardin & Richart (1963) J. Soil Mech. Found. Div. 89(1), 33; Hardin &
// Black (1968); the least-squares line: GSL gsl_fit_linear.
#include <string>
#include <vector>

namespace graincal::fit {

struct HardinFit {
  double reference_pressure_Pa = 1.0e5;
  double A_Pa = 0, A_low_Pa = 0, A_high_Pa = 0;   // value and interval
  double n = 0, n_low = 0, n_high = 0;
  double confidence = 0.95;
  double relative_scatter = 0;   // residual standard deviation of ln G
  std::size_t points = 0;
  bool has_intervals = false;
  std::string note;
};

// Throws std::invalid_argument when fewer than 2 points, lengths differ, or a value is
// not positive.
HardinFit fit_hardin(const std::vector<double>& p_Pa, const std::vector<double>& G_Pa,
                     double reference_pressure_Pa = 1.0e5, double confidence = 0.95);

double hardin_G(const HardinFit& fit, double p_Pa);

}  // namespace graincal::fit
