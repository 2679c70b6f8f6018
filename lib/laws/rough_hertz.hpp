#pragma once
// Rough-surface Hertz contact: an elastic asperity layer in series with the Hertz bulk.
//   δ(F)  = δ_r (1 − e^{−F/F_r}) + δ_H(F),        δ_H(F) = (3F / (4E*√R*))^{2/3}
//   1/k_n = dδ/dF = (δ_r/F_r) e^{−F/F_r} + (2/3) δ_H(F)/F
// δ_r = roughness_m: the compliance the asperities add in full (their height scale),
// F_r = roughness_force_N: the force over which the asperity layer is flattened.
// At F ≫ F_r the asperity term vanishes and k_n → 2E*a, a = √(R* δ_H): Hertz. At low force
// the contact is softer than Hertz, so a packing's G_max grows faster with p′ than Hertz's
// p′^{1/3}: the n ≈ 0.5 of sands (Yimsiri & Soga 2000; Otsubo et al. 2017).
// This is the normal test's asperity offset (lib/laws/hertz_plastic_offset.hpp: same curve,
// same kernels) taken as REVERSIBLE: the small-strain stiffness of a contact that carries F
// is the slope of that loading curve at F. Unlike the fit's plastic offset it has no contact
// point parameter: x is measured from first touch.
// References: Greenwood, J.A. & Tripp, J.H. (1967) J. Appl. Mech. 34, 153–159 (rough
// spheres: compliance of the asperity layer vanishing once the Hertz load dominates);
// Yimsiri, S. & Soga, K. (2000) Géotechnique 50(5), 559–571 (rough contacts → G ∝ p′^{1/2});
// Otsubo, M., O'Sullivan, C., Hanley, K.J. & Sim, W.W. (2017) Géotechnique 67(5), 452–466
// (surface roughness of LBS grains and the small-strain stiffness of packings).
#include <cmath>
#include <vector>

#include "lib/laws/contact_law.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/hertz_plastic_offset.hpp"
#include "lib/laws/parameter.hpp"

namespace graincal::laws {

// δ at force F (T templated: Ceres Jets in fits, double in the DEM core and tests).
template <class T>
T rough_hertz_displacement(const T& F, const T& E_star, const T& R_star, const T& roughness,
                           const T& roughness_force) {
  return hertz_plastic_offset_displacement(F, E_star, R_star, T(0), roughness, roughness_force);
}

// Tangent normal stiffness dF/dδ of a contact carrying F (N/m). F ≤ 0: 0.
template <class T>
T rough_hertz_stiffness_at_force(const T& F, const T& E_star, const T& R_star, const T& roughness,
                                 const T& roughness_force) {
  if (!(F > T(0))) return T(0);
  return T(1) / hertz_plastic_offset_compliance(F, E_star, R_star, roughness, roughness_force);
}

// Force at overlap δ (double; inverts δ(F), strictly increasing).
inline double rough_hertz_force(double delta, double E_star, double R_star, double roughness,
                                double roughness_force) {
  return hertz_plastic_offset_force(delta, E_star, R_star, 0.0, roughness, roughness_force);
}

// Smooth-Hertz tangent stiffness at force F: 2E*a with a = √(R* δ_H(F)).
template <class T>
T hertz_stiffness_at_force(const T& F, const T& E_star, const T& R_star) {
  return hertz_tangent_stiffness(hertz_overlap_at_force(F, E_star, R_star), E_star, R_star);
}

inline const std::vector<ParameterDescriptor>& rough_hertz_parameters() {
  static const std::vector<ParameterDescriptor> d = {
      {"E_Pa", "Pa", 1e8, 2e12, 1e9, "Young's modulus of both grains (Hertz 1882; E* via Johnson 1985 §4.2)"},
      {"roughness_m", "m", 0.0, 50e-6, 1e-6,
       "elastic compliance of the asperity layer in full, δ_r (Greenwood & Tripp 1967)"},
      {"roughness_force_N", "N", 1e-4, 50.0, 1.0, "force over which the asperity layer flattens, F_r"},
  };
  return d;
}

class RoughHertzLaw final : public ContactLaw {
 public:
  RoughHertzLaw(const ParameterValues& values, const LawContext& context) : context_(context) {
    validate_parameters(name(), parameters(), values);
    values_ = values;
  }
  const char* name() const override { return "rough_hertz"; }
  LawKind kind() const override { return LawKind::normal; }
  const std::vector<ParameterDescriptor>& parameters() const override { return rough_hertz_parameters(); }
  ParameterValues values() const override { return values_; }
  double E_star() const { return effective_modulus(values_.at("E_Pa"), context_.geometry.nu); }
  double force(double x) const override {
    return rough_hertz_force(x, E_star(), context_.geometry.R_star(), values_.at("roughness_m"),
                             values_.at("roughness_force_N"));
  }
  double tangent_stiffness(double x) const override {
    return stiffness_at_force(force(x));
  }
  double stiffness_at_force(double F) const {
    return rough_hertz_stiffness_at_force(F, E_star(), context_.geometry.R_star(), values_.at("roughness_m"),
                                          values_.at("roughness_force_N"));
  }

 private:
  LawContext context_;
  ParameterValues values_;
};

}  // namespace graincal::laws
