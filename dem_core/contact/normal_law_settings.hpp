#pragma once
// Which normal contact law the engine evaluates: a row of lib/laws/normal_law_registry.hpp
// and its parameters, one law for every pair of the System (the roughness belongs to the
// grain surfaces of one sample). Turned into a compile-time policy at the top of the force
// loop (dem_core/contact/normal_law_policy.hpp). Chosen by name:
//   NormalLawSettings s = normal_law_settings("rough_hertz", {{"roughness_m", 4.5e-7}});
// (parameters not named take the row's defaults; each is checked against its spec).
#include <cstddef>
#include <string>
#include <string_view>

#include "lib/laws/normal_law_registry.hpp"

namespace graincal::dem {

// A row of the normal-law registry, by index. `hertz` and `rough_hertz` name two rows for
// the code that picks them without a name; every other row is chosen by name
// (normal_law_kind).
struct NormalLawKind {
  std::size_t index = 0;
  static const NormalLawKind hertz, rough_hertz;
  friend bool operator==(NormalLawKind a, NormalLawKind b) { return a.index == b.index; }
};
inline constexpr NormalLawKind NormalLawKind::hertz{laws::normal_law_index_of<laws::HertzNormalLaw>()};
inline constexpr NormalLawKind NormalLawKind::rough_hertz{laws::normal_law_index_of<laws::RoughHertzLaw>()};

struct NormalLawSettings {
  using Kind = NormalLawKind;
  Kind kind = Kind::hertz;
  // The row's own parameters (beside E, which is per particle), in the order of its specs.
  laws::NormalLawParameters parameters{};
  // rough_hertz's two parameters under their own names, for the callers that set them so
  // (tools/commands/{dem,pipeline}.cpp, dem_core/prepare/sample_recipe.cpp): used when
  // `parameters` is left all zero (no rough_hertz parameter set is all zero: F_r > 0).
  // To go once those callers use normal_law_settings().
  double roughness_m = 0.0;
  double roughness_force_N = laws::kRoughnessForce.default_value;
};

inline const char* to_string(NormalLawSettings::Kind k) { return laws::normal_law_row(k.index).name.data(); }

// The row called `name`; anything else throws, naming what is accepted.
inline NormalLawSettings::Kind normal_law_kind(std::string_view name) { return {laws::normal_law_index(name)}; }

// The parameters the policy is built from (see NormalLawSettings::roughness_m).
inline laws::NormalLawParameters law_parameters(const NormalLawSettings& s) {
  if (s.kind == NormalLawKind::rough_hertz && s.parameters == laws::NormalLawParameters{})
    return {s.roughness_m, s.roughness_force_N, 0.0, 0.0};
  return s.parameters;
}

// The settings of the row `name` from named values (defaults for those not given); throws
// naming an unknown law, an unknown parameter or a value outside its spec.
inline NormalLawSettings normal_law_settings(std::string_view name, const laws::ParameterValues& values = {}) {
  NormalLawSettings s;
  s.kind = normal_law_kind(name);
  const laws::NormalLawRow& row = laws::normal_law_row(s.kind.index);
  s.parameters = row.defaults();
  for (const auto& [key, value] : values) {
    std::size_t k = 0;
    while (k < row.parameters.size() && row.parameters[k].name != key) ++k;
    if (k == row.parameters.size()) {
      std::string known;
      for (const auto& p : row.parameters) known += (known.empty() ? "" : ", ") + std::string(p.name);
      throw std::invalid_argument("normal law " + std::string(name) + ": unknown parameter '" + key + "'" +
                                  (known.empty() ? " (it has none beside E)" : " (expected: " + known + ")"));
    }
    s.parameters[k] = value;
  }
  laws::validate_normal_law_parameters(s.kind.index, s.parameters, "EngineSettings.normal_law");
  if (s.kind == NormalLawKind::rough_hertz) {
    s.roughness_m = s.parameters[0];
    s.roughness_force_N = s.parameters[1];
  }
  return s;
}

// The settings' parameters by name, in the row's spec order.
inline laws::ParameterValues normal_law_values(const NormalLawSettings& s) {
  const laws::NormalLawRow& row = laws::normal_law_row(s.kind.index);
  const laws::NormalLawParameters p = law_parameters(s);
  laws::ParameterValues v;
  for (std::size_t k = 0; k < row.parameters.size(); ++k) v[std::string(row.parameters[k].name)] = p[k];
  return v;
}

inline void validate(const NormalLawSettings& s) {
  laws::validate_normal_law_parameters(s.kind.index, law_parameters(s), "EngineSettings.normal_law");
}

}  // namespace graincal::dem
