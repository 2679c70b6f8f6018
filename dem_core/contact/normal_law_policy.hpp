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
#include <algorithm>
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

  // The root F of δ(F) = δ and the compliance dδ/dF there (1/k_n), from the same iteration.
  struct Root {
    double force_N = 0, compliance_m_per_N = 0;
  };
  // F(δ) inverts the law's explicit δ(F) (laws::rough_hertz_displacement) per pair per step,
  // in the variable u = F^{1/3}: δ_H = c u² with c = (4/3 E*√R*)^{−2/3}, so each step costs one
  // expm1 and no cbrt. With x = u³/F_r, a = 3δ_r/F_r, e = e^{−x}:
  //   g(u) = δ_r (1 − e) + c u² − δ,   g′ = a e u² + 2c u,   g″ = a e u (2 − 3x) + 2c,
  //   g‴ = a e (2 − 18x + 9x²).
  // First guess: u_lo = √((δ − δ_r)/c) (the layer adds at most δ_r: g(u_lo) ≤ 0 but for
  // rounding) when Hertz carries most of δ, else between u_lo and the asperity-layer-only
  // root, clipped to [u_lo, hi]; bracket [0, hi = √(δ/c)] (Hertz alone, g(hi) ≥ 0), narrowed
  // by the sign of each g evaluated. Halley steps (cubic: 2–3 steps; Newton where Halley's
  // factor is far from 1, i.e. far from the root), bisection for a step that leaves the bracket. It stops once a step is below
  // kStepTolerance·u: the returned root is then good to ~(step/u)³ ≈ 1e-18, and the
  // compliance dδ/dF = g′/(3u²) is carried from the last evaluated u to the returned one by
  // Taylor to second order (error ~(step/u)³), so k_n needs no second exp and no cbrt.
  // Same root as the lib's general bisection–Newton (laws::rough_hertz_force), checked in
  // tests/dem/test_normal_law.
  static constexpr double kStepTolerance = 1e-6;
  Root solve(double delta, double E_star, double R_star) const {
    Root r;
    if (!(delta > 0)) return r;
    const double s = std::cbrt((4.0 / 3.0) * E_star * std::sqrt(R_star));  // u = s √δ_H
    const double c = 1.0 / (s * s);
    const double inv_Fr = 1.0 / roughness_force_N, a3 = 3.0 * roughness_m * inv_Fr;
    const double below = delta - roughness_m;
    const double u_lo = below > 0 ? s * std::sqrt(below) : 0.0;  // bounds for the first guess
    double hi = s * std::sqrt(delta);
    double lo = 0.0;  // the bracket is kept from evaluated signs only (u_lo may round above the root)
    double u = u_lo;
    if (!(below > 0.5 * delta)) {  // the asperity layer carries a good part of δ
      const double Fa = below < 0 ? -roughness_force_N * std::log1p(-delta / roughness_m) : hi * hi * hi;
      u = std::min(hi, std::max(u_lo, 0.5 * (std::cbrt(Fa) + u_lo)));
    }
    for (int it = 0; it < 60; ++it) {
      const double u2 = u * u, F = u2 * u;
      const double em1 = std::expm1(-F * inv_Fr), e = 1.0 + em1;  // expm1: 1 − e exact at F ≪ F_r
      const double g = c * u2 - roughness_m * em1 - delta;
      if (g > 0) hi = u; else lo = u;
      const double ae = a3 * e;
      const double g1 = ae * u2 + 2.0 * c * u;
      const double g2 = ae * u * (2.0 - 3.0 * F * inv_Fr) + 2.0 * c;
      const double newton = g / g1, damp = 1.0 - 0.5 * newton * g2 / g1;
      double step = damp > 0.5 && damp < 2.0 ? newton / damp : newton;  // Halley near the root
      double next = u - step;
      const bool inside = next >= lo && next <= hi;
      if (!inside) {
        next = 0.5 * (lo + hi);
        step = u - next;
      }
      if ((inside && std::abs(step) <= kStepTolerance * next) || hi - lo <= 1e-15 * hi) {
        r.force_N = next * next * next;
        const double x = F * inv_Fr, g3 = ae * (2.0 - 18.0 * x + 9.0 * x * x);
        r.compliance_m_per_N = (g1 - step * (g2 - 0.5 * step * g3)) / (3.0 * next * next);
        return r;
      }
      u = next;
    }
    r.force_N = u * u * u;
    r.compliance_m_per_N =
        laws::hertz_plastic_offset_compliance(r.force_N, E_star, R_star, roughness_m, roughness_force_N);
    return r;
  }
  double force(double delta, double E_star, double R_star) const { return solve(delta, E_star, R_star).force_N; }
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    const Root root = solve(delta, E_star, R_star);
    if (!(root.force_N > 0)) return r;
    r.force_N = root.force_N;
    r.stiffness_N_per_m = 1.0 / root.compliance_m_per_N;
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
