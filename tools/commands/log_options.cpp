#include "tools/commands/log_options.hpp"

#include <stdexcept>
#include <string>

namespace graincal::cli {
namespace {

// CLI11 reads "-1" into a std::size_t as 2^64 - 1; a count of lines is checked as text first.
std::string non_negative_count(std::string& text) {
  const bool digits = !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
  return digits ? std::string() : "'" + text + "' is not a number of lines; expected a whole number, 0 or more";
}

}  // namespace

std::shared_ptr<LogOptions> add_log_options(CLI::App& sub) {
  auto o = std::make_shared<LogOptions>();
  const char* group = "Log metadata (wins over sidecar and file)";
  sub.add_option("--test", o->test, "test kind: normal, tangential or combined")->group(group);
  sub.add_option("--specimen", o->specimen, "specimen name")->group(group);
  sub.add_option("--material", o->material, "grain material")->group(group);
  sub.add_option("--radius1-mm", o->radius1_mm, "radius of grain 1 in mm")->group(group);
  sub.add_option("--radius2-mm", o->radius2_mm, "radius of grain 2 in mm")->group(group);
  sub.add_option("--poisson", o->poisson, "Poisson's ratio of the grains")->group(group);
  sub.add_option("--normal-force-setpoint-N", o->normal_force_setpoint_N, "normal force held in shear, N")->group(group);
  // One value per occurrence: a vector option would otherwise also take the log path after
  // `--meta a=1 --meta b=2 LOG` and leave the command without its positional logs.
  sub.add_option("--meta", o->meta, "any metadata KEY=VALUE (repeatable)")->group(group)->allow_extra_args(false);
  const char* foreign = "Foreign exports";
  sub.add_option("--column", o->columns,
                 "map a column: QUANTITY=NAME[:UNIT] or QUANTITY=#INDEX[:UNIT], QUANTITY one of time, "
                 "normal_disp, normal_force, tangential_disp, tangential_force, phase (repeatable)")
      ->group(foreign)
      ->allow_extra_args(false);
  sub.add_option("--skip-lines", o->skip_lines, "raw lines to skip before the metadata/header")
      ->group(foreign)
      ->check(CLI::Validator(non_negative_count, "N>=0"));
  sub.add_option("--encoding", o->encoding, "text encoding: utf-8 (default) or latin1")->group(foreign);
  sub.add_flag("--no-sidecar", o->no_sidecar, "ignore LOG.meta.toml beside the log")->group(foreign);
  return o;
}

ReadOptions LogOptions::read_options() const {
  ReadOptions r;
  auto set = [&](const char* key, const std::string& value) {
    if (!value.empty()) r.metadata[key] = value;
  };
  for (const std::string& kv : meta) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument("--meta '" + kv + "': expected KEY=VALUE");
    r.metadata[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  set("test", test);
  set("specimen", specimen);
  set("material", material);
  set("radius1_mm", radius1_mm);
  set("radius2_mm", radius2_mm);
  set("poisson", poisson);
  set("normal_force_setpoint_N", normal_force_setpoint_N);
  if (!columns.empty()) {
    ColumnMapping mapping;
    for (const std::string& spec : columns) mapping.add(spec);
    r.columns = mapping;
  }
  r.skip_lines = skip_lines;
  r.encoding = encoding;
  r.read_sidecar = !no_sidecar;
  return r;
}

}  // namespace graincal::cli
