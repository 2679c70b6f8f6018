#pragma once
// Tsuji viscous damping of a Hertz contact, set from the coefficient of restitution e.
//   η = α(e) √(m* k),  k = (4/3) E* a  (a = √(R* δ)), i.e. η ∝ δ^{1/4}, which makes the
//   restitution independent of the impact velocity.
//   α(e) = 1.2728 − 4.2783 e + 11.087 e² − 22.348 e³ + 27.467 e⁴ − 18.022 e⁵ + 4.8218 e⁶
//   (LAMMPS 'damping tsuji'). NOTE: with η = α √(m* (4/3)E* a) this polynomial does NOT give
//   e back: it gives 0.616 for e = 0.5 and 0.853 for e = 0.8 (the contact ODE solved
//   exactly, tests/dem/test_hertz_mindlin_contact.cpp). It is kept to reproduce LAMMPS.
//   restitution_alpha(e) solves the same dimensionless oscillator
//       ξ'' = −ξ^{3/2} − α ξ^{1/4} ξ',  ξ(0) = 0, ξ'(0) = 1,  e = −ξ'(exit)
//   (scaling shows e depends on α only) by bisection, so the set e is what one gets.
// Reference: Tsuji, Tanaka & Ishida (1992) Powder Technol. 71, 239–250; the polynomial as
// in the LAMMPS pair_style granular documentation.
#include <stdexcept>
#include <string>

namespace graincal::dem {

inline double tsuji_alpha(double restitution) {
  const double e = restitution;
  if (!(e > 0.0 && e <= 1.0))
    throw std::invalid_argument("Tsuji damping: restitution must lie in (0, 1], got " +
                                std::to_string(e));
  return 1.2728 + e * (-4.2783 + e * (11.087 + e * (-22.348 + e * (27.467 + e * (-18.022 + e * 4.8218)))));
}

// α for which the damped Hertz contact returns exactly e (RK4 + bisection, ~1 ms).
double restitution_alpha(double restitution);
// Restitution of the damped Hertz oscillator with coefficient α (the forward problem).
double restitution_of_alpha(double alpha);

}  // namespace graincal::dem
