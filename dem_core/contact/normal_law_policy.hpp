#pragma once
// Normal-law policies of the DEM contact kernel (dem_core/contact/hertz_mindlin_contact.hpp
// is templated on one, so the smooth-Hertz loop pays nothing for the hook). A policy maps the
// overlap δ > 0 of a pair to (elastic normal force F, tangent stiffness k_n = dF/dδ, equivalent
// contact radius a = k_n / (2E*)); the Mindlin spring (k_t = 8G*a), the Tsuji damping
// (η_n ∝ √(m* k_n), i.e. ∝ √a) and the Coulomb limit then use that a unchanged. Each policy
// also gives the elastic energy ∫₀^δ F dδ' (packing measures) and dk_n/dδ (the linear
// response's Δk_t = 8G* Δa term).
//   HertzNormal       F = (4/3)E*√R* δ^{3/2}, k_n = 2E*√(R*δ), U = (2/5) F δ   (lib/laws/hertz.hpp)
//   RoughHertzNormal  δ(F) = δ_r(1 − e^{−F/F_r}) + δ_H(F), δ_H = (3F/(4E*√R*))^{2/3},
//                     k_n = 1/(dδ/dF), F(δ) by Newton on the law's δ(F)  (lib/laws/rough_hertz.hpp)
//                     U = F δ − ∫₀^F δ dF' = F δ − δ_r [F − F_r (1 − e^{−F/F_r})] − (3/5) F δ_H
//                     (integration by parts; ∫₀^F c F'^{2/3} dF' = (3/5) F δ_H)
// References: Johnson (1985) Contact Mechanics §4.2; Greenwood & Tripp (1967);
// Yimsiri & Soga (2000) Géotechnique 50, 559 (rough contacts and the G_max–p′ exponent).
#include <cmath>

#include "dem_core/contact/normal_law_settings.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/rough_hertz.hpp"

namespace graincal::dem {

struct NormalResponse {
  double force_N = 0, stiffness_N_per_m = 0, contact_radius_m = 0;
};

struct HertzNormal {
  static constexpr bool vectorizable = true;  // closed form, no loop: the force loop runs SIMD
  // branch-free for δ > 0 (the hot loop only calls it for touching pairs); δ ≤ 0 gives zeros
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    r.contact_radius_m = laws::hertz_contact_radius(delta, R_star);  // 0 for δ ≤ 0
    r.stiffness_N_per_m = 2.0 * E_star * r.contact_radius_m;
    // F = ∫k_n dδ = (2/3) k_n δ: one square root instead of laws::hertz_force's three
    r.force_N = (2.0 / 3.0) * r.stiffness_N_per_m * delta;
    return r;
  }
  double elastic_energy(double delta, double E_star, double R_star) const {
    return delta > 0 ? 0.4 * laws::hertz_force(delta, E_star, R_star) * delta : 0.0;
  }
  // dk_n/dδ = E* R*/a
  double stiffness_slope(double delta, double E_star, double R_star) const {
    const double a = laws::hertz_contact_radius(delta, R_star);
    return a > 0 ? E_star * R_star / a : 0.0;
  }
};

struct RoughHertzNormal {
  static constexpr bool vectorizable = false;  // F(δ) is an iterative inversion
  double roughness_m = 0, roughness_force_N = 0.25;
  // F(δ) inverts the law's explicit δ(F) (laws::rough_hertz_displacement) by Newton's method
  // in a bracket, per pair per step: lo = F_H(δ − δ_r) (δ(lo) ≤ δ, the layer adds at most
  // δ_r) and hi = F_H(δ) (δ(hi) ≥ δ). δ(F) is concave and increasing, so from lo Newton
  // climbs monotonically to the root (quadratically: 3–5 steps); a step leaving the bracket
  // is replaced by bisection. One exp and one cbrt per step, against the lib's general
  // bisection–Newton (laws::rough_hertz_force, same root, checked in tests/dem/test_normal_law).
  double force(double delta, double E_star, double R_star) const {
    if (!(delta > 0)) return 0.0;
    const double hertz_coeff = (4.0 / 3.0) * E_star * std::sqrt(R_star);  // F_H = c δ^{3/2}
    const double dH_per_F23 = std::cbrt(1.0 / (hertz_coeff * hertz_coeff));  // δ_H = that · F^{2/3}
    const double below = delta - roughness_m;
    double lo = below > 0 ? hertz_coeff * below * std::sqrt(below) : 0.0;
    double hi = hertz_coeff * delta * std::sqrt(delta);
    double F = lo > 0 ? lo : 0.5 * hi;
    for (int it = 0; it < 60; ++it) {
      const double e = std::exp(-F / roughness_force_N);
      const double c13 = std::cbrt(F);
      const double dH = dH_per_F23 * c13 * c13;
      const double g = roughness_m * (1.0 - e) + dH - delta;  // δ(F) − δ
      if (g > 0) hi = F; else lo = F;
      const double compliance = roughness_m / roughness_force_N * e + (2.0 / 3.0) * dH / F;
      double next = F - g / compliance;
      if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
      if (std::abs(next - F) <= 1e-14 * F || hi - lo <= 1e-15 * hi) return next;
      F = next;
    }
    return F;
  }
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    if (!(delta > 0)) return r;
    r.force_N = force(delta, E_star, R_star);
    r.stiffness_N_per_m =
        laws::rough_hertz_stiffness_at_force(r.force_N, E_star, R_star, roughness_m, roughness_force_N);
    r.contact_radius_m = r.stiffness_N_per_m / (2.0 * E_star);
    return r;
  }
  double elastic_energy(double delta, double E_star, double R_star) const {
    if (!(delta > 0)) return 0.0;
    const double F = force(delta, E_star, R_star);
    const double dH = laws::hertz_overlap_at_force(F, E_star, R_star);
    const double asperity = roughness_m * (F - roughness_force_N * -std::expm1(-F / roughness_force_N));
    return F * delta - asperity - 0.6 * F * dH;
  }
  // dk_n/dδ = (dk_n/dF) k_n = −C′(F)/C³ with C = dδ/dF = (δ_r/F_r) e^{−F/F_r} + (2/3) δ_H/F,
  // C′ = −(δ_r/F_r²) e^{−F/F_r} − (2/9) δ_H/F²
  double stiffness_slope(double delta, double E_star, double R_star) const {
    if (!(delta > 0)) return 0.0;
    const double F = force(delta, E_star, R_star);
    if (!(F > 0)) return 0.0;
    const double dH = laws::hertz_overlap_at_force(F, E_star, R_star);
    const double e = std::exp(-F / roughness_force_N);
    const double C = roughness_m / roughness_force_N * e + (2.0 / 3.0) * dH / F;
    const double dC = -roughness_m / (roughness_force_N * roughness_force_N) * e - (2.0 / 9.0) * dH / (F * F);
    return -dC / (C * C * C);
  }
};

// Calls f(policy) with the policy the settings select (the run-time → compile-time switch).
template <class F>
decltype(auto) with_normal_law(const NormalLawSettings& s, F&& f) {
  if (s.kind == NormalLawSettings::Kind::rough_hertz)
    return f(RoughHertzNormal{s.roughness_m, s.roughness_force_N});
  return f(HertzNormal{});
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
