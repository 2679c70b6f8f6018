#pragma once
// The checked-in table of contact laws, LAMMPS-GRANULAR style: {name, factory, kind}.
// The normal laws come from their rows (lib/laws/normal_law_registry.hpp: adding a normal law
// is its header and one entry there); the fit's plastic-offset law and the tangential law are
// added in registry.cpp.
#include <memory>
#include <string_view>
#include <vector>

#include "lib/laws/contact_law.hpp"

namespace graincal::laws {

using LawFactory = std::unique_ptr<ContactLaw> (*)(const ParameterValues&, const LawContext&);

struct LawEntry {
  const char* name;
  LawFactory factory;
  LawKind kind;
};

const std::vector<LawEntry>& law_registry();

// Throws std::invalid_argument listing the known laws when `name` is not one.
const LawEntry& find_law(std::string_view name);

// find_law(name).factory(values, context): parameters validated by the law's constructor.
std::unique_ptr<ContactLaw> make_law(std::string_view name, const ParameterValues& values,
                                     const LawContext& context);

}  // namespace graincal::laws
