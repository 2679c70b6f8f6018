#include "lib/laws/registry.hpp"

#include <stdexcept>
#include <string>

#include "lib/laws/hertz_law.hpp"
#include "lib/laws/hertz_plastic_offset.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"
#include "lib/laws/rough_hertz.hpp"

namespace graincal::laws {

namespace {
template <class Law>
std::unique_ptr<ContactLaw> make(const ParameterValues& values, const LawContext& context) {
  return std::make_unique<Law>(values, context);
}
}  // namespace

const std::vector<LawEntry>& law_registry() {
  static const std::vector<LawEntry> table = {
      {"hertz", make<HertzLaw>, LawKind::normal},
      {"hertz_plastic_offset", make<HertzPlasticOffsetLaw>, LawKind::normal},
      {"mindlin_deresiewicz", make<MindlinDeresiewiczLaw>, LawKind::tangential},
      {"rough_hertz", make<RoughHertzLaw>, LawKind::normal},
  };
  return table;
}

const LawEntry& find_law(std::string_view name) {
  for (const auto& entry : law_registry())
    if (name == entry.name) return entry;
  std::string known;
  for (const auto& entry : law_registry()) known += std::string(known.empty() ? "" : ", ") + entry.name;
  throw std::invalid_argument("unknown contact law '" + std::string(name) + "'; known laws: " + known);
}

std::unique_ptr<ContactLaw> make_law(std::string_view name, const ParameterValues& values,
                                     const LawContext& context) {
  return find_law(name).factory(values, context);
}

}  // namespace graincal::laws
