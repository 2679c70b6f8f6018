#pragma once
// One Hertz–Mindlin contact, evaluated per pair per step (the DEM hot loop).
//   normal      F_n = (4/3) E* √R* δ^{3/2} − η_n v_n              (lib/laws/hertz.hpp)
//   tangential  ξ ← ξ projected on the current tangent plane, magnitude kept;
//               ξ ← ξ + v_t dt;  F_t = k_t ξ + η_t v_t,  k_t = 8 G* a  (lib/laws/mindlin.hpp)
//   Coulomb     |F_t| ≤ μ F_n^el: on slip F_t is rescaled to μ F_n^el and ξ made
//               consistent, ξ = (F_t − η_t v_t)/k_t (LAMMPS 'tangential mindlin').
//   damping     η_n = α(e) √(m* (4/3) E* a), η_t = ratio × η_n     (tsuji_damping.hpp);
//               α √(m* (4/3) E*) is PairState::damping_factor (0: no viscous damping)
// Vectors: n is the unit normal from i to j, v_r the velocity of j's contact point relative
// to i's, ξ the displacement of j relative to i; the force returned acts ON i
// (F_i = −F_n n + F_t), the force on j is its negative.
// References: Johnson (1985) Contact Mechanics §4, §7; Mindlin & Deresiewicz (1953);
// Thornton, Cummins & Cleary (2013) Powder Technol. 233, 30 (history rotation).
#include <cmath>

#include "dem_core/neighbor/neighbor_list.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::dem {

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

inline ContactResult hertz_mindlin_contact(const double n[3], double delta, const double vr[3],
                                           PairState& s, const ContactModel& model) {
  ContactResult r;
  // a = √(R*δ), k_n = 2E*a; Hertz F = ∫k_n dδ = (2/3) k_n δ = (4/3)E*√R* δ^{3/2}: one
  // square root instead of the three of laws::hertz_force (the same law, checked in tests)
  const double a = laws::hertz_contact_radius(delta, s.R_star);
  const double kn = laws::hertz_tangent_stiffness(delta, s.E_star, s.R_star);
  const double fn_el = (2.0 / 3.0) * kn * delta;
  // η_n = α √(m* (4/3)E* a) = damping_factor √a, damping_factor fixed at the rebuild
  const double eta_n = s.damping_factor * std::sqrt(a);
  const double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
  const double fn = fn_el - eta_n * vn;  // along +n on j (repulsive when positive)

  const double vt[3] = {vr[0] - vn * n[0], vr[1] - vn * n[1], vr[2] - vn * n[2]};
  double* xi = s.xi;
  // keep the spring in the current tangent plane: project, restore the magnitude
  const double xin = xi[0] * n[0] + xi[1] * n[1] + xi[2] * n[2];
  const double xi2 = xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2];
  xi[0] -= xin * n[0];
  xi[1] -= xin * n[1];
  xi[2] -= xin * n[2];
  if (xi2 > 0.0) {
    // scale = |ξ|/|ξ_projected| = (1 − q)^{−1/2}, q = (ξ·n)²/|ξ|²; the normal turns by
    // ~√q per step, so q is tiny and the series is exact to rounding (q < 1e-4: error < q³)
    const double q = xin * xin / xi2;
    const double scale = q < 1.0e-4 ? 1.0 + q * (0.5 + 0.375 * q)
                                    : (q < 1.0 ? 1.0 / std::sqrt(1.0 - q) : 0.0);
    xi[0] *= scale;
    xi[1] *= scale;
    xi[2] *= scale;
  }
  xi[0] += vt[0] * model.dt;
  xi[1] += vt[1] * model.dt;
  xi[2] += vt[2] * model.dt;

  const double kt = laws::mindlin_no_slip_stiffness(s.G_star, a);
  const double eta_t = model.tangential_ratio * eta_n;
  double ft[3] = {kt * xi[0] + eta_t * vt[0], kt * xi[1] + eta_t * vt[1], kt * xi[2] + eta_t * vt[2]};
  const double ft2 = ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2];
  const double fmax = s.mu * fn_el;
  r.sliding = ft2 > fmax * fmax;
  if (r.sliding) {
    const double c = fmax / std::sqrt(ft2);
    const double inv_kt = 1.0 / kt;
    for (int k = 0; k < 3; ++k) {
      ft[k] *= c;
      xi[k] = (ft[k] - eta_t * vt[k]) * inv_kt;
    }
  }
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

}  // namespace graincal::dem
