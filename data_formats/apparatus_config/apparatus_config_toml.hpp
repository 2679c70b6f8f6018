#pragma once
// Reads a simulate-apparatus CONFIG.toml (toml++) into virtual-apparatus Configs.
//
// The file's top level is one Config: keys `test`, `seed`, `sample_rate_Hz`,
// `max_duration_s`, `name`, `variant` and the tables [pair] [normal] [tangential] [grain]
// [effects] [disturbances] [noise], each key named as its field in
// virtual_apparatus_config.hpp. Optional [[run]] entries (same keys) each make one log,
// overriding the top level key by key; without [[run]] the top level is the one run.
// A run's seed is its own `seed` key, else the top-level seed + its index (0, 1, ...).
//
// Every error is one line `FILE:LINE:COLUMN: KEY: what is wrong; what was expected`
// (an unknown key, a value of the wrong type, a value validate() rejects).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "data_formats/apparatus_config/virtual_apparatus_config.hpp"
#include "data_formats/log/log_writer.hpp"

namespace graincal::apparatus {

struct ConfigReadError : std::runtime_error {
  ConfigReadError(std::string file, std::size_t line, std::size_t column, std::string key, const std::string& message);
  std::string file;
  std::size_t line = 0, column = 0;
  std::string key;      // dotted key, e.g. "run[2].grain.mu"; empty for a TOML syntax error
  std::string message;  // the part after "FILE:LINE:COLUMN: "
};

struct ConfigRun {
  std::string name;                   // file stem of the log: `name`, else pair.specimen
  std::optional<LogVariant> variant;  // `variant`: canonical | semicolon | tab-sidecar
  Config config;
  std::size_t line = 0;               // where the run is declared (its [[run]] header, or 1)
};

// seed_override: replaces every run's seed by seed_override + index (the CLI's --seed).
std::vector<ConfigRun> parse_apparatus_config(std::string_view text, const std::string& source_name,
                                              std::optional<std::uint64_t> seed_override = std::nullopt);
std::vector<ConfigRun> read_apparatus_config(const std::filesystem::path& path,
                                             std::optional<std::uint64_t> seed_override = std::nullopt);

}  // namespace graincal::apparatus
