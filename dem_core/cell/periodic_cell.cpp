#include "dem_core/cell/periodic_cell.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

namespace graincal::dem {

PeriodicCell PeriodicCell::cuboid(double Lx_m, double Ly_m, double Lz_m) {
  PeriodicCell c;
  c.h = Eigen::Vector3d(Lx_m, Ly_m, Lz_m).asDiagonal();
  c.validate();
  return c;
}

double PeriodicCell::volume() const { return h.determinant(); }

Eigen::Vector3d PeriodicCell::plane_spacing() const {
  const double V = volume();
  Eigen::Vector3d d;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d a = h.col((k + 1) % 3), b = h.col((k + 2) % 3);
    d[k] = V / a.cross(b).norm();
  }
  return d;
}

Eigen::Vector3d PeriodicCell::to_fractional(const Eigen::Vector3d& x) const {
  return h.partialPivLu().solve(x);
}

Eigen::Vector3d PeriodicCell::wrap(const Eigen::Vector3d& x) const {
  Eigen::Vector3d s = to_fractional(x);
  for (int k = 0; k < 3; ++k) {
    s[k] -= std::floor(s[k]);
    if (s[k] >= 1.0) s[k] = 0.0;  // −1e-17 − floor → 1.0 in floating point
  }
  return h * s;
}

void PeriodicCell::validate() const {
  if (!h.allFinite() || !velocity_gradient.allFinite())
    throw std::invalid_argument("periodic cell: h and the velocity gradient L must be finite");
  const double V = volume();
  if (!(V > 0))
    throw std::invalid_argument("periodic cell: det h must be positive (right-handed edge "
                                "vectors as columns), got " + std::to_string(V) + " m^3");
}

}  // namespace graincal::dem
