#include "data_formats/log/log_writer.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace graincal {

const char* to_string(LogVariant variant) {
  switch (variant) {
    case LogVariant::canonical: return "canonical";
    case LogVariant::semicolon: return "semicolon";
    case LogVariant::tab_sidecar: return "tab-sidecar";
  }
  return "?";
}

std::optional<LogVariant> log_variant_from_string(std::string_view name) {
  if (name == "canonical") return LogVariant::canonical;
  if (name == "semicolon") return LogVariant::semicolon;
  if (name == "tab-sidecar" || name == "tab_sidecar") return LogVariant::tab_sidecar;
  return std::nullopt;
}

std::filesystem::path sidecar_path_for(const std::filesystem::path& log_path) {
  std::filesystem::path p = log_path;
  p.replace_extension(".meta.toml");
  return p;
}

namespace {

std::string shortest(double v) {
  if (v == 0.0) return "0";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// Declared values (radii, Poisson's ratio): 12 significant digits hide the binary noise
// of a unit conversion (0.00072 m -> "0.72" mm).
std::string declared(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

std::string fixed_trimmed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s(buf);
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

// Decimals that print every multiple of `resolution` exactly; -1: not known.
int decimals_for(std::optional<double> resolution) {
  if (!resolution || !(*resolution > 0) || !std::isfinite(*resolution)) return -1;
  for (int d = 0; d <= 12; ++d) {
    const double scaled = *resolution * std::pow(10.0, d);
    if (std::abs(scaled - std::round(scaled)) < 1e-6 * scaled) return d;
  }
  return -1;
}

std::optional<double> metadata_number(const ApparatusLog& log, const std::string& key) {
  const auto it = log.metadata.find(key);
  if (it == log.metadata.end()) return std::nullopt;
  double v = 0;
  const char* b = it->second.data();
  const auto r = std::from_chars(b, b + it->second.size(), v);
  if (r.ec != std::errc() || r.ptr != b + it->second.size()) return std::nullopt;
  return v;
}

// One column: SI value × scale, printed with its decimals (or shortest).
struct ColumnFormat {
  double scale;
  int decimals;
  std::string operator()(double si) const {
    const double v = si * scale;
    return decimals >= 0 ? fixed_trimmed(v, decimals) : shortest(v);
  }
};

const std::set<std::string>& declared_keys() {
  static const std::set<std::string> keys = {"graincal-log", "test",      "specimen",  "material",
                                             "radius1_mm",   "radius2_mm", "radius1_m", "radius2_m",
                                             "poisson",      "normal_force_setpoint_N"};
  return keys;
}

// The metadata as ordered (key, value, is_number) entries: declared fields first.
struct Entry {
  std::string key, value;
  bool number;
};
std::vector<Entry> metadata_entries(const ApparatusLog& log) {
  std::vector<Entry> out;
  out.push_back({"test", to_string(log.test), false});
  if (!log.specimen.empty()) out.push_back({"specimen", log.specimen, false});
  if (!log.material.empty()) out.push_back({"material", log.material, false});
  if (log.radius1_m) out.push_back({"radius1_mm", declared(*log.radius1_m * 1e3), true});
  if (log.radius2_m) out.push_back({"radius2_mm", declared(*log.radius2_m * 1e3), true});
  if (log.poisson) out.push_back({"poisson", declared(*log.poisson), true});
  if (log.normal_force_setpoint_N) out.push_back({"normal_force_setpoint_N", declared(*log.normal_force_setpoint_N), true});
  for (const auto& [key, value] : log.metadata) {
    if (declared_keys().count(key)) continue;
    double v = 0;
    const auto r = std::from_chars(value.data(), value.data() + value.size(), v);
    out.push_back({key, value, r.ec == std::errc() && r.ptr == value.data() + value.size() && std::isfinite(v)});
  }
  for (const Entry& e : out) {
    if (e.key.empty() || e.key.find_first_of(":\r\n") != std::string::npos)
      throw std::invalid_argument("log writer: metadata key '" + e.key + "' cannot be written (empty, ':' or a line break)");
    if (e.value.find_first_of("\r\n") != std::string::npos)
      throw std::invalid_argument("log writer: metadata value of '" + e.key + "' has a line break");
  }
  return out;
}

// A TOML basic string: quoted, with \\, \" and control characters escaped.
std::string toml_string(const std::string& v) {
  std::string out = "\"";
  for (unsigned char ch : v) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += static_cast<char>(ch);
    } else if (ch < 0x20 || ch == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04X", ch);
      out += buf;
    } else {
      out += static_cast<char>(ch);
    }
  }
  return out + "\"";
}

std::string sidecar_text(const std::vector<Entry>& entries) {
  std::ostringstream out;
  for (const Entry& e : entries) {
    const bool bare = e.key.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") ==
                      std::string::npos;
    if (bare)
      out << e.key;
    else
      out << toml_string(e.key);
    out << " = ";
    if (e.number)
      out << e.value;
    else
      out << toml_string(e.value);
    out << "\n";
  }
  return out.str();
}

std::vector<std::string> phase_per_row(const ApparatusLog& log) {
  std::vector<std::string> names(log.rows());
  std::vector<bool> covered(log.rows(), false);
  for (const Phase& p : log.phases) {
    if (p.begin > p.end || p.end > log.rows())
      throw std::invalid_argument("log writer: phase [" + std::to_string(p.begin) + ", " + std::to_string(p.end) +
                                  ") lies outside the " + std::to_string(log.rows()) + " rows");
    for (std::size_t i = p.begin; i < p.end; ++i) {
      names[i] = to_string(p.kind);
      covered[i] = true;
    }
  }
  for (std::size_t i = 0; i < covered.size(); ++i)
    if (!covered[i]) throw std::invalid_argument("log writer: row " + std::to_string(i + 1) + " has no phase to write");
  return names;
}

}  // namespace

FormattedLog format_apparatus_log(const ApparatusLog& log, const LogWriteOptions& options) {
  const std::size_t n = log.rows();
  if (log.normal_disp_m.size() != n || log.normal_force_N.size() != n || log.tangential_disp_m.size() != n ||
      log.tangential_force_N.size() != n)
    throw std::invalid_argument("log writer: the five columns must have the same length (time has " +
                                std::to_string(n) + " rows)");
  const std::vector<Entry> entries = metadata_entries(log);
  const std::vector<std::string> phases = options.phase_column ? phase_per_row(log) : std::vector<std::string>{};

  const std::optional<double> force_res = metadata_number(log, "force_resolution_N");
  std::optional<double> disp_res_um = metadata_number(log, "disp_resolution_um");

  const bool semicolon = options.variant == LogVariant::semicolon;
  const char delimiter = semicolon ? ';' : options.variant == LogVariant::tab_sidecar ? '\t' : ',';
  const char* eol = semicolon ? "\r\n" : "\n";
  // Semicolon variant: mm and mN, as the apparatus software writes them.
  const ColumnFormat time_fmt{1.0, -1};
  const ColumnFormat disp_fmt = semicolon
      ? ColumnFormat{1e3, decimals_for(disp_res_um ? std::optional<double>(*disp_res_um * 1e-3) : std::nullopt)}
      : ColumnFormat{1e6, decimals_for(disp_res_um)};
  const ColumnFormat force_fmt = semicolon
      ? ColumnFormat{1e3, decimals_for(force_res ? std::optional<double>(*force_res * 1e3) : std::nullopt)}
      : ColumnFormat{1.0, decimals_for(force_res)};

  std::string out;
  out.reserve(64 * (n + 16));
  if (options.variant != LogVariant::tab_sidecar) {
    out += "# graincal-log: 1";
    out += eol;
    for (const Entry& e : entries) out += "# " + e.key + ": " + e.value + eol;
  }
  const char* const canonical_names[] = {"time_s", "normal_disp_um", "normal_force_N", "tangential_disp_um",
                                         "tangential_force_N", "phase"};
  const char* const bench_names[] = {"Time (s)", "Vertical Displacement [mm]", "Vertical Load (mN)",
                                     "Horizontal Displacement [mm]", "Horizontal Load (mN)", "Phase"};
  const auto& names = semicolon ? bench_names : canonical_names;
  const int columns = options.phase_column ? 6 : 5;
  for (int c = 0; c < columns; ++c) {
    if (c) out += delimiter;
    out += names[c];
  }
  out += eol;

  auto field = [&](std::string s) {
    if (semicolon)
      for (char& ch : s)
        if (ch == '.') ch = ',';
    return s;
  };
  for (std::size_t i = 0; i < n; ++i) {
    out += field(time_fmt(log.time_s[i]));
    out += delimiter;
    out += field(disp_fmt(log.normal_disp_m[i]));
    out += delimiter;
    out += field(force_fmt(log.normal_force_N[i]));
    out += delimiter;
    out += field(disp_fmt(log.tangential_disp_m[i]));
    out += delimiter;
    out += field(force_fmt(log.tangential_force_N[i]));
    if (options.phase_column) {
      out += delimiter;
      out += phases[i];
    }
    out += eol;
  }
  FormattedLog result{std::move(out), std::nullopt};
  if (options.variant == LogVariant::tab_sidecar) result.sidecar = sidecar_text(entries);
  return result;
}

namespace {

void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::filesystem::path temporary = path;
  temporary += ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(temporary.string() + ": cannot open for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw std::runtime_error(temporary.string() + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) {
    std::filesystem::remove(temporary);
    throw std::runtime_error(path.string() + ": cannot rename the written file into place: " + ec.message());
  }
}

}  // namespace

std::vector<std::filesystem::path> write_apparatus_log(const ApparatusLog& log, const std::filesystem::path& path,
                                                       const LogWriteOptions& options) {
  const FormattedLog formatted = format_apparatus_log(log, options);
  std::vector<std::filesystem::path> written;
  if (formatted.sidecar) {
    const std::filesystem::path sidecar = sidecar_path_for(path);
    write_bytes(sidecar, *formatted.sidecar);
    written.push_back(sidecar);
  }
  write_bytes(path, formatted.log);
  written.insert(written.begin(), path);
  return written;
}

}  // namespace graincal
