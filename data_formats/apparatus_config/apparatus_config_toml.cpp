#include "data_formats/apparatus_config/apparatus_config_toml.hpp"

#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <toml++/toml.h>

namespace graincal::apparatus {

ConfigReadError::ConfigReadError(std::string file_, std::size_t line_, std::size_t column_, std::string key_,
                                 const std::string& message_)
    : std::runtime_error(file_ + ":" + std::to_string(line_) + ":" + std::to_string(column_) + ": " +
                         (key_.empty() ? "" : key_ + ": ") + message_),
      file(std::move(file_)), line(line_), column(column_), key(std::move(key_)),
      message((key.empty() ? "" : key + ": ") + message_) {}

namespace {

// A value's text for messages.
std::string describe(const toml::node& node) {
  std::ostringstream out;
  if (node.is_string())
    out << "the string " << toml::value<std::string>(*node.value<std::string>());
  else if (node.is_table())
    out << "a table";
  else if (node.is_array())
    out << "an array";
  else
    node.visit([&](const auto& v) { out << v; });
  return out.str();
}

struct Reader {
  std::string file;
  std::string prefix;  // "" or "run[i]." for messages

  [[noreturn]] void fail(const toml::node& node, const std::string& key, const std::string& message) const {
    fail_at(node.source(), key, message);
  }
  [[noreturn]] void fail_at(const toml::source_region& src, const std::string& key, const std::string& message) const {
    throw ConfigReadError(file, src.begin.line, src.begin.column, prefix + key, message);
  }
  double number(const toml::node& n, const std::string& key) const {
    if (auto v = n.value_exact<double>()) return *v;
    if (auto v = n.value_exact<int64_t>()) return static_cast<double>(*v);
    fail(n, key, "expected a number, found " + describe(n));
  }
  std::string text(const toml::node& n, const std::string& key) const {
    if (auto v = n.value_exact<std::string>()) return *v;
    fail(n, key, "expected a string, found " + describe(n));
  }
  int64_t integer(const toml::node& n, const std::string& key) const {
    if (auto v = n.value_exact<int64_t>()) return *v;
    fail(n, key, "expected an integer, found " + describe(n));
  }
};

using Setter = std::function<void(Config&, ConfigRun&, const toml::node&, const std::string&, const Reader&)>;


template <class Section>
Setter number_field(Section Config::*section, double Section::*field) {
  return [=](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
    c.*section.*field = r.number(n, key);
  };
}
template <class Section>
Setter optional_number_field(Section Config::*section, std::optional<double> Section::*field) {
  return [=](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
    c.*section.*field = r.number(n, key);
  };
}
template <class Section>
Setter number_list_field(Section Config::*section, std::vector<double> Section::*field) {
  return [=](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
    const toml::array* a = n.as_array();
    if (!a) r.fail(n, key, "expected an array of numbers, e.g. [2.0, 4.0], found " + describe(n));
    (c.*section.*field).clear();
    for (std::size_t i = 0; i < a->size(); ++i) (c.*section.*field).push_back(r.number((*a)[i], key));
  };
}
template <class Section>
Setter bool_field(Section Config::*section, bool Section::*field) {
  return [=](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
    const auto v = n.value<bool>();
    if (!v || !n.is_boolean()) r.fail(n, key, "expected true or false, found " + describe(n));
    c.*section.*field = *v;
  };
}
template <class Section>
Setter string_field(Section Config::*section, std::string Section::*field) {
  return [=](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
    c.*section.*field = r.text(n, key);
  };
}

// Every key the file may hold, by its dotted name.
const std::map<std::string, Setter>& fields() {
  static const std::map<std::string, Setter> table = [] {
    std::map<std::string, Setter> f;
    f["test"] = [](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
      const std::string v = r.text(n, key);
      if (v == "normal") c.test = TestKind::normal;
      else if (v == "tangential") c.test = TestKind::tangential;
      else if (v == "combined") c.test = TestKind::combined;
      else r.fail(n, key, "expected \"normal\", \"tangential\" or \"combined\", found \"" + v + "\"");
    };
    f["seed"] = [](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
      const int64_t v = r.integer(n, key);
      if (v < 0) r.fail(n, key, "expected an integer >= 0, found " + std::to_string(v));
      c.seed = static_cast<std::uint64_t>(v);
    };
    f["sample_rate_Hz"] = [](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
      c.sample_rate_Hz = r.number(n, key);
    };
    f["max_duration_s"] = [](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
      c.max_duration_s = r.number(n, key);
    };
    f["name"] = [](Config&, ConfigRun& run, const toml::node& n, const std::string& key, const Reader& r) {
      run.name = r.text(n, key);
      if (run.name.empty() || run.name.find_first_of("/\\") != std::string::npos || run.name == "." || run.name == "..")
        r.fail(n, key, "expected a file stem without '/' (the log is NAME.csv), found \"" + run.name + "\"");
    };
    f["variant"] = [](Config&, ConfigRun& run, const toml::node& n, const std::string& key, const Reader& r) {
      const std::string v = r.text(n, key);
      run.variant = log_variant_from_string(v);
      if (!run.variant) r.fail(n, key, "expected \"canonical\", \"semicolon\" or \"tab-sidecar\", found \"" + v + "\"");
    };
    f["pair.E_Pa"] = number_field(&Config::pair, &GrainPair::E_Pa);
    f["pair.poisson"] = number_field(&Config::pair, &GrainPair::poisson);
    f["pair.radius1_m"] = number_field(&Config::pair, &GrainPair::radius1_m);
    f["pair.radius2_m"] = number_field(&Config::pair, &GrainPair::radius2_m);
    f["pair.specimen"] = string_field(&Config::pair, &GrainPair::specimen);
    f["pair.material"] = string_field(&Config::pair, &GrainPair::material);
    f["normal.approach_m"] = number_field(&Config::normal, &NormalProtocol::approach_m);
    f["normal.rate_m_per_s"] = number_field(&Config::normal, &NormalProtocol::rate_m_per_s);
    f["normal.unload_rate_m_per_s"] = number_field(&Config::normal, &NormalProtocol::unload_rate_m_per_s);
    f["normal.max_force_N"] = number_field(&Config::normal, &NormalProtocol::max_force_N);
    f["normal.hold_top_s"] = number_field(&Config::normal, &NormalProtocol::hold_top_s);
    f["normal.cycles"] = [](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
      const int64_t v = r.integer(n, key);
      if (v < 1 || v > 1000) r.fail(n, key, "expected an integer from 1 to 1000, found " + std::to_string(v));
      c.normal.cycles = static_cast<int>(v);
    };
    f["normal.cycle_unload_force_N"] = number_field(&Config::normal, &NormalProtocol::cycle_unload_force_N);
    f["normal.hold_bottom_s"] = number_field(&Config::normal, &NormalProtocol::hold_bottom_s);
    f["normal.retract_past_separation_m"] = number_field(&Config::normal, &NormalProtocol::retract_past_separation_m);
    f["normal.step_forces_N"] = number_list_field(&Config::normal, &NormalProtocol::step_forces_N);
    f["normal.step_hold_s"] = number_field(&Config::normal, &NormalProtocol::step_hold_s);
    f["tangential.normal_force_N"] = number_field(&Config::tangential, &TangentialProtocol::normal_force_N);
    f["tangential.shear_rate_m_per_s"] = number_field(&Config::tangential, &TangentialProtocol::shear_rate_m_per_s);
    f["tangential.hold_before_shear_s"] = number_field(&Config::tangential, &TangentialProtocol::hold_before_shear_s);
    f["tangential.legs_m"] = [](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
      const toml::array* a = n.as_array();
      if (!a) r.fail(n, key, "expected an array of arm targets in m, e.g. [40e-6, 0.0], found " + describe(n));
      c.tangential.legs_m.clear();
      for (std::size_t i = 0; i < a->size(); ++i) c.tangential.legs_m.push_back(r.number((*a)[i], key));
    };
    f["grain.plastic_offset_m"] = number_field(&Config::grain, &GrainPhysics::plastic_offset_m);
    f["grain.asperity_crush_force_N"] = number_field(&Config::grain, &GrainPhysics::asperity_crush_force_N);
    f["grain.mu"] = number_field(&Config::grain, &GrainPhysics::mu);
    f["grain.slip_factor"] = number_field(&Config::grain, &GrainPhysics::slip_factor);
    using E = ApparatusEffects;
    f["effects.normal_compliance_m_per_N"] = number_field(&Config::effects, &E::normal_compliance_m_per_N);
    f["effects.tangential_compliance_m_per_N"] = number_field(&Config::effects, &E::tangential_compliance_m_per_N);
    f["effects.normal_drift_m_per_s"] = number_field(&Config::effects, &E::normal_drift_m_per_s);
    f["effects.tangential_drift_m_per_s"] = number_field(&Config::effects, &E::tangential_drift_m_per_s);
    f["effects.normal_force_baseline_N"] = number_field(&Config::effects, &E::normal_force_baseline_N);
    f["effects.tangential_force_baseline_N"] = number_field(&Config::effects, &E::tangential_force_baseline_N);
    f["effects.sled_friction_N"] = number_field(&Config::effects, &E::sled_friction_N);
    f["effects.servo_wobble_amplitude_N"] = number_field(&Config::effects, &E::servo_wobble_amplitude_N);
    f["effects.servo_wobble_frequency_Hz"] = number_field(&Config::effects, &E::servo_wobble_frequency_Hz);
    f["effects.slip_hardening_per_m"] = number_field(&Config::effects, &E::slip_hardening_per_m);
    f["effects.creep_law"] = [](Config& c, ConfigRun&, const toml::node& n, const std::string& key, const Reader& r) {
      const std::string v = r.text(n, key);
      if (v == "none") c.effects.creep_law = CreepLaw::none;
      else if (v == "logarithmic") c.effects.creep_law = CreepLaw::logarithmic;
      else if (v == "kelvin") c.effects.creep_law = CreepLaw::kelvin;
      else r.fail(n, key, "expected \"none\", \"logarithmic\" or \"kelvin\", found \"" + v + "\"");
    };
    f["effects.creep_amplitude_m"] = number_field(&Config::effects, &E::creep_amplitude_m);
    f["effects.creep_time_s"] = number_field(&Config::effects, &E::creep_time_s);
    using D = Disturbances;
    f["disturbances.ripple_amplitude_N"] = number_field(&Config::disturbances, &D::ripple_amplitude_N);
    f["disturbances.ripple_period_s"] = number_field(&Config::disturbances, &D::ripple_period_s);
    f["disturbances.step_m"] = number_field(&Config::disturbances, &D::step_m);
    f["disturbances.step_at_force_N"] = optional_number_field(&Config::disturbances, &D::step_at_force_N);
    f["disturbances.step_at_time_s"] = optional_number_field(&Config::disturbances, &D::step_at_time_s);
    f["disturbances.popin_m"] = number_field(&Config::disturbances, &D::popin_m);
    f["disturbances.popin_at_force_N"] = number_list_field(&Config::disturbances, &D::popin_at_force_N);
    f["recording.start_at_force_N"] = optional_number_field(&Config::recording, &Recording::start_at_force_N);
    f["recording.normal_disp_sign"] = number_field(&Config::recording, &Recording::normal_disp_sign);
    f["recording.time_restarts_each_phase"] = bool_field(&Config::recording, &Recording::time_restarts_each_phase);
    f["recording.disp_zero_before_contact"] = bool_field(&Config::recording, &Recording::disp_zero_before_contact);
    f["noise.force_sigma_N"] = number_field(&Config::noise, &Noise::force_sigma_N);
    f["noise.disp_sigma_m"] = number_field(&Config::noise, &Noise::disp_sigma_m);
    f["noise.held_force_sigma_N"] = number_field(&Config::noise, &Noise::held_force_sigma_N);
    f["noise.force_resolution_N"] = number_field(&Config::noise, &Noise::force_resolution_N);
    f["noise.disp_resolution_m"] = number_field(&Config::noise, &Noise::disp_resolution_m);
    return f;
  }();
  return table;
}

const char* const kSections[] = {"pair", "normal", "tangential", "grain", "effects", "disturbances", "noise", "recording"};

bool is_section(std::string_view key) {
  for (const char* s : kSections)
    if (key == s) return true;
  return false;
}

// Rejects keys the schema does not know (a typo must not pass as a default).
void check_keys(const toml::table& table, const Reader& r, bool top_level) {
  for (const auto& [k, node] : table) {
    const std::string key(k.str());
    if (top_level && key == "run") continue;
    if (is_section(key)) {
      const toml::table* section = node.as_table();
      if (!section) r.fail(node, key, "expected a table [" + key + "], found " + describe(node));
      for (const auto& [k2, node2] : *section) {
        const std::string dotted = key + "." + std::string(k2.str());
        if (!fields().count(dotted))
          r.fail_at(k2.source(), dotted, "unknown key; the keys of [" + key + "] are listed in virtual_apparatus_config.hpp");
      }
    } else if (!fields().count(key)) {
      r.fail_at(k.source(), key, "unknown key (expected test, seed, sample_rate_Hz, max_duration_s, name, variant, [[run]] or "
                        "one of the tables pair, normal, tangential, grain, effects, disturbances, noise)");
    }
  }
}

const toml::node* find(const toml::table& table, const std::string& dotted) {
  const auto dot = dotted.find('.');
  if (dot == std::string::npos) return table.get(dotted);
  const toml::table* section = table.get_as<toml::table>(dotted.substr(0, dot));
  return section ? section->get(dotted.substr(dot + 1)) : nullptr;
}

void apply(const toml::table& table, Config& config, ConfigRun& run, const Reader& r) {
  for (const auto& [key, setter] : fields())
    if (const toml::node* n = find(table, key)) setter(config, run, *n, key, r);
}

}  // namespace

std::vector<ConfigRun> parse_apparatus_config(std::string_view text, const std::string& source_name,
                                              std::optional<std::uint64_t> seed_override) {
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    throw ConfigReadError(source_name, e.source().begin.line, e.source().begin.column, "",
                          std::string(e.description()));
  }
  const Reader top{source_name, ""};
  check_keys(root, top, true);

  std::vector<const toml::table*> run_tables;
  std::vector<std::string> prefixes;
  if (const toml::node* runs = root.get("run")) {
    const toml::array* a = runs->as_array();
    if (!a || !a->is_array_of_tables()) top.fail(*runs, "run", "expected [[run]] tables");
    for (std::size_t i = 0; i < a->size(); ++i) {
      run_tables.push_back((*a)[i].as_table());
      prefixes.push_back("run[" + std::to_string(i + 1) + "].");
      check_keys(*run_tables.back(), Reader{source_name, prefixes.back()}, false);
    }
  }
  if (run_tables.empty()) {
    run_tables.push_back(nullptr);
    prefixes.push_back("");
  }

  std::vector<ConfigRun> out;
  for (std::size_t i = 0; i < run_tables.size(); ++i) {
    ConfigRun run;
    Config& c = run.config;
    apply(root, c, run, top);
    const Reader r{source_name, prefixes[i]};
    c.seed += i;  // the top-level seed, offset so that runs get their own noise
    if (run_tables[i]) {
      run.line = run_tables[i]->source().begin.line;
      apply(*run_tables[i], c, run, r);
    } else {
      run.line = 1;
    }
    if (seed_override) c.seed = *seed_override + i;
    if (run.name.empty()) run.name = c.pair.specimen;
    try {
      validate(c);
    } catch (const ConfigError& e) {
      // Name the line of the value that is wrong: the run's own key, else the top level's.
      const toml::node* n = run_tables[i] ? find(*run_tables[i], e.key) : nullptr;
      const Reader& where = n ? r : top;
      if (!n) n = find(root, e.key);
      const std::string message = std::string(e.what()).substr(e.key.size() + 2);
      if (n) where.fail(*n, e.key, message);
      throw ConfigReadError(source_name, run.line, 1, prefixes[i] + e.key, message + " (the default value)");
    }
    for (const ConfigRun& earlier : out)
      if (earlier.name == run.name)
        throw ConfigReadError(source_name, run.line, 1, prefixes[i] + "name",
                              "two runs would both write " + run.name + ".csv; give each run its own name");
    out.push_back(std::move(run));
  }
  return out;
}

std::vector<ConfigRun> read_apparatus_config(const std::filesystem::path& path,
                                             std::optional<std::uint64_t> seed_override) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigReadError(path.string(), 0, 0, "", "cannot open the file for reading");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return parse_apparatus_config(bytes.str(), path.string(), seed_override);
}

}  // namespace graincal::apparatus
