#include "dem_core/integrate/timestep.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "lib/laws/contact_geometry.hpp"

namespace graincal::dem {

double rayleigh_time_step(double r_min_m, double density_kg_m3, double E_Pa, double poisson) {
  if (!(r_min_m > 0) || !(density_kg_m3 > 0) || !(E_Pa > 0))
    throw std::invalid_argument("rayleigh_time_step: radius, density and E must be positive");
  const double G = shear_modulus(E_Pa, poisson);
  return std::numbers::pi * r_min_m * std::sqrt(density_kg_m3 / G) / (0.1631 * poisson + 0.8766);
}

}  // namespace graincal::dem
