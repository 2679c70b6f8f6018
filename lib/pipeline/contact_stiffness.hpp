#pragma once
// Contact stiffness laws for the linear-response G_max of a DEM sample (tools/pipeline/
// sample_gmax.hpp feeds them to dem_core/gmax/linear_response), evaluated at each
// contact's force F (force-matched: at a given p′ statics fixes the forces, only the
// stiffness law differs): the normal law's row (lib/laws/normal_law_registry.hpp) gives
//   k_n = dF/dδ at the overlap that carries F        (Row::stiffness_at_force)
//   tangential k_t = kt_ratio · 8G*a_eff, a_eff = k_n/(2E*)  (Mindlin 1949; for a rough or
//              flattened contact the tangential spring sees the same contact patch, a_eff,
//              as the normal one — Yimsiri & Soga 2000)
// E may differ per particle (E_i drawn from the fitted distribution): E*, G* of the pair
// from lib/laws/contact_geometry.hpp.
#include <cstddef>
#include <optional>
#include <vector>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/material_parameters.hpp"
#include "lib/laws/mindlin.hpp"
#include "lib/laws/normal_law_registry.hpp"

namespace graincal::pipeline {

struct StiffnessParameters {
  double E_Pa = laws::kYoungModulus.default_value;
  double poisson = laws::kPoissonRatio.default_value;
  double kt_ratio = 1.0;
  // The normal law: a row of lib/laws/normal_law_registry.hpp with its parameters (spec
  // order). Unset: rough_hertz with the two values below when roughness_m > 0, else hertz
  // (the pipeline's callers set those two; to go once they set normal_law).
  std::optional<std::size_t> normal_law;
  laws::NormalLawParameters normal_law_parameters{};
  double roughness_m = 0;
  double roughness_force_N = 0.3;
  const std::vector<double>* particle_E_Pa = nullptr;  // per particle, overrides E_Pa
};

struct ContactStiffness {
  double kn_N_per_m = 0, kt_N_per_m = 0;
};

// The row and parameters the stiffness is evaluated with.
inline std::size_t normal_law_of(const StiffnessParameters& p, laws::NormalLawParameters& parameters) {
  if (p.normal_law) {
    parameters = p.normal_law_parameters;
    return *p.normal_law;
  }
  if (p.roughness_m > 0) {
    parameters = {p.roughness_m, p.roughness_force_N, 0.0, 0.0};
    return laws::normal_law_index_of<laws::RoughHertzLaw>();
  }
  parameters = {};
  return laws::normal_law_index_of<laws::HertzNormalLaw>();
}

// Stiffnesses of the contact between particles i and j (indices into particle_E_Pa when
// given) that carries the elastic normal force F (N) with effective radius R* (m).
inline ContactStiffness contact_stiffness(double force_N, double R_star_m, std::size_t i, std::size_t j,
                                          const StiffnessParameters& p) {
  const double Ei = p.particle_E_Pa ? (*p.particle_E_Pa)[i] : p.E_Pa;
  const double Ej = p.particle_E_Pa ? (*p.particle_E_Pa)[j] : p.E_Pa;
  const double E_star = effective_modulus(Ei, p.poisson, Ej, p.poisson);
  const double G_star = effective_shear_modulus(Ei, p.poisson, Ej, p.poisson);
  ContactStiffness k;
  if (!(force_N > 0)) return k;
  laws::NormalLawParameters parameters;
  const std::size_t row = normal_law_of(p, parameters);
  k.kn_N_per_m = laws::with_normal_law_row(row, parameters, [&](const auto& law) {
    using Row = std::decay_t<decltype(law)>;
    return Row::stiffness_at_force(force_N, E_star, R_star_m, parameters.data());
  });
  const double a_eff = k.kn_N_per_m / (2.0 * E_star);
  k.kt_N_per_m = p.kt_ratio * laws::mindlin_no_slip_stiffness(G_star, a_eff);
  return k;
}

}  // namespace graincal::pipeline
