#include "data_formats/state/dem_material_toml.hpp"

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <toml++/toml.h>

namespace graincal::formats {
namespace {

std::string where(const std::string& src, const toml::source_region& r) {
  return src + ":" + std::to_string(r.begin.line) + ":" + std::to_string(r.begin.column);
}

struct Rule {
  const char* key;
  std::optional<double> DemMaterialParams::*field;
  double lo, hi;  // inclusive lower bound unless lo_open
  bool lo_open;
  const char* expect;
};

constexpr Rule kRules[] = {
    {"E_Pa", &DemMaterialParams::E_Pa, 0.0, 1e15, true, "a Young's modulus in Pa (> 0)"},
    {"poisson", &DemMaterialParams::poisson, -1.0, 0.5, true, "a Poisson's ratio in (-1, 0.5)"},
    {"density_kg_m3", &DemMaterialParams::density_kg_m3, 0.0, 1e6, true, "a density in kg/m³ (> 0)"},
    {"mu", &DemMaterialParams::mu, 0.0, 10.0, false, "a friction coefficient ≥ 0"},
    {"mu_prep", &DemMaterialParams::mu_prep, 0.0, 10.0, false, "a friction coefficient ≥ 0"},
};

}  // namespace

DemMaterialParams parse_dem_material_toml(const std::string& text, const std::string& src) {
  toml::table root;
  try {
    root = toml::parse(text, src);
  } catch (const toml::parse_error& e) {
    throw std::runtime_error(where(src, e.source()) + ": " + std::string(e.description()));
  }
  DemMaterialParams out;
  for (const char* table_name : {"", "material", "dem"}) {
    const toml::table* t = *table_name ? root[table_name].as_table() : &root;
    if (!t) continue;
    for (const Rule& rule : kRules) {
      const toml::node* node = t->get(rule.key);
      if (!node) continue;
      const auto v = node->value<double>();  // accepts integers too
      if (!v || node->is_boolean())
        throw std::runtime_error(where(src, node->source()) + ": '" + rule.key +
                                 "' must be a number, " + rule.expect);
      const bool ok = (rule.lo_open ? *v > rule.lo : *v >= rule.lo) && *v < rule.hi;
      if (!ok)
        throw std::runtime_error(where(src, node->source()) + ": '" + rule.key + "' = " +
                                 std::to_string(*v) + " is out of range, expected " + rule.expect);
      out.*(rule.field) = *v;
    }
  }
  return out;
}

DemMaterialParams read_dem_material_toml(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the parameter file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_dem_material_toml(ss.str(), path);
}

}  // namespace graincal::formats
