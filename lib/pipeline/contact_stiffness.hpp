#pragma once
// Contact stiffness laws for the linear-response G_max of a DEM sample (tools/pipeline/
// sample_gmax.hpp feeds them to dem_core/gmax/linear_response), evaluated at each
// contact's force F (force-matched: at a given p′ statics fixes the forces, only the
// stiffness law differs), built from lib/laws kernels:
//   smooth Hertz–Mindlin  k_n = 2E*a, a = √(R* δ_H(F))                (lib/laws/hertz.hpp)
//   rough Hertz           k_n = 1/[(δ_r/F_r)e^{−F/F_r} + (2/3)δ_H/F]   (lib/laws/rough_hertz.hpp)
//   tangential (both)     k_t = kt_ratio · 8G*a_eff, a_eff = k_n/(2E*)  (Mindlin 1949; for the
//                         rough contact the tangential spring sees the same softened
//                         contact patch, a_eff, as the normal one — Yimsiri & Soga 2000)
// E may differ per particle (E_i drawn from the fitted distribution): E*, G* of the pair
// from lib/laws/contact_geometry.hpp.
#include <cstddef>
#include <vector>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"
#include "lib/laws/rough_hertz.hpp"

namespace graincal::pipeline {

struct StiffnessParameters {
  double E_Pa = 70e9;
  double poisson = 0.12;
  double kt_ratio = 1.0;
  double roughness_m = 0;        // 0: smooth Hertz
  double roughness_force_N = 0.3;
  const std::vector<double>* particle_E_Pa = nullptr;  // per particle, overrides E_Pa
};

struct ContactStiffness {
  double kn_N_per_m = 0, kt_N_per_m = 0;
};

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
  k.kn_N_per_m = p.roughness_m > 0
                     ? laws::rough_hertz_stiffness_at_force(force_N, E_star, R_star_m, p.roughness_m,
                                                            p.roughness_force_N)
                     : laws::hertz_stiffness_at_force(force_N, E_star, R_star_m);
  const double a_eff = k.kn_N_per_m / (2.0 * E_star);
  k.kt_N_per_m = p.kt_ratio * laws::mindlin_no_slip_stiffness(G_star, a_eff);
  return k;
}

}  // namespace graincal::pipeline
