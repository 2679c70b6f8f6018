#pragma once
// The smooth Hertz normal law as a registry row (lib/laws/normal_law.hpp says what a row is).
//   F = (4/3) E* √R* δ^{3/2},  k_n = 2E*a, a = √(R*δ),  U = (2/5) F δ,  dk_n/dδ = E*R*/a
// Kernels and reference: lib/laws/hertz.hpp (Hertz 1882; Johnson 1985 eq. 4.22–4.23).
// No parameter of its own beside E.
#include <array>
#include <string_view>

#include "lib/laws/hertz.hpp"
#include "lib/laws/normal_law.hpp"

namespace graincal::laws {

struct HertzNormalLaw {
  static constexpr std::string_view name = "hertz";
  static constexpr std::string_view formula = "F = (4/3) E* sqrt(R*) delta^(3/2)";
  static constexpr std::array<ParameterSpec, 0> parameters{};
  static constexpr std::array<EngineExpression, 3> engines{{
      {"lammps", true, "pair_style granular, hertz/material E e nu (E_eff = our E*)"},
      {"liggghts", true, "pair_style gran model hertz (Y* = our E*)"},
      {"yade", true, "Ip2_FrictMat_FrictMat_MindlinPhys + Law2_ScGeom_MindlinPhys_Mindlin (Hertz normal)"},
  }};
  static constexpr bool vectorizable = true;  // closed form, no loop: the force loop runs SIMD
  static HertzNormalLaw from(const double*) { return {}; }

  template <class T>
  static T displacement_at_force(const T& F, const T& E_star, const T& R_star, const T* = nullptr) {
    return hertz_overlap_at_force(F, E_star, R_star);
  }
  // dδ/dF = (2/3) δ/F; F floored at 1e-12 N (δ ∝ F^{2/3}: the compliance diverges at 0)
  template <class T>
  static T compliance_at_force(const T& F, const T& E_star, const T& R_star, const T* = nullptr) {
    const T Fp = F > T(1e-12) ? F : T(1e-12);
    return T(2) / T(3) * hertz_overlap_at_force(Fp, E_star, R_star) / Fp;
  }
  // k_n = 2E*a at the overlap that carries F
  template <class T>
  static T stiffness_at_force(const T& F, const T& E_star, const T& R_star, const T* = nullptr) {
    return hertz_tangent_stiffness(hertz_overlap_at_force(F, E_star, R_star), E_star, R_star);
  }
  template <class T>
  static T force_at_displacement(const T& delta, const T& E_star, const T& R_star, const T* = nullptr) {
    return hertz_force(delta, E_star, R_star);
  }
  template <class T>
  static T energy_at_displacement(const T& delta, const T& E_star, const T& R_star, const T* = nullptr) {
    return delta > T(0) ? T(0.4) * hertz_force(delta, E_star, R_star) * delta : T(0);
  }

  // The DEM policy. Branch-free for δ > 0 (the hot loop only calls it for touching pairs);
  // δ ≤ 0 gives zeros.
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    r.contact_radius_m = hertz_contact_radius(delta, R_star);  // 0 for δ ≤ 0
    r.stiffness_N_per_m = 2.0 * E_star * r.contact_radius_m;
    // F = ∫k_n dδ = (2/3) k_n δ: one square root instead of hertz_force's three
    r.force_N = (2.0 / 3.0) * r.stiffness_N_per_m * delta;
    return r;
  }
  double force(double delta, double E_star, double R_star) const { return hertz_force(delta, E_star, R_star); }
  double elastic_energy(double delta, double E_star, double R_star) const {
    return energy_at_displacement(delta, E_star, R_star);
  }
  // dk_n/dδ = E* R*/a
  double stiffness_slope(double delta, double E_star, double R_star) const {
    const double a = hertz_contact_radius(delta, R_star);
    return a > 0 ? E_star * R_star / a : 0.0;
  }
};

}  // namespace graincal::laws
