#include "data_formats/pipeline_config/pipeline_config.hpp"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <toml++/toml.h>

namespace graincal::formats {

PipelineConfigError::PipelineConfigError(std::string file_, std::size_t line_, std::size_t column_, std::string key_,
                                         const std::string& message)
    : std::runtime_error(file_ + ":" + std::to_string(line_) + ":" + std::to_string(column_) + ": " +
                         (key_.empty() ? "" : key_ + ": ") + message),
      file(std::move(file_)), line(line_), column(column_), key(std::move(key_)) {}

namespace {

struct Reader {
  std::string file;
  [[noreturn]] void fail(const toml::source_region& s, const std::string& key, const std::string& msg) const {
    throw PipelineConfigError(file, s.begin.line, s.begin.column, key, msg);
  }
  double number(const toml::node& n, const std::string& key) const {
    if (auto v = n.value_exact<double>()) return *v;
    if (auto v = n.value_exact<int64_t>()) return double(*v);
    fail(n.source(), key, "expected a number");
  }
  int64_t integer(const toml::node& n, const std::string& key) const {
    if (auto v = n.value_exact<int64_t>()) return *v;
    fail(n.source(), key, "expected an integer");
  }
  std::string text(const toml::node& n, const std::string& key) const {
    if (auto v = n.value_exact<std::string>()) return *v;
    fail(n.source(), key, "expected a string");
  }
  std::vector<double> numbers(const toml::node& n, const std::string& key) const {
    const toml::array* a = n.as_array();
    if (!a) fail(n.source(), key, "expected an array of numbers");
    std::vector<double> out;
    for (const auto& e : *a) out.push_back(number(e, key));
    return out;
  }
  std::vector<std::string> texts(const toml::node& n, const std::string& key) const {
    const toml::array* a = n.as_array();
    if (!a) fail(n.source(), key, "expected an array of strings");
    std::vector<std::string> out;
    for (const auto& e : *a) out.push_back(text(e, key));
    return out;
  }
  const toml::table& table(const toml::node& n, const std::string& key) const {
    if (const auto* t = n.as_table()) return *t;
    fail(n.source(), key, "expected a table [" + key + "]");
  }
  void known(const toml::table& t, const std::string& prefix, const std::set<std::string>& keys) const {
    for (const auto& [k, v] : t) {
      if (!keys.count(std::string(k.str()))) {
        std::string list;
        for (const auto& s : keys) list += (list.empty() ? "" : ", ") + s;
        fail(k.source(), prefix + std::string(k.str()), "unknown key; expected one of: " + list);
      }
    }
  }
};

void increasing_positive(const Reader& r, const toml::node& n, const std::string& key, const std::vector<double>& v,
                         std::size_t min_size) {
  if (v.size() < min_size) r.fail(n.source(), key, "expected at least " + std::to_string(min_size) + " values");
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (!(v[k] > 0)) r.fail(n.source(), key, "every value must be positive (entry " + std::to_string(k + 1) + ")");
    if (k && !(v[k] > v[k - 1])) r.fail(n.source(), key, "values must increase (entry " + std::to_string(k + 1) + ")");
  }
}

}  // namespace

PipelineConfig parse_pipeline_config(const std::string& text, const std::filesystem::path& source) {
  const Reader r{source.string()};
  toml::table root;
  try {
    root = toml::parse(text, source.string());
  } catch (const toml::parse_error& e) {
    throw PipelineConfigError(source.string(), e.source().begin.line, e.source().begin.column, "",
                              std::string(e.description()));
  }
  r.known(root, "", {"format", "version", "logs", "target", "dem", "calibration", "uncertainty"});
  PipelineConfig c;
  c.source = source;
  const std::filesystem::path base = source.parent_path();
  if (auto* n = root.get("format"); n && r.text(*n, "format") != "graincal-pipeline")
    r.fail(n->source(), "format", "expected \"graincal-pipeline\"");
  if (auto* n = root.get("version"); n && r.integer(*n, "version") != 1)
    r.fail(n->source(), "version", "this reader knows version 1");

  const toml::node* logs = root.get("logs");
  if (!logs) r.fail(root.source(), "logs", "missing table [logs] (files = [...] and/or dirs = [...])");
  const auto& lt = r.table(*logs, "logs");
  r.known(lt, "logs.", {"files", "dirs"});
  if (auto* n = lt.get("files"))
    for (const auto& f : r.texts(*n, "logs.files")) {
      const auto p = base / f;
      if (!std::filesystem::is_regular_file(p)) r.fail(n->source(), "logs.files", "no such file: " + p.string());
      c.log_files.push_back(p);
    }
  if (auto* n = lt.get("dirs"))
    for (const auto& d : r.texts(*n, "logs.dirs")) {
      const auto p = base / d;
      if (!std::filesystem::is_directory(p)) r.fail(n->source(), "logs.dirs", "no such folder: " + p.string());
      std::vector<std::filesystem::path> found;
      for (const auto& e : std::filesystem::directory_iterator(p))
        if (e.is_regular_file() && e.path().extension() == ".csv") found.push_back(e.path());
      std::sort(found.begin(), found.end());
      if (found.empty()) r.fail(n->source(), "logs.dirs", "no *.csv log in " + p.string());
      c.log_files.insert(c.log_files.end(), found.begin(), found.end());
    }
  if (c.log_files.empty()) r.fail(lt.source(), "logs", "no log named (files = [...] or dirs = [...])");

  const toml::node* target = root.get("target");
  if (!target) r.fail(root.source(), "target", "missing table [target] (kind = \"hardin\" with A, B, n, or \"points\")");
  const auto& tt = r.table(*target, "target");
  r.known(tt, "target.", {"kind", "name", "A", "B", "n", "p_kPa", "G_MPa"});
  if (auto* n = tt.get("kind")) c.target.kind = r.text(*n, "target.kind");
  if (auto* n = tt.get("name")) c.target.name = r.text(*n, "target.name");
  if (c.target.kind == "hardin") {
    for (const char* k : {"A", "B", "n"})
      if (!tt.get(k)) r.fail(tt.source(), std::string("target.") + k, "missing (Hardin G = A (B - e)^2/(1 + e) p'^n, kPa)");
    c.target.A = r.number(*tt.get("A"), "target.A");
    c.target.B = r.number(*tt.get("B"), "target.B");
    c.target.n = r.number(*tt.get("n"), "target.n");
    if (!(c.target.A > 0)) r.fail(tt.get("A")->source(), "target.A", "must be positive");
    if (!(c.target.B > 0)) r.fail(tt.get("B")->source(), "target.B", "must be positive");
    if (!(c.target.n > 0 && c.target.n <= 1)) r.fail(tt.get("n")->source(), "target.n", "must lie in (0, 1]");
  } else if (c.target.kind == "points") {
    if (!tt.get("p_kPa") || !tt.get("G_MPa")) r.fail(tt.source(), "target", "points need p_kPa = [...] and G_MPa = [...]");
    c.target.p_kPa = r.numbers(*tt.get("p_kPa"), "target.p_kPa");
    c.target.G_MPa = r.numbers(*tt.get("G_MPa"), "target.G_MPa");
    increasing_positive(r, *tt.get("p_kPa"), "target.p_kPa", c.target.p_kPa, 2);
    if (c.target.G_MPa.size() != c.target.p_kPa.size())
      r.fail(tt.get("G_MPa")->source(), "target.G_MPa", "expected as many values as target.p_kPa");
    for (double g : c.target.G_MPa)
      if (!(g > 0)) r.fail(tt.get("G_MPa")->source(), "target.G_MPa", "every value must be positive");
  } else {
    r.fail(tt.get("kind")->source(), "target.kind", "expected \"hardin\" or \"points\"");
  }

  const toml::node* dem = root.get("dem");
  if (!dem) r.fail(root.source(), "dem", "missing table [dem] (pressures_kPa = [...])");
  const auto& dt = r.table(*dem, "dem");
  r.known(dt, "dem.", {"pressures_kPa", "particles", "particles_full", "seed", "threads", "density_kg_m3", "psd",
                       "inertial_number", "max_steps", "attempts", "gas_strain_per_step"});
  if (!dt.get("pressures_kPa")) r.fail(dt.source(), "dem.pressures_kPa", "missing (at least 2 pressures, kPa)");
  c.dem.pressures_kPa = r.numbers(*dt.get("pressures_kPa"), "dem.pressures_kPa");
  increasing_positive(r, *dt.get("pressures_kPa"), "dem.pressures_kPa", c.dem.pressures_kPa, 2);
  // The upper limit is what the engine is built and tested for, so that a typo (1e9 for
  // 1e5) is refused here rather than failing to allocate stages later.
  constexpr int64_t kMaxParticles = 10'000'000;
  auto count = [&](const char* key, std::size_t& out, std::size_t lo) {
    if (auto* n = dt.get(key)) {
      const int64_t v = r.integer(*n, std::string("dem.") + key);
      if (v < int64_t(lo) || v > kMaxParticles)
        r.fail(n->source(), std::string("dem.") + key,
               "must be between " + std::to_string(lo) + " and " + std::to_string(kMaxParticles) + ", got " +
                   std::to_string(v));
      out = std::size_t(v);
    }
  };
  count("particles", c.dem.particles, 20);
  count("particles_full", c.dem.particles_full, 20);
  if (auto* n = dt.get("seed")) {
    const int64_t v = r.integer(*n, "dem.seed");
    if (v < 0) r.fail(n->source(), "dem.seed", "must not be negative");
    c.dem.seed = std::uint64_t(v);
  }
  if (auto* n = dt.get("threads")) {
    // 0 is every core; more threads than a few times the cores only oversubscribes them.
    const int64_t v = r.integer(*n, "dem.threads");
    if (v < 0 || v > 1024)
      r.fail(n->source(), "dem.threads", "must be between 0 (every core) and 1024, got " + std::to_string(v));
    c.dem.threads = int(v);
  }
  if (auto* n = dt.get("density_kg_m3")) {
    c.dem.density_kg_m3 = r.number(*n, "dem.density_kg_m3");
    if (!(c.dem.density_kg_m3 > 0)) r.fail(n->source(), "dem.density_kg_m3", "must be positive");
  }
  if (auto* n = dt.get("psd")) {
    c.dem.psd = base / r.text(*n, "dem.psd");
    if (!std::filesystem::is_regular_file(c.dem.psd)) r.fail(n->source(), "dem.psd", "no such file: " + c.dem.psd.string());
  }
  if (auto* n = dt.get("inertial_number")) {
    c.dem.inertial_number = r.number(*n, "dem.inertial_number");
    if (!(c.dem.inertial_number > 0 && c.dem.inertial_number < 1e-2))
      r.fail(n->source(), "dem.inertial_number", "must lie in (0, 0.01) for a quasi-static servo");
  }
  if (auto* n = dt.get("max_steps")) {
    c.dem.max_steps = long(r.integer(*n, "dem.max_steps"));
    if (c.dem.max_steps < 1000) r.fail(n->source(), "dem.max_steps", "must be at least 1000");
  }
  if (auto* n = dt.get("attempts")) {
    const auto a = r.integer(*n, "dem.attempts");
    if (a < 1 || a > 20) r.fail(n->source(), "dem.attempts", "must lie in 1..20");
    c.dem.attempts = int(a);
  }

  if (auto* n = dt.get("gas_strain_per_step")) {
    c.dem.gas_strain_per_step = r.number(*n, "dem.gas_strain_per_step");
    if (!(c.dem.gas_strain_per_step > 0 && c.dem.gas_strain_per_step <= 1e-3))
      r.fail(n->source(), "dem.gas_strain_per_step", "must lie in (0, 1e-3]");
  }
  if (auto* n = root.get("calibration")) {
    const auto& ct = r.table(*n, "calibration");
    r.known(ct, "calibration.", {"max_evaluations", "roughness_upper_factor", "rough_dem", "rough_dem_start"});
    if (auto* m = ct.get("max_evaluations")) {
      c.max_evaluations = int(r.integer(*m, "calibration.max_evaluations"));
      if (c.max_evaluations < 3) r.fail(m->source(), "calibration.max_evaluations", "must be at least 3");
    }
    if (auto* m = ct.get("rough_dem")) {
      if (!m->is_boolean()) r.fail(m->source(), "calibration.rough_dem", "expected true or false");
      c.rough_dem = m->as_boolean()->get();
    }
    if (auto* m = ct.get("rough_dem_start")) {
      c.rough_dem_start = r.text(*m, "calibration.rough_dem_start");
      if (c.rough_dem_start != "prepared" && c.rough_dem_start != "gas")
        r.fail(m->source(), "calibration.rough_dem_start", "expected \"prepared\" or \"gas\"");
    }
    if (auto* m = ct.get("roughness_upper_factor")) {
      c.roughness_upper_factor = r.number(*m, "calibration.roughness_upper_factor");
      if (!(c.roughness_upper_factor > 0))
        r.fail(m->source(), "calibration.roughness_upper_factor", "must be positive");
    }
  }
  if (auto* n = root.get("uncertainty")) {
    const auto& ut = r.table(*n, "uncertainty");
    r.known(ut, "uncertainty.", {"draws", "mode", "friction"});
    if (auto* m = ut.get("friction")) {
      if (!m->is_boolean()) r.fail(m->source(), "uncertainty.friction", "expected true or false");
      c.uncertainty_friction = m->as_boolean()->get();
    }
    if (auto* m = ut.get("draws")) {
      c.uncertainty_draws = int(r.integer(*m, "uncertainty.draws"));
      if (c.uncertainty_draws < 0 || c.uncertainty_draws == 1)
        r.fail(m->source(), "uncertainty.draws", "expected 0 (no band) or at least 2");
    }
    if (auto* m = ut.get("mode")) {
      c.uncertainty_mode = r.text(*m, "uncertainty.mode");
      if (c.uncertainty_mode != "per_sample" && c.uncertainty_mode != "per_particle")
        r.fail(m->source(), "uncertainty.mode", "expected \"per_sample\" or \"per_particle\"");
    }
  }
  return c;
}

PipelineConfig read_pipeline_config(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw PipelineConfigError(path.string(), 0, 0, "", "cannot open the file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_pipeline_config(ss.str(), path);
}

}  // namespace graincal::formats
