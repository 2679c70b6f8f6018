#pragma once
// Which normal contact law the engine evaluates (a run-time choice, turned into a compile-time
// policy at the top of the force loop: dem_core/contact/normal_law_policy.hpp). One law for
// every pair of the System (the roughness belongs to the grain surfaces of one sample).
//   hertz        F = (4/3)E*√R* δ^{3/2}                                (lib/laws/hertz.hpp)
//   rough_hertz  δ = δ_r (1 − e^{−F/F_r}) + δ_H(F)                     (lib/laws/rough_hertz.hpp)
//                δ_r = roughness_m, F_r = roughness_force_N
#include <cmath>
#include <stdexcept>
#include <string>

namespace graincal::dem {

struct NormalLawSettings {
  enum class Kind { hertz, rough_hertz };
  Kind kind = Kind::hertz;
  double roughness_m = 0.0;         // δ_r, m (rough_hertz; 0 is smooth Hertz)
  double roughness_force_N = 0.25;  // F_r, N (rough_hertz)
};

inline const char* to_string(NormalLawSettings::Kind k) {
  return k == NormalLawSettings::Kind::rough_hertz ? "rough_hertz" : "hertz";
}

// "hertz" | "rough_hertz"; anything else throws, naming what is accepted.
inline NormalLawSettings::Kind normal_law_kind(const std::string& name) {
  if (name == "hertz") return NormalLawSettings::Kind::hertz;
  if (name == "rough_hertz") return NormalLawSettings::Kind::rough_hertz;
  throw std::invalid_argument("normal law '" + name + "' is not known (hertz | rough_hertz)");
}

inline void validate(const NormalLawSettings& s) {
  if (s.kind != NormalLawSettings::Kind::rough_hertz) return;
  if (!(s.roughness_m >= 0 && std::isfinite(s.roughness_m)))
    throw std::invalid_argument("EngineSettings.normal_law: rough_hertz roughness_m must be >= 0 and finite, got " +
                                std::to_string(s.roughness_m));
  if (!(s.roughness_force_N > 0 && std::isfinite(s.roughness_force_N)))
    throw std::invalid_argument("EngineSettings.normal_law: rough_hertz roughness_force_N must be > 0 and finite, got " +
                                std::to_string(s.roughness_force_N));
}

}  // namespace graincal::dem
