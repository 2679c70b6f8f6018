#include "data_formats/params/dem_params.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <toml++/toml.h>

#include "lib/laws/material_parameters.hpp"
#include "lib/laws/normal_law_registry.hpp"

namespace graincal::formats {

DemParamsError::DemParamsError(const std::string& file, int line, int column, const std::string& key,
                               const std::string& what)
    : std::runtime_error(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " +
                         (key.empty() ? std::string() : "'" + key + "': ") + what),
      file_(file),
      key_(key),
      line_(line),
      column_(column) {}

const char* to_string(ModulusDistribution::Kind kind) {
  switch (kind) {
    case ModulusDistribution::Kind::fixed: return "fixed";
    case ModulusDistribution::Kind::normal: return "normal";
    case ModulusDistribution::Kind::lognormal: return "lognormal";
  }
  return "?";
}

laws::ParameterValues normal_law_values(const NormalLawParams& normal) {
  const laws::NormalLawRow& row = laws::normal_law_row(laws::normal_law_index(normal.law));
  laws::ParameterValues v;
  for (const auto& spec : row.parameters) {
    const std::string name(spec.name);
    const auto it = normal.parameters.find(name);
    v[name] = it != normal.parameters.end() ? it->second : spec.default_value;
  }
  // the rough_hertz spellings, for callers that set those (see NormalLawParams)
  if (normal.law == laws::RoughHertzLaw::name && normal.parameters.empty()) {
    v[std::string(laws::kRoughness.name)] = normal.roughness_m;
    v[std::string(laws::kRoughnessForce.name)] = normal.roughness_force_N;
  }
  return v;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The physical range of each number, as a ParameterSpec (lib/laws/parameter.hpp): the
// grain's E and ν and the normal laws' parameters are the laws' own specs; the rest are the
// file's. `meaning` is what a value is expected to be, for the message.
using laws::ParameterSpec;
constexpr ParameterSpec kModulus = laws::kYoungModulus;
constexpr ParameterSpec kModulusStd{.unit = "Pa", .lower = 0, .upper = 1e13, .meaning = "a standard deviation in Pa, >= 0",
                                    .upper_open = true};
constexpr ParameterSpec kModulusBound{.unit = "Pa", .lower = 0, .upper = kInf, .meaning = "a truncation bound in Pa, >= 0"};
constexpr ParameterSpec kPoisson = laws::kPoissonRatio;
constexpr ParameterSpec kDensity{.unit = "kg/m^3", .lower = 0, .upper = 1e5, .meaning = "a density in kg/m^3, > 0",
                                 .lower_open = true, .upper_open = true};
constexpr ParameterSpec kFriction{.unit = "1", .lower = 0, .upper = 100, .meaning = "a friction coefficient >= 0",
                                  .upper_open = true};
constexpr ParameterSpec kRatio{.unit = "1", .lower = 0, .upper = 1e3, .meaning = "a stiffness ratio > 0",
                               .lower_open = true, .upper_open = true};
constexpr ParameterSpec kRestitution{.unit = "1", .lower = 0, .upper = 1, .meaning = "a restitution coefficient in (0, 1]",
                                     .lower_open = true};
constexpr ParameterSpec kLocalDamping{.unit = "1", .lower = 0, .upper = 1,
                                      .meaning = "a local damping coefficient in [0, 1)", .upper_open = true};
constexpr ParameterSpec kNonNegative{.unit = "1", .lower = 0, .upper = kInf, .meaning = "a number >= 0", .upper_open = true};
constexpr ParameterSpec kAny{.unit = "1", .lower = -kInf, .upper = kInf, .meaning = "a finite number",
                             .lower_open = true, .upper_open = true};

// What to say a value is expected to be: "Young's modulus ... in [1e+08, 2e+12] Pa".
std::string expected(const ParameterSpec& s) {
  const bool infinite = std::isinf(s.lower) || std::isinf(s.upper);
  return std::string(s.meaning) + (infinite ? std::string() : " in " + s.range_text());
}
bool admits(const ParameterSpec& s, double v) {
  if (v == kInf && s.upper == kInf && !s.upper_open) return true;
  return s.admits(v);
}

// One table's keys: name (with unit), and for keys with a unit, the unit-less stem so that
// `E` or `E_GPa` get "missing/wrong unit" instead of a bare "unknown key".
struct KeySpec {
  const char* name;
  const char* stem;  // nullptr: dimensionless
  const char* unit;
};

std::string g17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s(buf);
  // TOML needs a '.' or exponent for a float; keep integers-looking doubles floats.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string quoted(const std::string& s);

// A bare TOML key when it is one, else a quoted one.
std::string toml_key(const std::string& k) {
  bool bare = !k.empty();
  for (char c : k) bare = bare && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-');
  return bare ? k : quoted(k);
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out + "\"";
}

class Reader {
 public:
  explicit Reader(std::string source) : src_(std::move(source)) {}

  [[noreturn]] void fail(const toml::node* node, const std::string& key, const std::string& what) const {
    const auto& r = node ? node->source() : toml::source_region{};
    throw DemParamsError(src_, static_cast<int>(r.begin.line), static_cast<int>(r.begin.column), key, what);
  }

  // Every key of `table` must be in `specs`; says which unit a key lacks or has wrong.
  void check_keys(const toml::table& table, const std::string& prefix, const std::vector<KeySpec>& specs) const {
    for (const auto& [k, node] : table) {
      const std::string key(k.str());
      bool known = false;
      for (const auto& s : specs) known = known || key == s.name;
      if (known) continue;
      const std::string dotted = prefix.empty() ? key : prefix + "." + key;
      for (const auto& s : specs) {
        if (!s.stem) continue;
        if (key == s.stem)
          fail(&node, dotted, std::string("has no unit: write '") + s.name + "' (value in " + s.unit +
                                  "; units are part of the key names, SI only)");
        if (key.rfind(std::string(s.stem) + "_", 0) == 0)
          fail(&node, dotted, std::string("unit not accepted: write '") + s.name + "' with the value in " +
                                  s.unit + " (SI units only)");
      }
      std::string allowed;
      for (const auto& s : specs) allowed += (allowed.empty() ? "" : ", ") + std::string(s.name);
      fail(&node, dotted, "unknown key (expected one of: " + allowed + ")");
    }
  }

  const toml::table* table(const toml::table& parent, const char* name, const std::string& prefix,
                           bool required, const toml::node* parent_node) const {
    const toml::node* node = parent.get(name);
    const std::string dotted = prefix.empty() ? name : prefix + "." + name;
    if (!node) {
      if (required) fail(parent_node, dotted, "missing table [" + dotted + "]");
      return nullptr;
    }
    if (!node->is_table()) fail(node, dotted, "must be a table [" + dotted + "]");
    return node->as_table();
  }

  std::optional<double> number(const toml::table& t, const char* key, const std::string& prefix,
                               const ParameterSpec& range, bool required) const {
    const toml::node* node = t.get(key);
    const std::string dotted = prefix.empty() ? key : prefix + "." + key;
    if (!node) {
      if (required) fail(&t, dotted, "missing, expected " + expected(range));
      return std::nullopt;
    }
    if (!(node->is_integer() || node->is_floating_point()))
      fail(node, dotted, "must be a number, " + expected(range));
    const double v = node->value<double>().value();
    if (!std::isfinite(v) && !admits(range, v)) fail(node, dotted, "must be finite, expected " + expected(range));
    if (!admits(range, v)) fail(node, dotted, "= " + g17(v) + " is outside its physical range, expected " + expected(range));
    return v;
  }

  std::optional<std::string> string(const toml::table& t, const char* key, const std::string& prefix,
                                    const std::vector<std::string>& allowed, bool required) const {
    const toml::node* node = t.get(key);
    const std::string dotted = prefix.empty() ? key : prefix + "." + key;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + quoted(a);
    if (!node) {
      if (required) fail(&t, dotted, "missing" + (list.empty() ? std::string() : ", expected one of " + list));
      return std::nullopt;
    }
    if (!node->is_string()) fail(node, dotted, "must be a string" + (list.empty() ? std::string() : " (one of " + list + ")"));
    std::string v = node->value<std::string>().value();
    if (!allowed.empty()) {
      bool ok = false;
      for (const auto& a : allowed) ok = ok || v == a;
      if (!ok) fail(node, dotted, quoted(v) + " is not known, expected one of " + list);
    }
    return v;
  }

  std::optional<std::array<double, 2>> pair(const toml::table& t, const char* key, const std::string& prefix) const {
    const toml::node* node = t.get(key);
    if (!node) return std::nullopt;
    const std::string dotted = prefix + "." + key;
    const toml::array* a = node->as_array();
    if (!a || a->size() != 2 || !((*a)[0].is_number()) || !((*a)[1].is_number()))
      fail(node, dotted, "must be an array of two numbers [low, high]");
    std::array<double, 2> out{(*a)[0].value<double>().value(), (*a)[1].value<double>().value()};
    if (!(out[0] <= out[1])) fail(node, dotted, "low must not exceed high");
    return out;
  }

  const std::string& source() const { return src_; }

 private:
  std::string src_;
};

void read_material(const Reader& rd, const toml::table& root, DemParams& p) {
  const toml::table& m = *rd.table(root, "material", "", true, &root);
  rd.check_keys(m, "material", {{"E_Pa", "E", "Pa"}, {"poisson", nullptr, nullptr}, {"density_kg_m3", "density", "kg/m^3"}});
  p.poisson = *rd.number(m, "poisson", "material", kPoisson, true);
  p.density_kg_m3 = *rd.number(m, "density_kg_m3", "material", kDensity, true);
  const toml::node* e = m.get("E_Pa");
  if (!e) rd.fail(&m, "material.E_Pa", "missing, expected a Young's modulus in Pa or a distribution table");
  if (!e->is_table()) {
    p.E.kind = ModulusDistribution::Kind::fixed;
    p.E.mean_Pa = *rd.number(m, "E_Pa", "material", kModulus, true);
    return;
  }
  const toml::table& d = *e->as_table();
  const std::string pre = "material.E_Pa";
  rd.check_keys(d, pre, {{"distribution", nullptr, nullptr}, {"mean", nullptr, nullptr}, {"std", nullptr, nullptr},
                         {"min", nullptr, nullptr}, {"max", nullptr, nullptr}, {"seed", nullptr, nullptr}});
  const std::string kind = *rd.string(d, "distribution", pre, {"fixed", "normal", "lognormal"}, true);
  p.E.kind = kind == "fixed" ? ModulusDistribution::Kind::fixed
             : kind == "normal" ? ModulusDistribution::Kind::normal
                                : ModulusDistribution::Kind::lognormal;
  p.E.mean_Pa = *rd.number(d, "mean", pre, kModulus, true);
  p.E.std_Pa = rd.number(d, "std", pre, kModulusStd, p.E.kind != ModulusDistribution::Kind::fixed).value_or(0.0);
  p.E.min_Pa = rd.number(d, "min", pre, kModulusBound, false).value_or(0.0);
  p.E.max_Pa = rd.number(d, "max", pre, kModulusBound, false).value_or(kInf);
  if (const toml::node* s = d.get("seed")) {
    if (!s->is_integer() || s->value<std::int64_t>().value() < 0)
      rd.fail(s, pre + ".seed", "must be a non-negative integer");
    p.E.seed = static_cast<std::uint64_t>(s->value<std::int64_t>().value());
  }
  if (!(p.E.min_Pa < p.E.max_Pa)) rd.fail(d.get("min") ? d.get("min") : &d, pre + ".min", "must be below max");
  if (!(p.E.mean_Pa >= p.E.min_Pa && p.E.mean_Pa <= p.E.max_Pa))
    rd.fail(d.get("mean"), pre + ".mean", "lies outside the truncation [min, max]");
}

// A key under its former name: read as the new one, with a warning that names the new key.
const toml::node* key_or_former(const toml::table& t, const ParameterSpec& spec, const std::string& prefix,
                                const Reader& rd, DemParams& p) {
  const std::string name(spec.name), former(spec.former_name);
  const toml::node* node = t.get(name);
  const toml::node* old = former.empty() ? nullptr : t.get(former);
  if (old && node) rd.fail(old, prefix + "." + former, "is the former name of '" + name + "'; give only '" + name + "'");
  if (old) {
    const auto& r = old->source();
    p.warnings.push_back(rd.source() + ":" + std::to_string(r.begin.line) + ":" + std::to_string(r.begin.column) + ": '" +
                         prefix + "." + former + "' is the former name of '" + prefix + "." + name +
                         "': read as such; write '" + name + "' (graincal params writes it so)");
  }
  return old ? old : node;
}

// One number under its spec's name or former name (see key_or_former).
std::optional<double> spec_number(const toml::table& t, const ParameterSpec& spec, const std::string& prefix,
                                  bool required, const Reader& rd, DemParams& p) {
  const toml::node* node = key_or_former(t, spec, prefix, rd, p);
  if (!node) {
    if (required) rd.fail(&t, prefix + "." + std::string(spec.name), "missing, expected " + expected(spec));
    return std::nullopt;
  }
  const std::string key(spec.name);
  if (!(node->is_integer() || node->is_floating_point()))
    rd.fail(node, prefix + "." + key, "must be a number, " + expected(spec));
  const double v = node->value<double>().value();
  if (!admits(spec, v)) rd.fail(node, prefix + "." + key, "= " + g17(v) + " is outside its physical range, expected " + expected(spec));
  return v;
}

// [normal] law = a row of lib/laws/normal_law_registry.hpp, with that row's parameters under
// their spec names; a parameter of another row is refused, naming its law.
void read_normal(const Reader& rd, const toml::table& root, DemParams& p) {
  const toml::table* t = rd.table(root, "normal", "", false, &root);
  if (!t) return;
  std::vector<KeySpec> keys = {{"law", nullptr, nullptr}};
  std::vector<std::string> names;
  std::vector<std::string> stems;  // "roughness" of roughness_m: `roughness = ...` gets "has no unit"
  stems.reserve(2 * laws::kMaxNormalLawParameters * laws::normal_law_rows().size());
  for (const auto& row : laws::normal_law_rows()) {
    names.emplace_back(row.name);
    for (const auto& spec : row.parameters)
      for (const std::string_view k : {spec.name, spec.former_name}) {
        if (k.empty()) continue;
        stems.emplace_back(k.substr(0, k.rfind('_')));
        keys.push_back({k.data(), stems.back().c_str(), spec.unit.data()});
      }
  }
  rd.check_keys(*t, "normal", keys);
  p.normal.law = rd.string(*t, "law", "normal", names, false).value_or("hertz");
  const laws::NormalLawRow& chosen = laws::normal_law_row(laws::normal_law_index(p.normal.law));
  for (const auto& row : laws::normal_law_rows()) {
    if (row.name == chosen.name) continue;
    for (const auto& spec : row.parameters) {
      bool shared = false;
      for (const auto& own : chosen.parameters) shared = shared || own.name == spec.name;
      for (const std::string_view k : {spec.name, spec.former_name})
        if (const toml::node* n = k.empty() || shared ? nullptr : t->get(k))
          rd.fail(n, "normal." + std::string(k),
                  "is a " + std::string(row.name) + " parameter; set law = \"" + std::string(row.name) + "\" or remove it");
    }
  }
  for (const auto& spec : chosen.parameters)
    p.normal.parameters[std::string(spec.name)] = *spec_number(*t, spec, "normal", true, rd, p);
  if (p.normal.law == laws::RoughHertzLaw::name) {
    p.normal.roughness_m = p.normal.parameters.at(std::string(laws::kRoughness.name));
    p.normal.roughness_force_N = p.normal.parameters.at(std::string(laws::kRoughnessForce.name));
  }
}

// [roughness]: what the grain tests' diagnosis found (informational for the engine); the
// asperity layer's two parameters under the laws' names (lib/laws/rough_hertz.hpp).
void read_roughness(const Reader& rd, const toml::table& root, DemParams& p) {
  const toml::table* t = rd.table(root, "roughness", "", false, &root);
  if (!t) return;
  rd.check_keys(*t, "roughness", {{"model", nullptr, nullptr}, {"roughness_m", "roughness", "m"},
                                  {"roughness_force_N", "roughness_force", "N"},
                                  {"plastic_offset_m", "plastic_offset", "m"},
                                  {"soft_start_force_N", "soft_start_force", "N"}});
  RoughnessParams r;
  r.model = *rd.string(*t, "model", "roughness", {"asperity_layer"}, true);
  r.plastic_offset_m = *spec_number(*t, laws::kRoughness, "roughness", true, rd, p);
  r.soft_start_force_N = spec_number(*t, laws::kRoughnessForce, "roughness", false, rd, p);
  p.roughness = r;
}

void read_ranges(const Reader& rd, const toml::table& root, DemParams& p) {
  const toml::table* ranges = rd.table(root, "ranges", "", false, &root);
  if (!ranges) return;
  for (const auto& [k, node] : *ranges) {
    const std::string name(k.str());
    const std::string pre = "ranges." + name;
    if (!node.is_table()) rd.fail(&node, pre, "must be a table of statistics");
    const toml::table& t = *node.as_table();
    rd.check_keys(t, pre, {{"n", nullptr, nullptr}, {"mean", nullptr, nullptr}, {"std", nullptr, nullptr},
                           {"std_measurement", nullptr, nullptr}, {"min", nullptr, nullptr}, {"q1", nullptr, nullptr},
                           {"median", nullptr, nullptr}, {"q3", nullptr, nullptr}, {"max", nullptr, nullptr},
                           {"ci95", nullptr, nullptr}});
    RangeSummary r;
    r.n = static_cast<std::size_t>(*rd.number(t, "n", pre, kNonNegative, true));
    r.mean = *rd.number(t, "mean", pre, kAny, true);
    r.std = rd.number(t, "std", pre, kNonNegative, false).value_or(0.0);
    r.std_measurement = rd.number(t, "std_measurement", pre, kNonNegative, false).value_or(0.0);
    r.min = rd.number(t, "min", pre, kAny, false).value_or(r.mean);
    r.q1 = rd.number(t, "q1", pre, kAny, false).value_or(r.mean);
    r.median = rd.number(t, "median", pre, kAny, false).value_or(r.mean);
    r.q3 = rd.number(t, "q3", pre, kAny, false).value_or(r.mean);
    r.max = rd.number(t, "max", pre, kAny, false).value_or(r.mean);
    r.ci95 = rd.pair(t, "ci95", pre);
    p.ranges[name] = r;
  }
}

void read_provenance(const Reader& rd, const toml::table& root, DemParams& p) {
  const toml::table* t = rd.table(root, "provenance", "", false, &root);
  if (!t) return;
  rd.check_keys(*t, "provenance", {{"tool", nullptr, nullptr}, {"tool_version", nullptr, nullptr},
                                   {"command", nullptr, nullptr}, {"notes", nullptr, nullptr}, {"inputs", nullptr, nullptr}});
  p.provenance.tool = rd.string(*t, "tool", "provenance", {}, false).value_or("");
  p.provenance.tool_version = rd.string(*t, "tool_version", "provenance", {}, false).value_or("");
  p.provenance.command = rd.string(*t, "command", "provenance", {}, false).value_or("");
  if (const toml::node* n = t->get("notes")) {
    const toml::array* a = n->as_array();
    if (!a) rd.fail(n, "provenance.notes", "must be an array of strings");
    for (const auto& s : *a) {
      if (!s.is_string()) rd.fail(&s, "provenance.notes", "must be an array of strings");
      p.provenance.notes.push_back(s.value<std::string>().value());
    }
  }
  const toml::node* in = t->get("inputs");
  if (!in) return;
  const toml::array* arr = in->as_array();
  if (!arr) rd.fail(in, "provenance.inputs", "must be an array of tables [[provenance.inputs]]");
  for (const auto& item : *arr) {
    const std::string pre = "provenance.inputs";
    if (!item.is_table()) rd.fail(&item, pre, "must be an array of tables [[provenance.inputs]]");
    const toml::table& e = *item.as_table();
    rd.check_keys(e, pre, {{"file", nullptr, nullptr}, {"sha256", nullptr, nullptr}, {"kind", nullptr, nullptr},
                           {"test", nullptr, nullptr}, {"log_file", nullptr, nullptr}, {"log_sha256", nullptr, nullptr},
                           {"parameters", nullptr, nullptr}});
    ProvenanceInput input;
    input.file = *rd.string(e, "file", pre, {}, true);
    input.sha256 = rd.string(e, "sha256", pre, {}, false).value_or("");
    input.kind = rd.string(e, "kind", pre, {"fit", "diagnosis"}, false).value_or("fit");
    input.test = rd.string(e, "test", pre, {}, false).value_or("");
    input.log_file = rd.string(e, "log_file", pre, {}, false).value_or("");
    input.log_sha256 = rd.string(e, "log_sha256", pre, {}, false).value_or("");
    if (const toml::table* params = rd.table(e, "parameters", pre, false, &e)) {
      for (const auto& [k, node] : *params) {
        const std::string ppre = pre + ".parameters." + std::string(k.str());
        if (!node.is_table()) rd.fail(&node, ppre, "must be a table { value, stderr, ci95, unit }");
        const toml::table& v = *node.as_table();
        rd.check_keys(v, ppre, {{"value", nullptr, nullptr}, {"stderr", nullptr, nullptr},
                                {"ci95", nullptr, nullptr}, {"unit", nullptr, nullptr}});
        FitValue fv;
        fv.value = *rd.number(v, "value", ppre, kAny, true);
        fv.stderr_ = rd.number(v, "stderr", ppre, kNonNegative, false).value_or(0.0);
        fv.ci95 = rd.pair(v, "ci95", ppre).value_or(std::array<double, 2>{fv.value, fv.value});
        fv.unit = rd.string(v, "unit", ppre, {}, false).value_or("");
        input.parameters[std::string(k.str())] = fv;
      }
    }
    p.provenance.inputs.push_back(std::move(input));
  }
}

}  // namespace

DemParams parse_dem_params(std::string_view text, const std::string& src) {
  toml::table root;
  try {
    root = toml::parse(text, src);
  } catch (const toml::parse_error& e) {
    throw DemParamsError(src, static_cast<int>(e.source().begin.line), static_cast<int>(e.source().begin.column), "",
                         "TOML syntax: " + std::string(e.description()));
  }
  const Reader rd(src);
  rd.check_keys(root, "", {{"format", nullptr, nullptr}, {"version", nullptr, nullptr}, {"material", nullptr, nullptr},
                           {"friction", nullptr, nullptr}, {"tangential", nullptr, nullptr},
                           {"normal", nullptr, nullptr}, {"roughness", nullptr, nullptr},
                           {"damping", nullptr, nullptr},
                           {"ranges", nullptr, nullptr}, {"provenance", nullptr, nullptr}});
  rd.string(root, "format", "", {kDemParamsFormat}, true);
  const toml::node* version = root.get("version");
  if (!version) rd.fail(&root, "version", "missing, expected 1");
  if (!version->is_integer() || version->value<std::int64_t>().value() != kDemParamsVersion)
    rd.fail(version, "version", "this reader knows version 1 only");

  DemParams p;
  read_material(rd, root, p);

  const toml::table& f = *rd.table(root, "friction", "", true, &root);
  rd.check_keys(f, "friction", {{"mu", nullptr, nullptr}, {"mu_prep", nullptr, nullptr}});
  p.mu = *rd.number(f, "mu", "friction", kFriction, true);
  p.mu_prep = rd.number(f, "mu_prep", "friction", kFriction, false);

  if (const toml::table* t = rd.table(root, "tangential", "", false, &root)) {
    rd.check_keys(*t, "tangential", {{"law", nullptr, nullptr}, {"kt_ratio", nullptr, nullptr}});
    p.tangential.law = rd.string(*t, "law", "tangential", {"mindlin"}, false).value_or("mindlin");
    p.tangential.kt_ratio = rd.number(*t, "kt_ratio", "tangential", kRatio, false).value_or(1.0);
  }
  read_normal(rd, root, p);
  read_roughness(rd, root, p);
  if (const toml::table* t = rd.table(root, "damping", "", false, &root)) {
    rd.check_keys(*t, "damping", {{"restitution", nullptr, nullptr}, {"local", nullptr, nullptr},
                                  {"tangential_ratio", nullptr, nullptr}});
    p.damping.restitution = rd.number(*t, "restitution", "damping", kRestitution, false).value_or(0.5);
    p.damping.local = rd.number(*t, "local", "damping", kLocalDamping, false).value_or(0.0);
    p.damping.tangential_ratio = rd.number(*t, "tangential_ratio", "damping", kNonNegative, false).value_or(1.0);
  }
  read_ranges(rd, root, p);
  read_provenance(rd, root, p);
  return p;
}

DemParams read_dem_params(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DemParamsError(path, 0, 0, "", "cannot open the parameter file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_dem_params(ss.str(), path);
}

std::string format_dem_params(const DemParams& p) {
  std::ostringstream o;
  o << "# GrainCal DEM parameter file. SI units: the unit is part of each key's name\n"
    << "# (E_Pa, density_kg_m3, roughness_m); keys without one are dimensionless.\n"
    << "format = " << quoted(kDemParamsFormat) << "\n"
    << "version = " << kDemParamsVersion << "\n\n"
    << "[material]\n"
    << "poisson = " << g17(p.poisson) << "\n"
    << "density_kg_m3 = " << g17(p.density_kg_m3) << "\n";
  if (p.E.kind == ModulusDistribution::Kind::fixed) {
    o << "E_Pa = " << g17(p.E.mean_Pa) << "\n";
  } else {
    o << "\n# Young's modulus drawn per particle; mean/std/min/max in Pa (of E itself).\n"
      << "[material.E_Pa]\n"
      << "distribution = " << quoted(to_string(p.E.kind)) << "\n"
      << "mean = " << g17(p.E.mean_Pa) << "\n"
      << "std = " << g17(p.E.std_Pa) << "\n";
    if (p.E.min_Pa > 0) o << "min = " << g17(p.E.min_Pa) << "\n";
    if (std::isfinite(p.E.max_Pa)) o << "max = " << g17(p.E.max_Pa) << "\n";
    o << "seed = " << p.E.seed << "\n";
  }
  o << "\n[friction]\n"
    << "mu = " << g17(p.mu) << "\n";
  if (p.mu_prep) o << "mu_prep = " << g17(*p.mu_prep) << "  # friction while a sample is prepared\n";
  o << "\n[tangential]\n"
    << "law = " << quoted(p.tangential.law) << "\n"
    << "kt_ratio = " << g17(p.tangential.kt_ratio) << "  # k_t0 / (8 G* a); 1 = Mindlin's no-slip stiffness\n";
  if (p.normal.law != laws::HertzNormalLaw::name) {
    const laws::NormalLawRow& row = laws::normal_law_row(laws::normal_law_index(p.normal.law));
    o << "\n[normal]\n"
      << "law = " << quoted(p.normal.law) << "  # the DEM core's normal contact law: " << row.formula << "\n";
    const laws::ParameterValues values = normal_law_values(p.normal);
    for (const auto& spec : row.parameters)
      o << spec.name << " = " << g17(values.at(std::string(spec.name))) << "  # " << spec.meaning << "\n";
  }
  if (p.roughness) {
    o << "\n[roughness]\n"
      << "model = " << quoted(p.roughness->model) << "\n"
      << laws::kRoughness.name << " = " << g17(p.roughness->plastic_offset_m) << "\n";
    if (p.roughness->soft_start_force_N)
      o << laws::kRoughnessForce.name << " = " << g17(*p.roughness->soft_start_force_N) << "\n";
  }
  o << "\n[damping]\n"
    << "restitution = " << g17(p.damping.restitution) << "  # Tsuji viscous damping from e\n"
    << "local = " << g17(p.damping.local) << "  # non-viscous (PFC) local damping\n"
    << "tangential_ratio = " << g17(p.damping.tangential_ratio) << "  # eta_t / eta_n\n";
  for (const auto& [name, r] : p.ranges) {
    o << "\n[ranges." << toml_key(name) << "]\n"
      << "n = " << r.n << "\n"
      << "mean = " << g17(r.mean) << "\n"
      << "std = " << g17(r.std) << "\n"
      << "std_measurement = " << g17(r.std_measurement) << "\n"
      << "min = " << g17(r.min) << "\nq1 = " << g17(r.q1) << "\nmedian = " << g17(r.median) << "\nq3 = "
      << g17(r.q3) << "\nmax = " << g17(r.max) << "\n";
    if (r.ci95) o << "ci95 = [" << g17((*r.ci95)[0]) << ", " << g17((*r.ci95)[1]) << "]\n";
  }
  const Provenance& pv = p.provenance;
  o << "\n[provenance]\n"
    << "tool = " << quoted(pv.tool) << "\n"
    << "tool_version = " << quoted(pv.tool_version) << "\n";
  if (!pv.command.empty()) o << "command = " << quoted(pv.command) << "\n";
  o << "notes = [";
  for (std::size_t i = 0; i < pv.notes.size(); ++i) o << (i ? ",\n  " : "\n  ") << quoted(pv.notes[i]);
  o << (pv.notes.empty() ? "]\n" : ",\n]\n");
  for (const auto& in : pv.inputs) {
    o << "\n[[provenance.inputs]]\n"
      << "file = " << quoted(in.file) << "\n"
      << "sha256 = " << quoted(in.sha256) << "\n"
      << "kind = " << quoted(in.kind.empty() ? "fit" : in.kind) << "\n"
      << "test = " << quoted(in.test) << "\n"
      << "log_file = " << quoted(in.log_file) << "\n"
      << "log_sha256 = " << quoted(in.log_sha256) << "\n";
    if (!in.parameters.empty()) {
      o << "[provenance.inputs.parameters]\n";
      for (const auto& [name, v] : in.parameters)
        o << toml_key(name) << " = { value = " << g17(v.value) << ", stderr = " << g17(v.stderr_) << ", ci95 = ["
          << g17(v.ci95[0]) << ", " << g17(v.ci95[1]) << "], unit = " << quoted(v.unit) << " }\n";
    }
  }
  return o.str();
}

void write_dem_params(const std::string& path, const DemParams& p) {
  const std::string text = format_dem_params(p);
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << text;
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace graincal::formats
