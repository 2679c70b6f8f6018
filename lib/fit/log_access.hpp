#pragma once
// Small helpers the fits share for reading what they need out of an ApparatusLog:
// resolutions from metadata, phases (the log's or inferred), geometry.
#include <optional>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/laws/contact_geometry.hpp"

namespace graincal::fit {

// Metadata value as a number, or nullopt when absent or not a number.
std::optional<double> metadata_number(const ApparatusLog& log, const std::string& key);

// The log's phases, or segment_phases() when it has none.
std::vector<Phase> phases_of(const ApparatusLog& log, double force_resolution_N, double disp_resolution_m);

// Throws std::invalid_argument naming the log and the missing key.
ContactGeometry geometry_of(const ApparatusLog& log);

}  // namespace graincal::fit
