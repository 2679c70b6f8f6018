#include "lib/fit/tangent_stiffness.hpp"

#include <algorithm>
#include <cmath>

namespace graincal::fit {

// Each window's straight-line slope from running sums instead of one gsl_fit_linear per
// window: O(n) instead of O(n · half_width). The sums are of values measured from the
// first sample and kept in long double, so the differences of sums that give a window's
// centred moments keep their digits (a window spans ~1e-7 m of a branch that spans ~1e-5 m).
// tests/lib/test_fit_tangent_stiffness.cpp checks it against gsl_fit_linear per window.
std::vector<double> smoothed_derivative(const std::vector<double>& x, const std::vector<double>& y,
                                        std::size_t half_width) {
  const std::size_t n = std::min(x.size(), y.size());
  std::vector<double> d(n, std::nan(""));
  if (n < 3) return d;
  std::vector<long double> sx(n + 1, 0.0L), sy(n + 1, 0.0L), sxx(n + 1, 0.0L), sxy(n + 1, 0.0L);
  const long double x0 = x[0], y0 = y[0];
  for (std::size_t i = 0; i < n; ++i) {
    const long double u = x[i] - x0, v = y[i] - y0;
    sx[i + 1] = sx[i] + u;
    sy[i + 1] = sy[i] + v;
    sxx[i + 1] = sxx[i] + u * u;
    sxy[i + 1] = sxy[i] + u * v;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i >= half_width ? i - half_width : 0;
    const std::size_t hi = std::min(n, i + half_width + 1);
    if (hi - lo < 3) continue;
    const long double m = static_cast<long double>(hi - lo);
    const long double mx = (sx[hi] - sx[lo]) / m, my = (sy[hi] - sy[lo]) / m;
    const long double cxx = (sxx[hi] - sxx[lo]) - m * mx * mx;
    const long double cxy = (sxy[hi] - sxy[lo]) - m * mx * my;
    if (cxx > 0) d[i] = static_cast<double>(cxy / cxx);
  }
  return d;
}

}  // namespace graincal::fit
