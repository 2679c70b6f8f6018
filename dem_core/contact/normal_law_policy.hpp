#pragma once
// Normal-law policies of the DEM contact kernel (dem_core/contact/hertz_mindlin_contact.hpp
// is templated on one, so the smooth-Hertz loop pays nothing for the hook). The policies are
// the rows of lib/laws/normal_law_registry.hpp themselves (lib/laws/normal_law.hpp lists what
// each gives: F, k_n = dF/dδ, a = k_n/(2E*) at an overlap δ > 0, the elastic energy
// ∫₀^δ F dδ′ for packing measures and dk_n/dδ for the linear response's Δk_t = 8G*Δa term).
// The Mindlin spring (k_t = 8G*a), the Tsuji damping (η_n ∝ √(m* k_n), i.e. ∝ √a) and the
// Coulomb limit then use that a unchanged.
#include <utility>

#include "dem_core/contact/normal_law_settings.hpp"
#include "lib/laws/normal_law.hpp"
#include "lib/laws/normal_law_registry.hpp"

namespace graincal::dem {

using laws::NormalResponse;
using HertzNormal = laws::HertzNormalLaw;
using RoughHertzNormal = laws::RoughHertzLaw;

// Calls f(policy) with the policy the settings select (the run-time → compile-time switch).
template <class F>
decltype(auto) with_normal_law(const NormalLawSettings& s, F&& f) {
  return laws::with_normal_law_row(s.kind.index, law_parameters(s), std::forward<F>(f));
}

// Cold-path helpers (measures, G_max network, servo stiffness): the same numbers the force
// loop uses, for one pair.
struct NormalLawPoint {
  NormalResponse response;
  double stiffness_slope_N_per_m2 = 0;  // dk_n/dδ
  double elastic_energy_J = 0;          // ∫₀^δ F dδ'
};
inline NormalLawPoint normal_law_point(const NormalLawSettings& s, double delta, double E_star, double R_star) {
  return with_normal_law(s, [&](const auto& law) {
    NormalLawPoint p;
    p.response = law(delta, E_star, R_star);
    p.stiffness_slope_N_per_m2 = law.stiffness_slope(delta, E_star, R_star);
    p.elastic_energy_J = law.elastic_energy(delta, E_star, R_star);
    return p;
  });
}
inline NormalResponse normal_response(const NormalLawSettings& s, double delta, double E_star, double R_star) {
  return with_normal_law(s, [&](const auto& law) { return law(delta, E_star, R_star); });
}

}  // namespace graincal::dem
