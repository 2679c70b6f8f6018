#include "data_formats/log/column_aliases.hpp"

#include <array>
#include <utility>

namespace graincal::log_detail {
namespace {

struct Alias {
  std::string_view name;  // normalised
  LogQuantity quantity;
};

// One row per spelling seen on benches; extend here, nowhere else.
constexpr std::array<Alias, 32> kAliases{{
    {"time", LogQuantity::time},
    {"t", LogQuantity::time},
    {"elapsed time", LogQuantity::time},
    {"normal disp", LogQuantity::normal_disp},
    {"normal displacement", LogQuantity::normal_disp},
    {"vertical displacement", LogQuantity::normal_disp},
    {"vertical disp", LogQuantity::normal_disp},
    {"dn", LogQuantity::normal_disp},
    {"delta n", LogQuantity::normal_disp},
    {"normal force", LogQuantity::normal_force},
    {"normal load", LogQuantity::normal_force},
    {"vertical load", LogQuantity::normal_force},
    {"vertical force", LogQuantity::normal_force},
    {"fn", LogQuantity::normal_force},
    {"tangential disp", LogQuantity::tangential_disp},
    {"tangential displacement", LogQuantity::tangential_disp},
    {"horizontal displacement", LogQuantity::tangential_disp},
    {"horizontal disp", LogQuantity::tangential_disp},
    {"shear displacement", LogQuantity::tangential_disp},
    {"shear disp", LogQuantity::tangential_disp},
    {"dt", LogQuantity::tangential_disp},
    {"ds", LogQuantity::tangential_disp},
    {"delta t", LogQuantity::tangential_disp},
    {"tangential force", LogQuantity::tangential_force},
    {"tangential load", LogQuantity::tangential_force},
    {"horizontal load", LogQuantity::tangential_force},
    {"horizontal force", LogQuantity::tangential_force},
    {"shear force", LogQuantity::tangential_force},
    {"shear load", LogQuantity::tangential_force},
    {"ft", LogQuantity::tangential_force},
    {"fs", LogQuantity::tangential_force},
    {"phase", LogQuantity::phase},
}};

struct Unit {
  std::string_view name;  // lower case
  Dimension dimension;
  double to_si;
};

constexpr std::array<Unit, 14> kUnits{{
    {"s", Dimension::time, 1.0},
    {"ms", Dimension::time, 1e-3},
    {"min", Dimension::time, 60.0},
    {"n", Dimension::force, 1.0},
    {"mn", Dimension::force, 1e-3},
    {"kn", Dimension::force, 1e3},
    {"un", Dimension::force, 1e-6},
    {"m", Dimension::length, 1.0},
    {"mm", Dimension::length, 1e-3},
    {"um", Dimension::length, 1e-6},
    {"nm", Dimension::length, 1e-9},
    {"micron", Dimension::length, 1e-6},
    {"microns", Dimension::length, 1e-6},
    {"sec", Dimension::time, 1.0},
}};

char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

// Lower-cases and folds the micro sign (UTF-8 C2 B5) and Greek mu (CE BC) to 'u'.
std::string fold_unit(std::string_view unit) {
  std::string out;
  out.reserve(unit.size());
  for (std::size_t i = 0; i < unit.size(); ++i) {
    const auto c = static_cast<unsigned char>(unit[i]);
    if (i + 1 < unit.size()) {
      const auto next = static_cast<unsigned char>(unit[i + 1]);
      if ((c == 0xC2 && next == 0xB5) || (c == 0xCE && next == 0xBC)) {
        out.push_back('u');
        ++i;
        continue;
      }
    }
    out.push_back(lower(unit[i]));
  }
  return out;
}

}  // namespace

std::string_view trim(std::string_view text) {
  std::size_t b = 0, e = text.size();
  while (b < e && (text[b] == ' ' || text[b] == '\t' || text[b] == '\r' || text[b] == '"')) ++b;
  while (e > b && (text[e - 1] == ' ' || text[e - 1] == '\t' || text[e - 1] == '\r' || text[e - 1] == '"')) --e;
  return text.substr(b, e - b);
}

Dimension dimension_of(LogQuantity quantity) {
  switch (quantity) {
    case LogQuantity::time: return Dimension::time;
    case LogQuantity::normal_force:
    case LogQuantity::tangential_force: return Dimension::force;
    case LogQuantity::normal_disp:
    case LogQuantity::tangential_disp: return Dimension::length;
    case LogQuantity::phase: return Dimension::none;
  }
  return Dimension::none;
}

const char* canonical_unit(LogQuantity quantity) {
  switch (dimension_of(quantity)) {
    case Dimension::time: return "s";
    case Dimension::force: return "N";
    case Dimension::length: return "um";
    case Dimension::none: return "";
  }
  return "";
}

const char* known_units(Dimension dimension) {
  switch (dimension) {
    case Dimension::time: return "s, ms, min";
    case Dimension::force: return "N, mN, kN, uN";
    case Dimension::length: return "m, mm, um, \xC2\xB5m, nm";
    case Dimension::none: return "none";
  }
  return "";
}

std::string normalise_name(std::string_view name) {
  std::string out;
  out.reserve(name.size());
  bool pending_space = false;
  for (char c : trim(name)) {
    if (c == '_' || c == '-' || c == ' ' || c == '\t') {
      pending_space = !out.empty();
      continue;
    }
    if (pending_space) out.push_back(' ');
    pending_space = false;
    out.push_back(lower(c));
  }
  return out;
}

std::optional<LogQuantity> quantity_for_alias(std::string_view normalised_name) {
  for (const auto& alias : kAliases)
    if (alias.name == normalised_name) return alias.quantity;
  return std::nullopt;
}

std::optional<double> unit_to_si(Dimension dimension, std::string_view unit) {
  const std::string folded = fold_unit(trim(unit));
  for (const auto& u : kUnits)
    if (u.dimension == dimension && u.name == folded) return u.to_si;
  return std::nullopt;
}

HeaderField split_header_field(std::string_view field) {
  field = trim(field);
  HeaderField out{field, {}, false};
  if (field.empty()) return out;
  const char close = field.back();
  const char open = close == ')' ? '(' : close == ']' ? '[' : '\0';
  if (open == '\0') return out;
  const std::size_t at = field.rfind(open);
  if (at == std::string_view::npos) return out;
  out.name = trim(field.substr(0, at));
  out.unit = trim(field.substr(at + 1, field.size() - at - 2));
  out.bracketed = true;
  return out;
}

std::optional<SuffixMatch> match_alias_with_unit_suffix(std::string_view normalised_name) {
  const std::size_t space = normalised_name.rfind(' ');
  if (space == std::string_view::npos) return std::nullopt;
  const auto quantity = quantity_for_alias(normalised_name.substr(0, space));
  if (!quantity) return std::nullopt;
  const std::string_view unit = normalised_name.substr(space + 1);
  if (!unit_to_si(dimension_of(*quantity), unit)) return std::nullopt;
  return SuffixMatch{*quantity, std::string(unit)};
}

std::optional<SuffixMatch> match_alias_with_unknown_suffix(std::string_view normalised_name) {
  // Longest alias first: "normal force x" is normal_force, not a name starting with "normal".
  for (std::size_t space = normalised_name.rfind(' '); space != std::string_view::npos && space > 0;
       space = normalised_name.rfind(' ', space - 1)) {
    const auto quantity = quantity_for_alias(normalised_name.substr(0, space));
    if (!quantity || *quantity == LogQuantity::phase) continue;
    const std::string_view unit = normalised_name.substr(space + 1);
    if (unit_to_si(dimension_of(*quantity), unit)) return std::nullopt;  // a known unit: not a miss
    return SuffixMatch{*quantity, std::string(unit)};
  }
  return std::nullopt;
}

std::string echo(std::string_view text) {
  std::size_t cut = text.size();
  if (cut > kEchoBytes) {
    cut = kEchoBytes;
    // Back off continuation bytes (10xxxxxx) so no UTF-8 character is split.
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
  }
  std::string out;
  for (char c : text.substr(0, cut)) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte != 0x7F) out.push_back(c);
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else out += "\\x" + std::string{"0123456789ABCDEF"[byte >> 4], "0123456789ABCDEF"[byte & 0xF]};
  }
  if (cut < text.size()) out += "\xE2\x80\xA6";  // U+2026 HORIZONTAL ELLIPSIS
  return out;
}

}  // namespace graincal::log_detail
