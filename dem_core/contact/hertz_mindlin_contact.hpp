#pragma once
// One Hertz–Mindlin contact, evaluated per pair per step (the DEM hot loop), templated on
// the normal law (dem_core/contact/normal_law_policy.hpp: smooth Hertz or rough Hertz).
//   normal      F_n = F_law(δ) − η_n v_n,  k_n, a = k_n/(2E*) from the law  (Hertz: lib/laws/hertz.hpp)
//   tangential  ξ ← ξ projected on the current tangent plane, magnitude kept;
//               ξ ← ξ + v_t dt;  F_t = k_t ξ + η_t v_t,  k_t = 8 G* a  (lib/laws/mindlin.hpp)
//   Coulomb     |F_t| ≤ μ F_n^el: on slip F_t is rescaled to μ F_n^el and ξ made
//               consistent, ξ = (F_t − η_t v_t)/k_t (LAMMPS 'tangential mindlin').
//   damping     η_n = α(e) √(m* (4/3) E* a) = √(damping2 · a), η_t = ratio × η_n
//               (tsuji_damping.hpp); damping2 = α² m* (4/3) E* (0: no viscous damping)
// Vectors: n is the unit normal from i to j, v_r the velocity of j's contact point relative
// to i's, ξ the displacement of j relative to i; the force returned acts ON i
// (F_i = −F_n n + F_t), the force on j is its negative.
// Written without branches (selects only) so that the engine's loop over touching pairs
// vectorises with the smooth-Hertz policy (dem_core/system_forces.cpp).
// References: Johnson (1985) Contact Mechanics §4, §7; Mindlin & Deresiewicz (1953);
// Thornton, Cummins & Cleary (2013) Powder Technol. 233, 30 (history rotation).
#include <cmath>

#include "dem_core/contact/normal_law_policy.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::dem {

// The constants of one pair and its tangential spring (the scalar API: tests, the export
// comparison). The engine keeps only ξ per pair and derives the rest from per-particle data.
struct PairState {
  double xi[3];
  double R_star;      // m
  double m_star;      // kg, m_i m_j / (m_i + m_j)
  double E_star;      // Pa
  double G_star;      // Pa
  double mu;
  double damping_factor;  // α(e) √(m* (4/3) E*), kg^½ Pa^½: η_n = damping_factor √a
};

struct ContactModel {
  double tangential_ratio = 1;   // η_t / η_n
  double dt = 0;                 // s
};

struct ContactResult {
  double f[3];        // force on i, N (−F_n n + F_t)
  double ft[3];       // tangential part, N
  double fn_elastic;  // N, ≥ 0
  double a;           // contact radius, m
  bool sliding;
};

// The pair constants the kernel reads (per pair: derived in the loop, not stored).
struct PairConstants {
  double R_star, E_star, G_star, mu;
  double damping2;  // α² m* (4/3) E*, kg Pa: η_n = √(damping2 · a)
};

template <class NormalLaw>
inline ContactResult contact_force(const NormalLaw& law, const double n[3], double delta, const double vr[3],
                                   const PairConstants& pc, double xi[3], const ContactModel& model) {
  ContactResult r;
  const NormalResponse nr = law(delta, pc.E_star, pc.R_star);
  const double a = nr.contact_radius_m;
  const double fn_el = nr.force_N;
  const double eta_n = std::sqrt(pc.damping2 * a);
  const double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
  const double fn = fn_el - eta_n * vn;  // along +n on j (repulsive when positive)

  const double vt[3] = {vr[0] - vn * n[0], vr[1] - vn * n[1], vr[2] - vn * n[2]};
  // keep the spring in the current tangent plane: project, restore the magnitude
  const double xin = xi[0] * n[0] + xi[1] * n[1] + xi[2] * n[2];
  const double xi2 = xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2];
  // scale = |ξ|/|ξ_projected| = (1 − q)^{−1/2}, q = (ξ·n)²/|ξ|²; the normal turns by ~√q per
  // step, so q is tiny and the series is exact to rounding (q < 1e-4: error < q³)
  const double q = xi2 > 0.0 ? xin * xin / xi2 : 0.0;
  const double series = 1.0 + q * (0.5 + 0.375 * q);
  const double exact = q < 1.0 ? 1.0 / std::sqrt(1.0 - (q < 1.0 ? q : 0.0)) : 0.0;
  const double scale = q < 1.0e-4 ? series : exact;
  double x[3];
  for (int k = 0; k < 3; ++k) x[k] = (xi[k] - xin * n[k]) * scale + vt[k] * model.dt;

  const double kt = laws::mindlin_no_slip_stiffness(pc.G_star, a);
  const double eta_t = model.tangential_ratio * eta_n;
  double ft[3] = {kt * x[0] + eta_t * vt[0], kt * x[1] + eta_t * vt[1], kt * x[2] + eta_t * vt[2]};
  const double ft2 = ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2];
  const double fmax = pc.mu * fn_el;
  const bool sliding = ft2 > fmax * fmax;
  // on slip: F_t → μ F_n^el F_t/|F_t| and ξ = (F_t − η_t v_t)/k_t (selects, not branches)
  const double c = sliding ? fmax / std::sqrt(sliding ? ft2 : 1.0) : 1.0;
  const double inv_kt = 1.0 / (kt > 0 ? kt : 1.0);
  for (int k = 0; k < 3; ++k) {
    const double f = ft[k] * c;
    xi[k] = sliding ? (f - eta_t * vt[k]) * inv_kt : x[k];
    ft[k] = sliding ? f : ft[k];
  }
  r.sliding = sliding;
  r.f[0] = -fn * n[0] + ft[0];
  r.f[1] = -fn * n[1] + ft[1];
  r.f[2] = -fn * n[2] + ft[2];
  r.ft[0] = ft[0];
  r.ft[1] = ft[1];
  r.ft[2] = ft[2];
  r.fn_elastic = fn_el;
  r.a = a;
  return r;
}

// Smooth Hertz on a PairState (source-compatible scalar entry point).
inline ContactResult hertz_mindlin_contact(const double n[3], double delta, const double vr[3],
                                           PairState& s, const ContactModel& model) {
  const PairConstants pc{s.R_star, s.E_star, s.G_star, s.mu, s.damping_factor * s.damping_factor};
  return contact_force(HertzNormal{}, n, delta, vr, pc, s.xi, model);
}

}  // namespace graincal::dem
