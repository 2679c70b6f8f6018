#include "data_formats/log/log_metadata.hpp"

#include <fast_float/fast_float.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <toml++/toml.h>

#include "data_formats/log/column_aliases.hpp"
#include "data_formats/log/log_reader.hpp"

namespace graincal {
namespace log_detail {
namespace {

[[noreturn]] void fail_at(const MetadataOrigin& origin, const std::string& message) {
  throw LogReadError(origin.file, origin.line, origin.column, message);
}

double number_value(const std::string& key_name, const MetadataValue& entry) {
  const std::string key = entry.from_command_line ? key_name + " (from the command line)" : key_name;
  const std::string_view text = trim(entry.value);
  double value = 0.0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (first != last && *first == '+') ++first;
  const auto result = fast_float::from_chars(first, last, value);
  if (text.empty() || result.ec != std::errc() || result.ptr != last)
    fail_at(entry.origin, key + " is '" + echo(text) + "'; expected a number");
  if (!std::isfinite(value))
    fail_at(entry.origin, key + " is '" + echo(text) + "'; expected a finite number");
  return value;
}

double positive_radius_m(const std::string& key_name, const MetadataValue& entry) {
  const double mm = number_value(key_name, entry);
  const std::string key = entry.from_command_line ? key_name + " (from the command line)" : key_name;
  if (mm <= 0.0)
    fail_at(entry.origin, key + " is " + echo(trim(entry.value)) +
                              "; expected a positive grain radius in mm");
  return mm * 1e-3;
}

// The format versions this reader knows; a later version may mean columns or units it would
// misread, so it is refused rather than guessed at.
constexpr std::string_view kKnownFormatVersion = "1";

void check_format_version(const MetadataValue& entry) {
  if (trim(entry.value) == kKnownFormatVersion) return;
  fail_at(entry.origin, std::string("graincal-log is '") + echo(trim(entry.value)) +
                            "', a format version this reader does not know; expected " +
                            std::string(kKnownFormatVersion) + " (a newer graincal may read it)");
}

}  // namespace

MetadataSource merge_metadata(const MetadataSource& file, const MetadataSource& sidecar,
                              const MetadataSource& command_line) {
  MetadataSource merged = file;
  for (const auto& [key, value] : sidecar) merged[key] = value;
  for (const auto& [key, value] : command_line) merged[key] = value;
  return merged;
}

void apply_metadata(const MetadataSource& merged, ApparatusLog& log, bool& test_given) {
  test_given = false;
  for (const auto& [key, entry] : merged) {
    log.metadata[key] = entry.value;
    log.metadata_origin[key] = entry.origin;
    if (key == "test") {
      const std::string kind = normalise_name(entry.value);
      if (kind == "normal") log.test = TestKind::normal;
      else if (kind == "tangential") log.test = TestKind::tangential;
      else if (kind == "combined") log.test = TestKind::combined;
      else
        fail_at(entry.origin, "test is '" + echo(entry.value) + "'; expected normal, tangential or combined");
      test_given = true;
    } else if (key == "specimen") {
      log.specimen = entry.value;
    } else if (key == "material") {
      log.material = entry.value;
    } else if (key == "radius1_mm") {
      log.radius1_m = positive_radius_m(key, entry);
    } else if (key == "radius2_mm") {
      log.radius2_m = positive_radius_m(key, entry);
    } else if (key == "poisson") {
      const double nu = number_value(key, entry);
      if (!(nu > -1.0 && nu < 0.5))
        fail_at(entry.origin, "poisson is " + echo(entry.value) + "; expected a Poisson ratio in (-1, 0.5)");
      log.poisson = nu;
    } else if (key == "graincal-log") {
      check_format_version(entry);
    } else if (key == "normal_force_setpoint_N") {
      log.normal_force_setpoint_N = number_value(key, entry);
    }
  }
}

}  // namespace log_detail

std::optional<std::filesystem::path> find_sidecar(const std::filesystem::path& log_path) {
  std::error_code ec;
  std::filesystem::path beside = log_path;
  beside += ".meta.toml";
  if (std::filesystem::is_regular_file(beside, ec)) return beside;
  std::filesystem::path replaced = log_path;
  replaced.replace_extension(".meta.toml");
  if (replaced != beside && std::filesystem::is_regular_file(replaced, ec)) return replaced;
  return std::nullopt;
}

namespace {

std::string scalar_text(const toml::node& node) {
  if (const auto* s = node.as_string()) return s->get();
  if (const auto* i = node.as_integer()) return std::to_string(i->get());
  if (const auto* b = node.as_boolean()) return b->get() ? "true" : "false";
  if (const auto* f = node.as_floating_point()) {
    char buffer[64];
    const auto result = std::to_chars(buffer, buffer + sizeof buffer, f->get());
    return std::string(buffer, result.ptr);
  }
  return std::string(node.is_table() ? "(table)" : node.is_array() ? "(array)" : "(date/time)");
}

}  // namespace

namespace log_detail {

MetadataSource read_sidecar_entries(const std::filesystem::path& sidecar_path) {
  MetadataSource out;
  try {
    const toml::table table = toml::parse_file(sidecar_path.string());
    for (const auto& [key, node] : table) {
      const auto& where = node.source().begin;
      out[std::string(key.str())] = MetadataValue{
          scalar_text(node), MetadataOrigin{sidecar_path.string(), where.line, where.column}};
    }
  } catch (const toml::parse_error& e) {
    throw LogReadError(sidecar_path.string(), e.source().begin.line, e.source().begin.column,
                       std::string(e.description()) + "; expected a TOML table of key = value lines");
  }
  return out;
}

}  // namespace log_detail

std::map<std::string, std::string> read_sidecar(const std::filesystem::path& sidecar_path) {
  std::map<std::string, std::string> out;
  for (const auto& [key, entry] : log_detail::read_sidecar_entries(sidecar_path)) out[key] = entry.value;
  return out;
}

void require_radii(const ApparatusLog& log) {
  for (const char* key : {"radius1_mm", "radius2_mm"}) {
    const bool present = std::string_view(key) == "radius1_mm" ? log.radius1_m.has_value()
                                                                : log.radius2_m.has_value();
    if (present) continue;
    const auto origin = log.metadata_origin.find(key);
    if (origin != log.metadata_origin.end())
      throw LogReadError(origin->second.file, origin->second.line, origin->second.column,
                         std::string(key) + " has no value; expected a positive grain radius in mm");
    throw LogReadError(log.source_path, log.header_line, 1,
                       std::string(key) + " is missing; expected '# " + key +
                           ": VALUE' before the header, a sidecar .meta.toml or --" +
                           (std::string_view(key) == "radius1_mm" ? "radius1-mm" : "radius2-mm"));
  }
}

}  // namespace graincal
