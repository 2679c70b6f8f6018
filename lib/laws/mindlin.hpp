#pragma once
// Mindlin–Deresiewicz tangential contact at constant normal force N, partial slip.
//   virgin loading  T(δ) = μN [1 − (1 − δ/δ_slip)^{3/2}]   for 0 ≤ δ ≤ δ_slip, μN beyond
//   initial stiffness  k_t0 = 3μN / (2 δ_slip)  (= 8 G* a in Mindlin's theory, so that
//                      δ_slip = 3μN / (16 G* a))
//   reversal from (δr, Tr): Masing's rule, the virgin curve doubled in both axes,
//                      T = Tr − 2 f((δr − δ)/2) with f the virgin curve signed by direction
//   incremental (DEM): dT = k_t dδ with k_t = 8 G* a, capped by Coulomb |T| ≤ μN
// References: Mindlin, R.D. & Deresiewicz, H. (1953) J. Appl. Mech. 20, 327–344;
// Johnson, K.L. (1985) Contact Mechanics, §7.2–7.3; Masing, G. (1926).
#include <cmath>

namespace graincal::laws {

// Virgin curve for a displacement of either sign (odd in δ).
template <class T>
T mindlin_virgin_force(const T& delta, const T& mu, const T& N, const T& delta_slip) {
  using std::sqrt;
  const T s = delta < T(0) ? T(-1) : T(1);
  const T x = s * delta / delta_slip;
  if (!(x < T(1))) return s * mu * N;
  const T r = T(1) - x;
  return s * mu * N * (T(1) - r * sqrt(r));
}

// The virgin curve f(δ) with its partial derivatives in double, for fits that carry an
// analytic Jacobian (lib/fit/tangential_fit.cpp); mindlin_virgin_force under Jet is the
// reference they are tested against.
struct MindlinVirginValue {
  double f, df_dmu, df_dslip, df_ddelta;
};
inline MindlinVirginValue mindlin_virgin_with_derivatives(double delta, double mu, double N, double inv_slip) {
  const double s = delta < 0 ? -1.0 : 1.0;
  const double x = s * delta * inv_slip, muN = mu * N;
  if (!(x < 1.0)) return {s * muN, s * N, 0.0, 0.0};
  const double r = 1.0 - x, root = std::sqrt(r);
  return {s * muN * (1.0 - r * root), s * N * (1.0 - r * root), -1.5 * s * muN * root * x * inv_slip,
          1.5 * muN * root * inv_slip};
}

// Masing branch after a reversal at (delta_rev, force_rev).
template <class T>
T mindlin_masing_force(const T& delta, const T& delta_rev, const T& force_rev, const T& mu,
                       const T& N, const T& delta_slip) {
  const T half = (delta_rev - delta) / T(2);
  return force_rev - T(2) * mindlin_virgin_force(half, mu, N, delta_slip);
}

template <class T>
T mindlin_initial_stiffness(const T& mu, const T& N, const T& delta_slip) {
  return T(3) * mu * N / (T(2) * delta_slip);
}

// Mindlin's no-slip stiffness of a Hertz contact of radius a: k_t = 8 G* a.
template <class T>
T mindlin_no_slip_stiffness(const T& G_star, const T& a) {
  return T(8) * G_star * a;
}

// Slip displacement of a smooth Hertz contact: δ_slip = 3μN / (16 G* a).
template <class T>
T mindlin_slip_displacement(const T& mu, const T& N, const T& G_star, const T& a) {
  return T(3) * mu * N / (T(16) * G_star * a);
}

}  // namespace graincal::laws
