#pragma once
// ApparatusLog: one inter-particle apparatus run in SI units, as the readers hand it on.
// Sign convention (docs/formats/apparatus-log.md): compression positive; the
// tangential axis is positive in the shearing direction of the first shear leg.
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace graincal {

enum class TestKind { normal, tangential, combined };

enum class PhaseKind { approach, load, hold, unload, shear, unclassified };

const char* to_string(TestKind kind);
const char* to_string(PhaseKind kind);

// A contiguous run of rows [begin, end) that share one phase.
struct Phase {
  PhaseKind kind = PhaseKind::unclassified;
  std::size_t begin = 0;
  std::size_t end = 0;
  int direction = 0;  // shear legs: +1 forward, -1 reversed; 0 otherwise
};

// Where a metadata value came from, so later checks (require_radii) can name it:
// the log's `# key:` line, the sidecar file and line, or the command line (line 0).
struct MetadataOrigin {
  std::string file;
  std::size_t line = 0;
  std::size_t column = 0;
};

struct ApparatusLog {
  std::string source_path;  // as given by the user, for messages
  std::string source_sha256;
  TestKind test = TestKind::normal;
  std::string specimen;
  std::string material;
  std::optional<double> radius1_m;
  std::optional<double> radius2_m;
  std::optional<double> poisson;
  std::optional<double> normal_force_setpoint_N;
  std::map<std::string, std::string> metadata;  // every key as written, carried into results
  std::map<std::string, MetadataOrigin> metadata_origin;  // key -> where its winning value is
  std::size_t header_line = 0;  // 1-based line of the column header (0: not read from a file)

  std::vector<double> time_s;
  std::vector<double> normal_disp_m;
  std::vector<double> normal_force_N;
  std::vector<double> tangential_disp_m;
  std::vector<double> tangential_force_N;

  // From the log's phase column when it has one, otherwise inferred by segment_phases().
  std::vector<Phase> phases;
  bool phases_from_column = false;

  // What the reader assumed rather than read (a unit a column does not name, an arm without
  // columns), one line each as FILE:LINE:COLUMN: text; `inspect` shows them.
  std::vector<std::string> warnings;

  std::size_t rows() const { return time_s.size(); }
};

}  // namespace graincal
