#include "dem_core/contact/tsuji_damping.hpp"

#include <cmath>

namespace graincal::dem {

double restitution_of_alpha(double alpha) {
  auto acc = [alpha](double x, double v) {
    const double xp = x > 0 ? x : 0.0;
    return -xp * std::sqrt(xp) - alpha * std::sqrt(std::sqrt(xp)) * v;
  };
  double x = 0, v = 1;
  const double h = 2.0e-4;  // contact lasts ~3.2 in these units
  for (int k = 0; k < 200000; ++k) {
    const double k1x = v, k1v = acc(x, v);
    const double k2x = v + 0.5 * h * k1v, k2v = acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v, k3v = acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v, k4v = acc(x + h * k3x, v + h * k3v);
    const double xn = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (xn <= 0 && k > 0) {  // exit: interpolate the velocity at ξ = 0
      const double w = x / (x - xn);
      return -(v + w * (vn - v));
    }
    x = xn;
    v = vn;
  }
  return 0.0;  // overdamped: never leaves within the horizon
}

double restitution_alpha(double restitution) {
  tsuji_alpha(restitution);  // validates the range
  if (restitution >= 1.0) return 0.0;
  double lo = 0.0, hi = 1.0;
  while (restitution_of_alpha(hi) > restitution) hi *= 2;
  for (int it = 0; it < 50; ++it) {
    const double mid = 0.5 * (lo + hi);
    (restitution_of_alpha(mid) > restitution ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace graincal::dem
