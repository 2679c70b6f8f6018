#pragma once
// Writes an ApparatusLog as docs/formats/apparatus-log.md describes: the canonical
// form (`# graincal-log: 1` metadata lines, then time_s,normal_disp_um,normal_force_N,
// tangential_disp_um,tangential_force_N[,phase], LF), and on request two bench variants
//   semicolon:   metadata lines, apparatus-software column names in mm and mN, decimal
//                comma, `;` delimiter, CRLF (like tests/data/bench/LBS-N02.csv)
//   tab_sidecar: tab-separated canonical columns, no metadata lines; the metadata goes to
//                a sidecar LOG.meta.toml beside it (like LBS-N03.csv + LBS-N03.meta.toml)
// Numbers: a reading is printed with as many decimals as its sensor's resolution needs
// (metadata force_resolution_N / disp_resolution_um), else in the shortest form that
// reads back to the same double. Same log, same bytes.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal {

enum class LogVariant { canonical, semicolon, tab_sidecar };
const char* to_string(LogVariant variant);                                // "canonical", "semicolon", "tab-sidecar"
std::optional<LogVariant> log_variant_from_string(std::string_view name);  // accepts tab_sidecar too

struct LogWriteOptions {
  LogVariant variant = LogVariant::canonical;
  bool phase_column = false;  // write log.phases per row; they must cover every row
};

struct FormattedLog {
  std::string log;                     // the log file's bytes
  std::optional<std::string> sidecar;  // tab_sidecar: the .meta.toml's bytes
};

// Throws std::invalid_argument when the log cannot be written as asked (columns of
// different lengths, a metadata value with a line break, phases not covering the rows).
FormattedLog format_apparatus_log(const ApparatusLog& log, const LogWriteOptions& options = {});

// X.csv -> X.meta.toml (the name the bench uses and the reader looks for).
std::filesystem::path sidecar_path_for(const std::filesystem::path& log_path);

// Writes the log (and its sidecar) through a temporary file renamed into place;
// returns the paths written. Throws std::runtime_error naming the path on I/O failure.
std::vector<std::filesystem::path> write_apparatus_log(const ApparatusLog& log, const std::filesystem::path& path,
                                                       const LogWriteOptions& options = {});

}  // namespace graincal
