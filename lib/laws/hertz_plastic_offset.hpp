#pragma once
// Hertz contact with an initial plastic offset, the law the normal fit estimates: the
// asperity layer (lib/laws/asperity_layer.hpp) in series with Hertz, measured from the log's
// contact point δc. Written in the displacement-at-force form, which is explicit:
//   δ(F) = δc + δ_r (1 − exp(−F/F_r)) + δ_H(F),    δ_H(F) = (3F / (4E*√R*))^{2/3}
// δc = contact_disp_m: where force leaves zero; δ_r = roughness_m: the layer's full extent
// (in a test it does not come back on unloading: the "plastic offset"); F_r =
// roughness_force_N: the force scale over which it gives way. For F ≫ F_r the curve is
// Hertzian about the shifted origin δc + δ_r, tangent stiffness dF/dδ = 2 E* a.
// The explicit δ(F) form is also the one effects (machine compliance δ += F/k_m,
// drift δ += v t, force offset F → F − F_b) compose with additively.
// References: Hertz (1882); Johnson, K.L. (1985) Contact Mechanics eq. 4.22–4.23;
// Greenwood & Tripp (1967) J. Appl. Mech. 34, 153–159 (the saturating asperity offset).
#include <array>
#include <cmath>
#include <vector>

#include "lib/laws/asperity_layer.hpp"
#include "lib/laws/contact_law.hpp"
#include "lib/laws/material_parameters.hpp"
#include "lib/laws/rough_hertz.hpp"

namespace graincal::laws {

// Displacement that carries force F (F ≤ 0: the contact point δc).
template <class T>
T hertz_plastic_offset_displacement(const T& F, const T& E_star, const T& R_star, const T& contact_disp,
                                    const T& roughness, const T& roughness_force) {
  if (!(F > T(0))) return contact_disp;
  return contact_disp + asperity_layer_compression(F, roughness, roughness_force) +
         hertz_overlap_at_force(F, E_star, R_star);
}

// dδ/dF of the curve above (for weights and the stiffness plot): 1 / tangent stiffness.
template <class T>
T hertz_plastic_offset_compliance(const T& F, const T& E_star, const T& R_star, const T& roughness,
                                  const T& roughness_force) {
  return asperity_hertz_compliance(F, E_star, R_star, roughness, roughness_force);
}

// Force at displacement δ (the asperity-layer inversion about δc).
inline double hertz_plastic_offset_force(double delta, double E_star, double R_star, double contact_disp,
                                         double roughness, double roughness_force) {
  if (!(delta > contact_disp)) return 0.0;
  return asperity_hertz_solve(delta - contact_disp, E_star, R_star, roughness, roughness_force).force_N;
}

inline constexpr ParameterSpec kContactDisplacement{
    .name = "contact_disp_m",
    .unit = "m",
    .lower = -3e-3,
    .upper = 3e-3,
    .scale = 1e-6,
    .meaning = "normal displacement where force leaves zero (contact point)",
    .default_value = 0.0,
};

// The parameters the fit estimates, with bounds and meaning (geometry E*, R* come from the
// log through lib/laws/contact_geometry.hpp). Order: E, δ_r, δc, F_r (the fit indexes them).
inline const std::vector<ParameterDescriptor>& hertz_plastic_offset_parameters() {
  static const std::vector<ParameterDescriptor> d = {kYoungModulus, kRoughness, kContactDisplacement, kRoughnessForce};
  return d;
}

// Registry object. x in force()/tangent_stiffness() is measured from the contact point δc
// (contact_disp_m is a property of the log, not of the material: it is accepted and kept).
class HertzPlasticOffsetLaw final : public ContactLaw {
 public:
  HertzPlasticOffsetLaw(const ParameterValues& values, const LawContext& context) : context_(context) {
    ParameterValues v = values;  // E and the offset are required; the contact point and F_r have defaults
    v.try_emplace(std::string(kContactDisplacement.name), kContactDisplacement.default_value);
    v.try_emplace(std::string(kRoughnessForce.name), kRoughnessForce.default_value);
    validate_parameters(name(), parameters(), v);
    values_ = v;
  }
  const char* name() const override { return "hertz_plastic_offset"; }
  LawKind kind() const override { return LawKind::normal; }
  const std::vector<ParameterDescriptor>& parameters() const override { return hertz_plastic_offset_parameters(); }
  ParameterValues values() const override { return values_; }
  double E_star() const { return effective_modulus(values_.at("E_Pa"), context_.geometry.nu); }
  double force(double x) const override {
    return hertz_plastic_offset_force(x, E_star(), context_.geometry.R_star(), 0.0, values_.at("roughness_m"),
                                      values_.at("roughness_force_N"));
  }
  double tangent_stiffness(double x) const override {
    const double F = force(x);
    if (!(F > 0)) return 0.0;
    return 1.0 / hertz_plastic_offset_compliance(F, E_star(), context_.geometry.R_star(), values_.at("roughness_m"),
                                                 values_.at("roughness_force_N"));
  }

 private:
  LawContext context_;
  ParameterValues values_;
};

}  // namespace graincal::laws
