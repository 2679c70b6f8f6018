// The table of apparatus effects. One row per effect; each header says what it models,
// its parameters with fit bounds and plausible magnitudes, and when it is not applicable.
#include "lib/effects/registry.hpp"

#include <stdexcept>
#include <string>

#include "lib/effects/asperity_layer.hpp"
#include "lib/effects/creep.hpp"
#include "lib/effects/displacement_drift.hpp"
#include "lib/effects/force_offset.hpp"
#include "lib/effects/normal_compliance.hpp"
#include "lib/effects/sled_friction.hpp"
#include "lib/effects/slip_hardening.hpp"
#include "lib/effects/tangential_compliance.hpp"

namespace graincal::effects {

const std::vector<EffectEntry>& effect_registry() {
  static const std::vector<EffectEntry> table = {
      {"normal_compliance", make_normal_compliance, EffectKind::normal},
      {"displacement_drift", make_displacement_drift, EffectKind::normal},
      {"force_offset", make_force_offset, EffectKind::normal},
      {"asperity_layer", make_asperity_layer, EffectKind::normal},
      {"creep", make_creep, EffectKind::normal},
      {"tangential_compliance", make_tangential_compliance, EffectKind::tangential},
      {"sled_friction", make_sled_friction, EffectKind::tangential},
      {"slip_hardening", make_slip_hardening, EffectKind::tangential},
  };
  return table;
}

const EffectEntry& find_effect(std::string_view name) {
  for (const auto& e : effect_registry())
    if (name == e.name) return e;
  std::string known;
  for (const auto& e : effect_registry()) known += std::string(known.empty() ? "" : ", ") + e.name;
  throw std::invalid_argument("unknown effect '" + std::string(name) + "'; known effects: " + known);
}

}  // namespace graincal::effects
