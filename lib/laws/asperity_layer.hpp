#pragma once
// The asperity layer in series with Hertz, written once: its displacement at a force, the
// derivatives, the force at a displacement (the inversion) and the stored energy.
//   layer      δ_a(F) = δ_r (1 − e^{−F/F_r})            δ_r = roughness_m: the layer's full extent
//                                                       F_r = roughness_force_N: the force over
//                                                             which it gives way (or flattens)
//   in series  δ(F) = δ_a(F) + δ_H(F),  δ_H(F) = (3F / (4E*√R*))^{2/3}      (lib/laws/hertz.hpp)
//   compliance C(F) = dδ/dF = (δ_r/F_r) e^{−F/F_r} + (2/3) δ_H(F)/F = 1/k_n
//   slope      C′(F) = −(δ_r/F_r²) e^{−F/F_r} − (2/9) δ_H/F²;  dk_n/dδ = −C′/C³
//   energy     U(δ) = ∫₀^δ F dδ′ = F δ − ∫₀^F δ dF′ = F δ − δ_r [F − F_r (1 − e^{−F/F_r})] − (3/5) F δ_H
//              (integration by parts; ∫₀^F c F′^{2/3} dF′ = (3/5) F δ_H)
// For F ≫ F_r the layer is used up: Hertz about the origin shifted by δ_r, k_n → 2E*a.
// Three laws use this curve: the fit's plastic offset (lib/laws/hertz_plastic_offset.hpp:
// irreversible in a test, the same curve on first loading), the DEM's reversible rough
// contact (lib/laws/rough_hertz.hpp), and the apparatus effects / virtual apparatus that add
// it to a log (lib/effects/asperity_layer.hpp, lib/apparatus/asperity_layer.hpp).
// References: Greenwood, J.A. & Tripp, J.H. (1967) J. Appl. Mech. 34, 153–159 (rough-surface
// compliance vanishing once the Hertz load dominates); Johnson (1985) Contact Mechanics §4.2.
// Stateless and templated on T (Ceres Jets in fits, double in the DEM core and tests).
#include <algorithm>
#include <cmath>

#include "lib/laws/hertz.hpp"

namespace graincal::laws {

// δ_a(F) = δ_r (1 − e^{−F/F_r}); 0 for F ≤ 0.
template <class T>
T asperity_layer_compression(const T& F, const T& roughness, const T& roughness_force) {
  using std::exp;
  if (!(F > T(0))) return T(0);
  return roughness * (T(1) - exp(-F / roughness_force));
}

// dδ_a/dF = (δ_r/F_r) e^{−F/F_r}.
template <class T>
T asperity_layer_compliance(const T& F, const T& roughness, const T& roughness_force) {
  using std::exp;
  return roughness / roughness_force * exp(-F / roughness_force);
}

// δ_a with its partial derivatives in double, for fits that carry an analytic Jacobian
// (lib/fit/normal_fit.cpp's batch): ∂δ_a/∂δ_r = 1 − e, ∂δ_a/∂F_r = −δ_r e F/F_r², e = e^{−F/F_r};
// inv_roughness_force = 1/F_r (computed once per evaluation). F ≤ 0: all zero.
struct AsperityLayerValue {
  double value, d_roughness, d_roughness_force;
};
inline AsperityLayerValue asperity_layer_with_derivatives(double F, double roughness, double inv_roughness_force) {
  if (!(F > 0)) return {0.0, 0.0, 0.0};
  const double e = std::exp(-F * inv_roughness_force);
  return {roughness * (1.0 - e), 1.0 - e, -roughness * e * F * inv_roughness_force * inv_roughness_force};
}

// δ(F) = δ_a(F) + δ_H(F), the layer in series with Hertz (F ≤ 0: 0).
template <class T>
T asperity_hertz_displacement(const T& F, const T& E_star, const T& R_star, const T& roughness,
                              const T& roughness_force) {
  return asperity_layer_compression(F, roughness, roughness_force) + hertz_overlap_at_force(F, E_star, R_star);
}

// C(F) = dδ/dF (1/k_n); F is floored at 1e-12 N, where the Hertz term's 1/F^{1/3} is finite.
template <class T>
T asperity_hertz_compliance(const T& F, const T& E_star, const T& R_star, const T& roughness,
                            const T& roughness_force) {
  const T Fp = F > T(1e-12) ? F : T(1e-12);
  const T hertz = T(2) / T(3) * hertz_overlap_at_force(Fp, E_star, R_star) / Fp;
  return asperity_layer_compliance(Fp, roughness, roughness_force) + hertz;
}

// dk_n/dδ = −C′(F)/C(F)³ at the force F > 0 the contact carries (0 otherwise).
template <class T>
T asperity_hertz_stiffness_slope(const T& F, const T& E_star, const T& R_star, const T& roughness,
                                 const T& roughness_force) {
  using std::exp;
  if (!(F > T(0))) return T(0);
  const T dH = hertz_overlap_at_force(F, E_star, R_star);
  const T e = exp(-F / roughness_force);
  const T C = roughness / roughness_force * e + T(2.0 / 3.0) * dH / F;
  const T dC = -roughness / (roughness_force * roughness_force) * e - T(2.0 / 9.0) * dH / (F * F);
  return -dC / (C * C * C);
}

// The force F(δ) and the compliance C = dδ/dF there, from one iteration.
template <class T>
struct AsperityHertzRoot {
  T force_N = T(0), compliance_m_per_N = T(0);
};

// F(δ) inverts δ(F) (strictly increasing) in the variable u = F^{1/3}: δ_H = c u² with
// c = (4/3 E*√R*)^{−2/3}, so each step costs one expm1 and no cbrt. With x = u³/F_r,
// a = 3δ_r/F_r, e = e^{−x}:
//   g(u) = δ_r (1 − e) + c u² − δ,   g′ = a e u² + 2c u,   g″ = a e u (2 − 3x) + 2c,
//   g‴ = a e (2 − 18x + 9x²).
// First guess: u_lo = √((δ − δ_r)/c) (the layer adds at most δ_r: g(u_lo) ≤ 0 but for
// rounding) when Hertz carries most of δ, else between u_lo and the layer-only root, clipped
// to [u_lo, hi]; bracket [0, hi = √(δ/c)] (Hertz alone, g(hi) ≥ 0), narrowed by the sign of
// each g evaluated. Halley steps (cubic: 2–3 steps; Newton where Halley's factor is far from
// 1, i.e. far from the root), bisection for a step that leaves the bracket. It stops once a
// step is below kStepTolerance·u: the root is then good to ~(step/u)³ ≈ 1e-18, and C =
// g′/(3u²) is carried from the last evaluated u to the returned one by Taylor to second
// order (error ~(step/u)³), so k_n needs no second exp and no cbrt. The DEM force loop calls
// this per pair per step (T = double).
inline constexpr double kAsperityHertzStepTolerance = 1e-6;
template <class T>
AsperityHertzRoot<T> asperity_hertz_solve(const T& delta, const T& E_star, const T& R_star, const T& roughness,
                                          const T& roughness_force) {
  using std::abs;
  using std::cbrt;
  using std::expm1;
  using std::log1p;
  using std::sqrt;
  AsperityHertzRoot<T> r;
  if (!(delta > T(0))) return r;
  const T s = cbrt(T(4.0 / 3.0) * E_star * sqrt(R_star));  // u = s √δ_H
  const T c = T(1) / (s * s);
  const T inv_Fr = T(1) / roughness_force, a3 = T(3) * roughness * inv_Fr;
  const T below = delta - roughness;
  const T u_lo = below > T(0) ? s * sqrt(below) : T(0);  // bounds for the first guess
  T hi = s * sqrt(delta);
  T lo = T(0);  // the bracket is kept from evaluated signs only (u_lo may round above the root)
  T u = u_lo;
  if (!(below > T(0.5) * delta)) {  // the asperity layer carries a good part of δ
    const T Fa = below < T(0) ? -roughness_force * log1p(-delta / roughness) : hi * hi * hi;
    u = std::min(hi, std::max(u_lo, T(0.5) * (cbrt(Fa) + u_lo)));
  }
  for (int it = 0; it < 60; ++it) {
    const T u2 = u * u, F = u2 * u;
    const T em1 = expm1(-F * inv_Fr), e = T(1) + em1;  // expm1: 1 − e exact at F ≪ F_r
    const T g = c * u2 - roughness * em1 - delta;
    if (g > T(0)) hi = u; else lo = u;
    const T ae = a3 * e;
    const T g1 = ae * u2 + T(2) * c * u;
    const T g2 = ae * u * (T(2) - T(3) * F * inv_Fr) + T(2) * c;
    const T newton = g / g1, damp = T(1) - T(0.5) * newton * g2 / g1;
    T step = damp > T(0.5) && damp < T(2) ? newton / damp : newton;  // Halley near the root
    T next = u - step;
    const bool inside = next >= lo && next <= hi;
    if (!inside) {
      next = T(0.5) * (lo + hi);
      step = u - next;
    }
    if ((inside && abs(step) <= T(kAsperityHertzStepTolerance) * next) || hi - lo <= T(1e-15) * hi) {
      r.force_N = next * next * next;
      const T x = F * inv_Fr, g3 = ae * (T(2) - T(18) * x + T(9) * x * x);
      r.compliance_m_per_N = (g1 - step * (g2 - T(0.5) * step * g3)) / (T(3) * next * next);
      return r;
    }
    u = next;
  }
  r.force_N = u * u * u;
  r.compliance_m_per_N = asperity_hertz_compliance(r.force_N, E_star, R_star, roughness, roughness_force);
  return r;
}

// U(δ) = ∫₀^δ F dδ′ at the force F = F(δ) the contact carries there.
template <class T>
T asperity_hertz_energy(const T& delta, const T& F, const T& E_star, const T& R_star, const T& roughness,
                        const T& roughness_force) {
  using std::expm1;
  if (!(delta > T(0))) return T(0);
  const T dH = hertz_overlap_at_force(F, E_star, R_star);
  const T asperity = roughness * (F - roughness_force * -expm1(-F / roughness_force));
  return F * delta - asperity - T(0.6) * F * dH;
}

}  // namespace graincal::laws
