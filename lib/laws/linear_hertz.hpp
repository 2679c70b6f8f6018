#pragma once
// Linear-then-Hertz normal contact as a registry row: linear below a threshold force F_c,
// Hertzian above, joined so that the force AND its slope are continuous at F_c.
//   δ_c = δ_H(F_c) = (3F_c / (4E*√R*))^{2/3}      the Hertz overlap at F_c
//   k_c = 2E* a_c, a_c = √(R* δ_c)                 Hertz's tangent stiffness at F_c
//   F ≤ F_c:  F = k_c δ                          (δ ≤ δ_L = F_c/k_c = (2/3) δ_c)
//   F > F_c:  F = (4/3) E* √R* (δ + δ_c/3)^{3/2}  (Hertz about the origin shifted by −δ_c/3)
//   δ(F) = F/k_c | δ_H(F) − δ_c/3;   dδ/dF = 1/k_c | (2/3) δ_H(F)/F
//   U(δ) = ½ k_c δ² | ½ F_c δ_L + (2/5) [F (δ + δ_c/3) − F_c δ_c]
//   dk_n/dδ = 0 | E* R*/a,  a = √(R* (δ + δ_c/3))
// Why C¹: the slope k_n sets the Mindlin spring (k_t = 8G*a, a = k_n/(2E*)) and the Tsuji
// damping; a jump in k_n at F_c would make both jump, and the linear response would see a
// contact stiffness that depends on which side of F_c its force lies by rounding. The linear
// stage is then the response of a contact already flattened to radius a_c (a flat punch of
// radius a, F = 2E* a δ, Johnson 1985 §3.8), which turns Hertzian once the Hertz patch
// outgrows the flat: the stiffness never drops below 2E*a_c and G_max of a packing grows more
// slowly with p′ than Hertz's p′^{1/3} while most contact forces are below F_c.
// Reference for the behaviour: normal load–deflection tests on single pairs of sand and rock
// grains by Cole and co-workers show a linear stage at small force followed by a Hertzian
// stage — Cole, D.M. & Peters, J.F. (2007) "A physically based approach to granular media
// mechanics", Granular Matter 9, 309–321; (2008) "Grain-scale mechanics of geologic materials
// and lunar simulants under normal loading", Granular Matter 10, 171–185; Cole, D.M.,
// Mathisen, L.U., Hopkins, M.A. & Knapp, B.R. (2010) Granular Matter 12, 69–86 (gneiss). The
// C¹ join above is GrainCal's construction (one parameter, F_c), not a formula of those papers.
#include <array>
#include <cmath>
#include <string_view>

#include "lib/laws/hertz.hpp"
#include "lib/laws/normal_law.hpp"

namespace graincal::laws {

struct LinearHertzLaw {
  static constexpr std::string_view name = "linear_hertz";
  static constexpr std::string_view formula = "F = k_c delta below F_c, Hertz above (C1 join, k_c = 2 E* a(F_c))";
  static constexpr std::array<ParameterSpec, 1> parameters{{{
      .name = "linear_limit_force_N",
      .unit = "N",
      .lower = 1e-6,
      .upper = 50.0,
      .scale = 0.1,
      .meaning = "force F_c up to which the contact is linear, Hertzian above (Cole & Peters 2008)",
      .default_value = 0.1,
  }}};
  static constexpr std::array<EngineExpression, 3> engines{{
      {"lammps", false,
       "pair_style granular has no piecewise normal model (hooke or hertz, not one then the other) -> nearest "
       "written: smooth Hertz with the same E"},
      {"liggghts", false, "gran model hertz has no linear stage -> nearest written: smooth Hertz with the same E"},
      {"yade", false, "MindlinPhys has no linear stage -> nearest written: smooth Hertz with the same E"},
  }};
  static constexpr bool vectorizable = false;  // a branch per pair and a cbrt for δ_c
  double linear_limit_force_N = 0.1;
  static LinearHertzLaw from(const double* p) { return {p[0]}; }

  template <class T>
  static T displacement_at_force(const T& F, const T& E_star, const T& R_star, const T* p) {
    if (!(F > T(0))) return T(0);
    const T dc = hertz_overlap_at_force(p[0], E_star, R_star);
    if (!(F > p[0])) return T(2.0 / 3.0) * dc * F / p[0];
    return hertz_overlap_at_force(F, E_star, R_star) - dc / T(3);
  }
  template <class T>
  static T compliance_at_force(const T& F, const T& E_star, const T& R_star, const T* p) {
    if (!(F > p[0])) return T(2.0 / 3.0) * hertz_overlap_at_force(p[0], E_star, R_star) / p[0];
    return T(2.0 / 3.0) * hertz_overlap_at_force(F, E_star, R_star) / F;
  }
  template <class T>
  static T stiffness_at_force(const T& F, const T& E_star, const T& R_star, const T* p) {
    if (!(F > T(0))) return T(0);
    return hertz_tangent_stiffness(hertz_overlap_at_force(F > p[0] ? F : p[0], E_star, R_star), E_star, R_star);
  }
  template <class T>
  static T force_at_displacement(const T& delta, const T& E_star, const T& R_star, const T* p) {
    if (!(delta > T(0))) return T(0);
    const T dc = hertz_overlap_at_force(p[0], E_star, R_star), dL = T(2.0 / 3.0) * dc;
    if (!(delta > dL)) return p[0] * delta / dL;
    return hertz_force(T(delta + dc / T(3)), E_star, R_star);
  }
  template <class T>
  static T energy_at_displacement(const T& delta, const T& E_star, const T& R_star, const T* p) {
    if (!(delta > T(0))) return T(0);
    const T dc = hertz_overlap_at_force(p[0], E_star, R_star), dL = T(2.0 / 3.0) * dc;
    const T F = force_at_displacement(delta, E_star, R_star, p);
    if (!(delta > dL)) return T(0.5) * F * delta;
    return T(0.5) * p[0] * dL + T(0.4) * (F * (delta + dc / T(3)) - p[0] * dc);
  }

  // The DEM policy.
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    if (!(delta > 0)) return r;
    const double dc = hertz_overlap_at_force(linear_limit_force_N, E_star, R_star), dL = (2.0 / 3.0) * dc;
    const double x = delta > dL ? delta + dc / 3.0 : dc;  // Hertz's overlap; the flat's a_c below F_c
    r.contact_radius_m = hertz_contact_radius(x, R_star);
    r.stiffness_N_per_m = 2.0 * E_star * r.contact_radius_m;
    r.force_N = delta > dL ? (2.0 / 3.0) * r.stiffness_N_per_m * x : r.stiffness_N_per_m * delta;
    return r;
  }
  double force(double delta, double E_star, double R_star) const {
    return force_at_displacement(delta, E_star, R_star, &linear_limit_force_N);
  }
  double elastic_energy(double delta, double E_star, double R_star) const {
    return energy_at_displacement(delta, E_star, R_star, &linear_limit_force_N);
  }
  double stiffness_slope(double delta, double E_star, double R_star) const {
    if (!(delta > 0)) return 0.0;
    const double dc = hertz_overlap_at_force(linear_limit_force_N, E_star, R_star);
    if (!(delta > (2.0 / 3.0) * dc)) return 0.0;
    return E_star * R_star / hertz_contact_radius(delta + dc / 3.0, R_star);
  }
};

}  // namespace graincal::laws
