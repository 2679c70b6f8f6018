#pragma once
// Metadata of an apparatus log: merging the three sources (command line > sidecar >
// `# key: value` lines in the file) and reading the typed fields out of the result.
#include <filesystem>
#include <map>
#include <string>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal::log_detail {

struct MetadataValue {
  std::string value;
  MetadataOrigin origin;
  bool from_command_line = false;  // messages then say so (origin.line is 0)
};
using MetadataSource = std::map<std::string, MetadataValue>;

// The sidecar's keys with the line each is on (origin.file = the sidecar's path).
MetadataSource read_sidecar_entries(const std::filesystem::path& sidecar_path);

// Later sources win: merge(file, sidecar, command_line).
MetadataSource merge_metadata(const MetadataSource& file, const MetadataSource& sidecar,
                              const MetadataSource& command_line);

// Fills metadata, metadata_origin and the typed fields (test, specimen, material,
// radius1_m, radius2_m, poisson, normal_force_setpoint_N); throws LogReadError at the
// origin of a value that is not what its key needs (a radius that is not a positive
// length in mm, a test kind that is not normal/tangential/combined, ...).
// Sets `test_given` to whether a `test` key was present.
void apply_metadata(const MetadataSource& merged, ApparatusLog& log, bool& test_given);

}  // namespace graincal::log_detail
