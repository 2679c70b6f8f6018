#include "lib/laws/registry.hpp"

#include <stdexcept>
#include <string>

#include "lib/laws/hertz_plastic_offset.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"
#include "lib/laws/normal_law_registry.hpp"

namespace graincal::laws {

namespace {

// The run-time face of a normal-law row: E_Pa plus the row's own parameters, all required
// (as in the parameter file), its force and tangent stiffness from the row's kernels.
template <class Row>
class NormalRowLaw final : public ContactLaw {
 public:
  NormalRowLaw(const ParameterValues& values, const LawContext& context) : context_(context) {
    specs_.push_back(kYoungModulus);
    for (const auto& s : Row::parameters) specs_.push_back(s);
    validate_parameters(Row::name, specs_, values);
    const ParameterValues& v = values_ = values;
    E_star_ = effective_modulus(v.at("E_Pa"), context_.geometry.nu);
    for (std::size_t k = 0; k < Row::parameters.size(); ++k) p_[k] = v.at(std::string(Row::parameters[k].name));
  }
  const char* name() const override { return Row::name.data(); }
  LawKind kind() const override { return LawKind::normal; }
  const std::vector<ParameterDescriptor>& parameters() const override { return specs_; }
  ParameterValues values() const override { return values_; }
  double force(double x) const override {
    return Row::force_at_displacement(x, E_star_, context_.geometry.R_star(), p_.data());
  }
  double tangent_stiffness(double x) const override {
    return Row::from(p_.data())(x, E_star_, context_.geometry.R_star()).stiffness_N_per_m;
  }

 private:
  LawContext context_;
  std::vector<ParameterDescriptor> specs_;
  ParameterValues values_;
  NormalLawParameters p_{};
  double E_star_ = 0;
};

template <class Law>
std::unique_ptr<ContactLaw> make(const ParameterValues& values, const LawContext& context) {
  return std::make_unique<Law>(values, context);
}

template <class... Rows>
void add_normal_rows(std::vector<LawEntry>& table, NormalLawList<Rows...>) {
  (table.push_back({Rows::name.data(), make<NormalRowLaw<Rows>>, LawKind::normal}), ...);
}

std::vector<LawEntry> build_table() {
  std::vector<LawEntry> table;
  add_normal_rows(table, NormalLawRows{});
  table.push_back({"hertz_plastic_offset", make<HertzPlasticOffsetLaw>, LawKind::normal});
  table.push_back({"mindlin_deresiewicz", make<MindlinDeresiewiczLaw>, LawKind::tangential});
  return table;
}

}  // namespace

const std::vector<LawEntry>& law_registry() {
  static const std::vector<LawEntry> table = build_table();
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
