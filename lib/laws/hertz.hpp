#pragma once
// Hertz normal contact of two elastic spheres.
//   F  = (4/3) E* √R* δ^{3/2}        (δ > 0: overlap, compression positive)
//   a  = √(R* δ)                      contact radius
//   kn = dF/dδ = 2 E* a               the TANGENT normal stiffness, the one GrainCal reports
// E*, R* from lib/laws/contact_geometry.hpp.
// Reference: Hertz (1882); Johnson, K.L. (1985) Contact Mechanics, eq. 4.22–4.23.
// Stateless and templated on T so that Ceres' Jet, the DEM core (double) and the tests
// evaluate the same code.
#include <cmath>

namespace graincal::laws {

template <class T>
T hertz_force(const T& delta, const T& E_star, const T& R_star) {
  using std::sqrt;
  if (!(delta > T(0))) return T(0);
  return T(4.0 / 3.0) * E_star * sqrt(R_star) * delta * sqrt(delta);
}

template <class T>
T hertz_contact_radius(const T& delta, const T& R_star) {
  using std::sqrt;
  if (!(delta > T(0))) return T(0);
  return sqrt(R_star * delta);
}

template <class T>
T hertz_tangent_stiffness(const T& delta, const T& E_star, const T& R_star) {
  return T(2) * E_star * hertz_contact_radius(delta, R_star);
}

// Overlap that carries force F: δ = (3F / (4E*√R*))^{2/3}.
template <class T>
T hertz_overlap_at_force(const T& F, const T& E_star, const T& R_star) {
  using std::cbrt;
  using std::sqrt;
  if (!(F > T(0))) return T(0);
  const T x = T(3) * F / (T(4) * E_star * sqrt(R_star));
  return cbrt(x * x);
}

}  // namespace graincal::laws
