#pragma once
// Tsuji viscous damping of a Hertz contact, set from the coefficient of restitution e.
//   η = α(e) √(m* k),  k = (4/3) E* a  (a = √(R* δ)), i.e. η ∝ δ^{1/4}, which makes the
//   restitution independent of the impact velocity.
//   α(e) = 1.2728 − 4.2783 e + 11.087 e² − 22.348 e³ + 27.467 e⁴ − 18.022 e⁵ + 4.8218 e⁶
//   (fit of the exact α(e) of the damped Hertz oscillator; LAMMPS 'damping tsuji').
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

}  // namespace graincal::dem
