#pragma once
// Normal-law policies for the DEM contact kernel: the narrowest hook through which the
// engine could evaluate a normal law other than smooth Hertz. A policy maps the overlap δ
// of a pair to (elastic normal force, tangent stiffness k_n, equivalent contact radius
// a = k_n / (2E*)); the Mindlin spring (k_t = 8G*a), the damping (η ∝ √a) and the Coulomb
// limit of dem_core/contact/hertz_mindlin_contact.hpp then use that a unchanged.
//   HertzNormal       F = (4/3)E*√R* δ^{3/2}, k_n = 2E*√(R*δ)         (lib/laws/hertz.hpp)
//   RoughHertzNormal  δ = δ_r(1 − e^{−F/F_r}) + δ_H(F), k_n = dF/dδ     (lib/laws/rough_hertz.hpp)
// NOT YET USED BY THE ENGINE: hertz_mindlin_contact() computes a, k_n and F_n inline (owned
// by the DEM engineer). Wiring it in means: (1) template hertz_mindlin_contact on a policy
// and replace its first three lines by `const NormalResponse r = law(delta, s)`; (2) give
// PairState the two roughness numbers (filled in fill_pair_constants from Material);
// (3) the elastic energy in packing_measures integrates F dδ of the policy, not 2/5 F δ.
// Until then the pipeline evaluates the rough law at the sample scale through the linear
// response of the frozen network (lib/pipeline/network_stiffness.hpp), force-matched.
#include <cmath>

#include "lib/laws/hertz.hpp"
#include "lib/laws/rough_hertz.hpp"

namespace graincal::dem {

struct NormalResponse {
  double force_N = 0, stiffness_N_per_m = 0, contact_radius_m = 0;
};

struct HertzNormal {
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    if (!(delta > 0)) return r;
    r.contact_radius_m = laws::hertz_contact_radius(delta, R_star);
    r.stiffness_N_per_m = 2.0 * E_star * r.contact_radius_m;
    r.force_N = (2.0 / 3.0) * r.stiffness_N_per_m * delta;
    return r;
  }
};

struct RoughHertzNormal {
  double roughness_m = 0, roughness_force_N = 0.25;
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    if (!(delta > 0)) return r;
    r.force_N = laws::rough_hertz_force(delta, E_star, R_star, roughness_m, roughness_force_N);
    r.stiffness_N_per_m = laws::rough_hertz_stiffness_at_force(r.force_N, E_star, R_star, roughness_m, roughness_force_N);
    r.contact_radius_m = r.stiffness_N_per_m / (2.0 * E_star);
    return r;
  }
};

}  // namespace graincal::dem
