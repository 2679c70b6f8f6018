#pragma once
// Effective elastic constants and radius of a two-sphere contact, defined once here.
//   E* = [ (1-ν1²)/E1 + (1-ν2²)/E2 ]⁻¹        G* = [ (2-ν1)/G1 + (2-ν2)/G2 ]⁻¹
//   R* = R1 R2 / (R1 + R2)                    G  = E / (2(1+ν))
// Johnson, K.L. (1985) Contact Mechanics, §4.2 (Hertz) and §7.2 (Mindlin).
#include <stdexcept>
#include <string>

namespace graincal {

template <class T>
T effective_modulus(T E1, T nu1, T E2, T nu2) {
  return T(1) / ((T(1) - nu1 * nu1) / E1 + (T(1) - nu2 * nu2) / E2);
}

template <class T>
T shear_modulus(T E, T nu) { return E / (T(2) * (T(1) + nu)); }

template <class T>
T effective_shear_modulus(T E1, T nu1, T E2, T nu2) {
  return T(1) / ((T(2) - nu1) / shear_modulus(E1, nu1) + (T(2) - nu2) / shear_modulus(E2, nu2));
}

template <class T>
T effective_radius(T R1, T R2) { return R1 * R2 / (R1 + R2); }

// Identical materials (both grains of one sand): the common case in the fits.
template <class T>
T effective_modulus(T E, T nu) { return E / (T(2) * (T(1) - nu * nu)); }

template <class T>
T effective_shear_modulus(T E, T nu) { return shear_modulus(E, nu) / (T(2) * (T(2) - nu)); }

// Validated pair geometry in SI, for callers that hold plain numbers.
struct ContactGeometry {
  double R1_m, R2_m, nu;
  ContactGeometry(double R1, double R2, double poisson) : R1_m(R1), R2_m(R2), nu(poisson) {
    if (!(R1 > 0) || !(R2 > 0))
      throw std::invalid_argument("contact geometry: radii must be positive, got R1=" +
                                  std::to_string(R1) + " m, R2=" + std::to_string(R2) + " m");
    if (!(poisson > -1.0 && poisson < 0.5))
      throw std::invalid_argument("contact geometry: Poisson's ratio must lie in (-1, 0.5), got " +
                                  std::to_string(poisson));
  }
  double R_star() const { return effective_radius(R1_m, R2_m); }
};

}  // namespace graincal
