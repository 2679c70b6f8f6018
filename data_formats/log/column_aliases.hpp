#pragma once
// The alias table that maps the column names the bench software writes to the
// quantities of an ApparatusLog, and the unit table that converts to SI.
// Names are compared after normalising (ASCII lower case; '_', '-' and runs of
// blanks become one space), so `Vertical Load`, `vertical_load` and `VERTICAL-LOAD`
// are one name.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "data_formats/log/log_reader.hpp"

namespace graincal::log_detail {

enum class Dimension { time, force, length, none };

Dimension dimension_of(LogQuantity quantity);
const char* canonical_unit(LogQuantity quantity);  // "s", "N", "um"; "" for phase
const char* known_units(Dimension dimension);       // for messages: "s, ms, min"

// Lower case ASCII; '_', '-' and blank runs -> one space; trimmed.
std::string normalise_name(std::string_view name);

// The quantity a normalised column name (unit already split off) stands for.
std::optional<LogQuantity> quantity_for_alias(std::string_view normalised_name);

// Factor to SI for a unit of the given dimension (case-blind; u, µ (U+00B5) and μ
// (U+03BC) all mean micro); nullopt when the unit is not known.
std::optional<double> unit_to_si(Dimension dimension, std::string_view unit);

// A header field split into name and unit: `Time (s)`, `Time [ms]` -> ("Time", "s");
// a field without brackets gives an empty unit.
struct HeaderField {
  std::string_view name;
  std::string_view unit;
  bool bracketed = false;
};
HeaderField split_header_field(std::string_view field);

// For a field without brackets: a trailing unit token as in the canonical
// `normal_force_N` or `time_ms`. Returns the quantity and the unit when the name is
// "<alias> <unit>" with a known unit of the alias' dimension.
struct SuffixMatch {
  LogQuantity quantity;
  std::string unit;
};
std::optional<SuffixMatch> match_alias_with_unit_suffix(std::string_view normalised_name);

// For a field without brackets whose name is "<alias> <words>" where the words are no unit
// of the alias' dimension (`normal_force_furlongs`): the quantity and those words, so the
// reader can say the unit is unknown instead of ignoring the column (and zero-filling its
// quantity). Phase has no unit and never matches.
std::optional<SuffixMatch> match_alias_with_unknown_suffix(std::string_view normalised_name);

// Text from a file as a message quotes it: at most kEchoBytes bytes (cut at a UTF-8 character
// boundary, then "…"), control bytes written as \r, \t or \xNN, so a 10 MB field or a stray
// CR cannot swamp or break the one-line message.
inline constexpr std::size_t kEchoBytes = 40;
std::string echo(std::string_view text);

std::string_view trim(std::string_view text);

}  // namespace graincal::log_detail
