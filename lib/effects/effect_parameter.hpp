#pragma once
// An effect's own parameters: fit bounds (what the solver may explore) and the plausible
// magnitude a real bench could have (what diagnosis may accept as a finding). A value
// outside [plausible_low, plausible_high] is "implausible"; a value on a fit bound is
// "not a finding" (lib/diagnosis/diagnosis.hpp).
#include <string>
#include <vector>

namespace graincal::effects {

struct EffectParameter {
  std::string name, unit;
  double initial = 0, lower = 0, upper = 0, scale = 1;
  double plausible_low = 0, plausible_high = 0;
  std::string why;  // where the plausible range comes from
};

}  // namespace graincal::effects
