#pragma once
// Hertz normal law as a registry object: F = (4/3) E* √R* δ^{3/2}, k = 2 E* a.
// Kernels and reference: lib/laws/hertz.hpp. One parameter, E_Pa (identical grains).
#include "lib/laws/contact_law.hpp"
#include "lib/laws/hertz.hpp"

namespace graincal::laws {

inline const std::vector<ParameterDescriptor>& hertz_parameters() {
  static const std::vector<ParameterDescriptor> d = {
      {"E_Pa", "Pa", 1e8, 2e12, 1e9, "Young's modulus of both grains (Hertz 1882; E* via Johnson 1985 §4.2)"},
  };
  return d;
}

class HertzLaw final : public ContactLaw {
 public:
  HertzLaw(const ParameterValues& values, const LawContext& context) : context_(context) {
    validate_parameters(name(), parameters(), values);
    E_ = values.at("E_Pa");
  }
  const char* name() const override { return "hertz"; }
  LawKind kind() const override { return LawKind::normal; }
  const std::vector<ParameterDescriptor>& parameters() const override { return hertz_parameters(); }
  ParameterValues values() const override { return {{"E_Pa", E_}}; }
  double E_star() const { return effective_modulus(E_, context_.geometry.nu); }
  double force(double delta) const override { return hertz_force(delta, E_star(), context_.geometry.R_star()); }
  double tangent_stiffness(double delta) const override {
    return hertz_tangent_stiffness(delta, E_star(), context_.geometry.R_star());
  }

 private:
  LawContext context_;
  double E_ = 0;
};

}  // namespace graincal::laws
