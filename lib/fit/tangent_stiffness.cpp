#include "lib/fit/tangent_stiffness.hpp"

#include <gsl/gsl_fit.h>

#include <algorithm>
#include <cmath>

namespace graincal::fit {

std::vector<double> smoothed_derivative(const std::vector<double>& x, const std::vector<double>& y,
                                        std::size_t half_width) {
  const std::size_t n = std::min(x.size(), y.size());
  std::vector<double> d(n, std::nan(""));
  if (n < 3) return d;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i >= half_width ? i - half_width : 0;
    const std::size_t hi = std::min(n, i + half_width + 1);
    if (hi - lo < 3) continue;
    double c0, c1, cov00, cov01, cov11, sumsq;
    if (gsl_fit_linear(x.data() + lo, 1, y.data() + lo, 1, hi - lo, &c0, &c1, &cov00, &cov01, &cov11, &sumsq) == 0)
      d[i] = c1;
  }
  return d;
}

}  // namespace graincal::fit
