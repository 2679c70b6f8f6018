#pragma once
// Command-line options shared by every subcommand that reads apparatus logs (inspect,
// import, fit, diagnose): metadata overrides (they win over sidecar and file) and the
// column mapping for foreign exports.
//   --test KIND  --specimen S  --material M  --radius1-mm R  --radius2-mm R
//   --poisson NU  --normal-force-setpoint-N F  --meta KEY=VALUE (repeatable)
//   --column QUANTITY=NAME[:UNIT] | QUANTITY=#INDEX[:UNIT] (repeatable)
//   --skip-lines N  --encoding utf-8|latin1  --no-sidecar
#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"

namespace graincal::cli {

struct LogOptions {
  std::vector<std::string> meta;     // KEY=VALUE
  std::vector<std::string> columns;  // QUANTITY=NAME[:UNIT]
  std::string test, specimen, material;
  std::string radius1_mm, radius2_mm, poisson, normal_force_setpoint_N;
  std::size_t skip_lines = 0;
  std::string encoding;
  bool no_sidecar = false;

  // The ReadOptions these options ask for; throws std::invalid_argument on a bad
  // --meta or --column value.
  ReadOptions read_options() const;
};

// Adds the options above to `sub` and returns the storage they parse into (kept alive
// by the returned pointer, which the command's action captures).
std::shared_ptr<LogOptions> add_log_options(CLI::App& sub);

}  // namespace graincal::cli
