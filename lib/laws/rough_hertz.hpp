#pragma once
// Rough-surface Hertz contact as a registry row: an elastic asperity layer in series with
// the Hertz bulk, REVERSIBLE (the small-strain stiffness of a contact that carries F is the
// slope of the loading curve at F).
//   δ(F)  = δ_r (1 − e^{−F/F_r}) + δ_H(F),        δ_H(F) = (3F / (4E*√R*))^{2/3}
//   1/k_n = dδ/dF = (δ_r/F_r) e^{−F/F_r} + (2/3) δ_H(F)/F
// δ_r = roughness_m, F_r = roughness_force_N; the curve, its inversion and its energy are
// lib/laws/asperity_layer.hpp (the same curve as the fit's plastic offset, taken reversible).
// At F ≫ F_r the asperity term vanishes and k_n → 2E*a: Hertz. At low force the contact is
// softer than Hertz, so a packing's G_max grows faster with p′ than Hertz's p′^{1/3}: the
// n ≈ 0.5 of sands (Yimsiri & Soga 2000; Otsubo et al. 2017). x is measured from first touch.
// References: Greenwood, J.A. & Tripp, J.H. (1967) J. Appl. Mech. 34, 153–159;
// Yimsiri, S. & Soga, K. (2000) Géotechnique 50(5), 559–571 (rough contacts → G ∝ p′^{1/2});
// Otsubo, M., O'Sullivan, C., Hanley, K.J. & Sim, W.W. (2017) Géotechnique 67(5), 452–466
// (surface roughness of LBS grains and the small-strain stiffness of packings).
#include <array>
#include <string_view>

#include "lib/laws/asperity_layer.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/hertz_law.hpp"
#include "lib/laws/normal_law.hpp"

namespace graincal::laws {

// The asperity layer's two parameters, one name each wherever the curve is used (the fit's
// plastic offset, the DEM's roughness, the parameter file's [normal] and [roughness]).
inline constexpr ParameterSpec kRoughness{
    .name = "roughness_m",
    .unit = "m",
    .lower = 0.0,
    .upper = 50e-6,
    .scale = 1e-6,
    .meaning = "full extent of the asperity layer, delta_r (Greenwood & Tripp 1967); 0: smooth Hertz",
    .default_value = 0.0,
    .former_name = "plastic_offset_m",
};
inline constexpr ParameterSpec kRoughnessForce{
    .name = "roughness_force_N",
    .unit = "N",
    .lower = 1e-4,
    .upper = 50.0,
    .scale = 1.0,
    .meaning = "force over which the asperity layer gives way (flattens), F_r",
    .default_value = 0.25,
    .former_name = "soft_start_force_N",
};

struct RoughHertzLaw {
  static constexpr std::string_view name = "rough_hertz";
  static constexpr std::string_view formula = "delta = delta_r (1 - exp(-F/F_r)) + delta_Hertz(F)";
  static constexpr std::array<ParameterSpec, 2> parameters{kRoughness, kRoughnessForce};
  static constexpr std::array<EngineExpression, 3> engines{{
      {"lammps", false,
       "pair_style granular has no asperity layer in series with Hertz (its normal models are hooke, hertz, "
       "hertz/material, dmt, jkr, mdr) -> nearest written: smooth Hertz with the same E"},
      {"liggghts", false,
       "gran model hertz has no asperity layer in series -> nearest written: smooth Hertz with the same E"},
      {"yade", false, "MindlinPhys has no asperity layer in series -> nearest written: smooth Hertz with the same E"},
  }};
  static constexpr bool vectorizable = false;  // F(δ) is an iterative inversion
  double roughness_m = 0, roughness_force_N = 0.25;
  static RoughHertzLaw from(const double* p) { return {p[0], p[1]}; }

  template <class T>
  static T displacement_at_force(const T& F, const T& E_star, const T& R_star, const T* p) {
    return asperity_hertz_displacement(F, E_star, R_star, p[0], p[1]);
  }
  template <class T>
  static T compliance_at_force(const T& F, const T& E_star, const T& R_star, const T* p) {
    return asperity_hertz_compliance(F, E_star, R_star, p[0], p[1]);
  }
  template <class T>
  static T stiffness_at_force(const T& F, const T& E_star, const T& R_star, const T* p) {
    if (!(F > T(0))) return T(0);
    return T(1) / asperity_hertz_compliance(F, E_star, R_star, p[0], p[1]);
  }
  template <class T>
  static T force_at_displacement(const T& delta, const T& E_star, const T& R_star, const T* p) {
    return asperity_hertz_solve(delta, E_star, R_star, p[0], p[1]).force_N;
  }
  template <class T>
  static T energy_at_displacement(const T& delta, const T& E_star, const T& R_star, const T* p) {
    return asperity_hertz_energy(delta, force_at_displacement(delta, E_star, R_star, p), E_star, R_star, p[0], p[1]);
  }

  // The DEM policy: one inversion per pair per step gives F and k_n together.
  NormalResponse operator()(double delta, double E_star, double R_star) const {
    NormalResponse r;
    const auto root = asperity_hertz_solve(delta, E_star, R_star, roughness_m, roughness_force_N);
    if (!(root.force_N > 0)) return r;
    r.force_N = root.force_N;
    r.stiffness_N_per_m = 1.0 / root.compliance_m_per_N;
    r.contact_radius_m = r.stiffness_N_per_m / (2.0 * E_star);
    return r;
  }
  double force(double delta, double E_star, double R_star) const {
    return asperity_hertz_solve(delta, E_star, R_star, roughness_m, roughness_force_N).force_N;
  }
  double elastic_energy(double delta, double E_star, double R_star) const {
    if (!(delta > 0)) return 0.0;
    return asperity_hertz_energy(delta, force(delta, E_star, R_star), E_star, R_star, roughness_m, roughness_force_N);
  }
  double stiffness_slope(double delta, double E_star, double R_star) const {
    if (!(delta > 0)) return 0.0;
    return asperity_hertz_stiffness_slope(force(delta, E_star, R_star), E_star, R_star, roughness_m, roughness_force_N);
  }
};

// ---- named entry points kept for the pipeline and its tests (same kernels) -------------
template <class T>
T rough_hertz_displacement(const T& F, const T& E_star, const T& R_star, const T& roughness, const T& roughness_force) {
  return asperity_hertz_displacement(F, E_star, R_star, roughness, roughness_force);
}
// Tangent normal stiffness dF/dδ of a contact carrying F (N/m). F ≤ 0: 0.
template <class T>
T rough_hertz_stiffness_at_force(const T& F, const T& E_star, const T& R_star, const T& roughness,
                                 const T& roughness_force) {
  const T p[2] = {roughness, roughness_force};
  return RoughHertzLaw::stiffness_at_force(F, E_star, R_star, p);
}
inline double rough_hertz_force(double delta, double E_star, double R_star, double roughness, double roughness_force) {
  return asperity_hertz_solve(delta, E_star, R_star, roughness, roughness_force).force_N;
}
// Smooth-Hertz tangent stiffness at force F: 2E*a with a = √(R* δ_H(F)).
template <class T>
T hertz_stiffness_at_force(const T& F, const T& E_star, const T& R_star) {
  return HertzNormalLaw::stiffness_at_force(F, E_star, R_star);
}

}  // namespace graincal::laws
