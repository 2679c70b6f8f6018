#pragma once
// Reads inter-particle apparatus logs (docs/formats/apparatus-log.md) into an
// ApparatusLog in SI units: the canonical form and the bench variants (alias table for
// column names, units in brackets, comma/semicolon/tab, decimal comma, CRLF, BOM), and,
// with a ColumnMapping, foreign exports. Metadata precedence: ReadOptions::metadata
// (command line) > sidecar LOG.meta.toml > `# key: value` lines in the file.
//
// Every rejected file throws LogReadError whose what() is one line
//   FILE:LINE:COLUMN: what was found; what was expected
// (LINE and COLUMN are 1-based; COLUMN counts bytes from the start of the line;
// 0 means "not tied to a line", e.g. a command-line option).
#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal {

struct LogReadError : std::runtime_error {
  LogReadError(std::string file, std::size_t line, std::size_t column, const std::string& message);
  std::string file;
  std::size_t line = 0;
  std::size_t column = 0;
  std::string message;  // the part after "FILE:LINE:COLUMN: "
};

// The quantities a log column can hold.
enum class LogQuantity { time, normal_disp, normal_force, tangential_disp, tangential_force, phase };
const char* to_string(LogQuantity quantity);
std::optional<LogQuantity> log_quantity_from_string(std::string_view name);  // "normal_disp", ...

// Where one quantity is in a foreign file: a column name (matched case-blind against
// the header field with or without its bracketed unit) or a 1-based column index,
// and the unit of its numbers (empty: the unit in the header field, else the canonical one).
struct ColumnSpec {
  std::string name;
  std::size_t index = 0;  // 1-based; 0 = match by name
  std::string unit;
};

// quantity -> column; quantities not named here are still found through the alias table.
struct ColumnMapping {
  std::map<LogQuantity, ColumnSpec> columns;
  // Parses "QUANTITY=NAME[:UNIT]" or "QUANTITY=#INDEX[:UNIT]" (e.g. "normal_disp=Depth:nm",
  // "time=#3:s") and adds it; throws std::invalid_argument saying what is wrong.
  void add(std::string_view spec);
};

struct ReadOptions {
  std::map<std::string, std::string> metadata;  // from the command line: wins over all
  std::optional<ColumnMapping> columns;
  std::size_t skip_lines = 0;  // raw lines skipped before looking for metadata/header
  std::string encoding;        // "" or "utf-8" (default), "latin1" (ISO-8859-1)
  bool infer_phases = true;    // run segment_phases() when there is no phase column
  bool read_sidecar = true;    // read_apparatus_log(): look for LOG.meta.toml
};

// The sidecar beside a log: for X.csv, X.csv.meta.toml or else X.meta.toml; nullopt if none.
std::optional<std::filesystem::path> find_sidecar(const std::filesystem::path& log_path);
// Reads a sidecar TOML table of scalars into key -> value text; throws LogReadError.
std::map<std::string, std::string> read_sidecar(const std::filesystem::path& sidecar_path);

// Reads the file's bytes (source_sha256 = SHA-256 of exactly those bytes) and its sidecar.
ApparatusLog read_apparatus_log(const std::filesystem::path& path, const ReadOptions& options = {});

// Parses bytes already in memory; source_name is used in messages and as source_path.
ApparatusLog parse_apparatus_log(std::string_view bytes, const std::string& source_name,
                                 const ReadOptions& options = {},
                                 const std::map<std::string, std::string>& sidecar = {});

// A missing radius does not reject a log at read time (inspect shows logs without
// radii and warns); zero or negative radii do. Fitting needs both radii: this throws a
// LogReadError naming the metadata line of the bad/missing key (or the header line,
// where `# radius1_mm: ...` would go, when the key is absent everywhere).
void require_radii(const ApparatusLog& log);

}  // namespace graincal
