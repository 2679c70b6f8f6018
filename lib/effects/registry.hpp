#pragma once
// The checked-in table of apparatus effects, LAMMPS-GRANULAR style: {name, factory, kind}.
// Adding an effect is one header (formula, why, parameters with fit bounds and plausible
// magnitudes, the layer template, its factory) and one row in registry.cpp.
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_parameter.hpp"

namespace graincal::effects {

enum class EffectKind { normal, tangential };
inline const char* to_string(EffectKind k) { return k == EffectKind::normal ? "normal" : "tangential"; }

// One effect laid over an inner stack: the new layer and its own parameters (appended
// after the inner ones). not_applicable non-empty: these data cannot identify it (why).
struct EffectInstance {
  std::shared_ptr<const Layer> layer;
  std::vector<EffectParameter> parameters;
  std::string not_applicable;
};

using EffectFactory = EffectInstance (*)(std::shared_ptr<const Layer> inner, const Data& data);

struct EffectEntry {
  const char* name;
  EffectFactory factory;
  EffectKind kind;
};

const std::vector<EffectEntry>& effect_registry();

// Throws std::invalid_argument listing the known effects when `name` is not one.
const EffectEntry& find_effect(std::string_view name);

}  // namespace graincal::effects
