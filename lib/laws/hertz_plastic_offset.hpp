#pragma once
// Hertz contact with an initial plastic offset (asperity layer that gives way first).
// Written in the displacement-at-force form, which is explicit:
//   δ(F) = δc + δ0 (1 − exp(−F/F_y)) + δ_H(F),    δ_H(F) = (3F / (4E*√R*))^{2/3}
// δc: contact point (where force leaves zero), δ0 = plastic_offset_m: full extent of the
// asperity layer, F_y = soft_start_force_N: force scale over which it gives way.
// For F ≫ F_y the curve is Hertzian about the shifted origin δc + δ0:
//   F = (4/3) E* √R* (δ − δc − δ0)^{3/2},  tangent stiffness dF/dδ = 2 E* a, a = √(R* δ_H).
// The explicit δ(F) form is also the one effects (machine compliance δ += F/k_m,
// drift δ += v t, force offset F → F − F_b) compose with additively.
// References: Hertz (1882); Johnson, K.L. (1985) Contact Mechanics eq. 4.22–4.23;
// the saturating asperity offset follows Greenwood & Tripp (1967) J. Appl. Mech. 34,
// 153–159 in spirit (rough-surface compliance vanishing once the Hertz load dominates).
#include <cmath>
#include <vector>

#include "lib/laws/hertz.hpp"
#include "lib/laws/parameter.hpp"

namespace graincal::laws {

// Displacement that carries force F (F ≤ 0: the contact point δc).
template <class T>
T hertz_plastic_offset_displacement(const T& F, const T& E_star, const T& R_star, const T& contact_disp,
                                    const T& plastic_offset, const T& soft_start_force) {
  using std::exp;
  if (!(F > T(0))) return contact_disp;
  return contact_disp + plastic_offset * (T(1) - exp(-F / soft_start_force)) +
         hertz_overlap_at_force(F, E_star, R_star);
}

// d δ / d F of the curve above (for weights and the stiffness plot): 1 / tangent stiffness.
template <class T>
T hertz_plastic_offset_compliance(const T& F, const T& E_star, const T& R_star, const T& plastic_offset,
                                  const T& soft_start_force) {
  using std::exp;
  const T Fp = F > T(1e-12) ? F : T(1e-12);
  const T hertz = T(2) / T(3) * hertz_overlap_at_force(Fp, E_star, R_star) / Fp;
  return plastic_offset / soft_start_force * exp(-Fp / soft_start_force) + hertz;
}

// Force at displacement δ (double only): inverts δ(F), which increases strictly with F,
// by bracketed bisection + Newton. For the DEM core and the virtual apparatus.
inline double hertz_plastic_offset_force(double delta, double E_star, double R_star, double contact_disp,
                                         double plastic_offset, double soft_start_force) {
  if (!(delta > contact_disp)) return 0.0;
  auto g = [&](double F) {
    return hertz_plastic_offset_displacement(F, E_star, R_star, contact_disp, plastic_offset, soft_start_force) -
           delta;
  };
  double lo = 0.0;
  double hi = hertz_force(delta - contact_disp, E_star, R_star) + 1e-9;  // δ(hi) ≥ δ: offset only adds
  for (int i = 0; i < 200 && g(hi) < 0; ++i) hi *= 2;
  double F = 0.5 * (lo + hi);
  for (int i = 0; i < 100; ++i) {
    const double r = g(F);
    if (r > 0) hi = F; else lo = F;
    const double step = r / hertz_plastic_offset_compliance(F, E_star, R_star, plastic_offset, soft_start_force);
    double next = F - step;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - F) <= 1e-15 * (1.0 + std::abs(F))) return next;
    F = next;
  }
  return F;
}

// The parameters the fit estimates, with bounds and meaning (geometry E*, R* come from
// the log through lib/laws/contact_geometry.hpp).
inline const std::vector<ParameterDescriptor>& hertz_plastic_offset_parameters() {
  static const std::vector<ParameterDescriptor> d = {
      {"E_Pa", "Pa", 1e8, 2e12, 1e9, "Young's modulus of both grains (Hertz 1882; E* via Johnson 1985 §4.2)"},
      {"plastic_offset_m", "m", 0.0, 50e-6, 1e-6, "full extent of the initial plastic (asperity) offset"},
      {"contact_disp_m", "m", -3e-3, 3e-3, 1e-6, "normal displacement where force leaves zero (contact point)"},
      {"soft_start_force_N", "N", 1e-4, 50.0, 1.0, "force scale over which the asperity layer gives way"},
  };
  return d;
}

}  // namespace graincal::laws

#include "lib/laws/contact_law.hpp"

namespace graincal::laws {

// Registry object. x in force()/tangent_stiffness() is measured from the contact point δc
// (contact_disp_m is a property of the log, not of the material: it is accepted and kept).
class HertzPlasticOffsetLaw final : public ContactLaw {
 public:
  HertzPlasticOffsetLaw(const ParameterValues& values, const LawContext& context) : context_(context) {
    ParameterValues v = values;
    v.try_emplace("contact_disp_m", 0.0);
    v.try_emplace("soft_start_force_N", 0.3);
    validate_parameters(name(), parameters(), v);
    values_ = v;
  }
  const char* name() const override { return "hertz_plastic_offset"; }
  LawKind kind() const override { return LawKind::normal; }
  const std::vector<ParameterDescriptor>& parameters() const override { return hertz_plastic_offset_parameters(); }
  ParameterValues values() const override { return values_; }
  double E_star() const { return effective_modulus(values_.at("E_Pa"), context_.geometry.nu); }
  double force(double x) const override {
    return hertz_plastic_offset_force(x, E_star(), context_.geometry.R_star(), 0.0, values_.at("plastic_offset_m"),
                                      values_.at("soft_start_force_N"));
  }
  double tangent_stiffness(double x) const override {
    const double F = force(x);
    if (!(F > 0)) return 0.0;
    return 1.0 / hertz_plastic_offset_compliance(F, E_star(), context_.geometry.R_star(),
                                                 values_.at("plastic_offset_m"), values_.at("soft_start_force_N"));
  }

 private:
  LawContext context_;
  ParameterValues values_;
};

}  // namespace graincal::laws
