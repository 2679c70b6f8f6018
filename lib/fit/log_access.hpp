#pragma once
// Small helpers the fits share for reading what they need out of an ApparatusLog:
// resolutions from metadata, phases (the log's or inferred), geometry.
#include <optional>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/fit/log_scales.hpp"
#include "lib/fit/noise_floor.hpp"
#include "lib/laws/contact_geometry.hpp"

namespace graincal::fit {

// Metadata value as a number, or nullopt when absent or not a number.
std::optional<double> metadata_number(const ApparatusLog& log, const std::string& key);

// The log's phases, or segment_phases() when it has none.
std::vector<Phase> phases_of(const ApparatusLog& log, double force_resolution_N, double disp_resolution_m);

// Throws std::invalid_argument naming the log and the missing key.
ContactGeometry geometry_of(const ApparatusLog& log);

// The first loading branch of a normal test, rows [begin, end): the first load phase that
// carries the force to half the log's peak (a first load phase that barely touches is not
// the test), with the load and hold phases just before it (an instrument that slows its
// loading reads as holds inside one branch). It ends where that load phase ends: a pause
// near the top and the load after it are not the virgin curve.
struct LoadingBranch {
  std::size_t begin = 0, end = 0;
  bool found = false;
};
LoadingBranch first_loading_branch(const std::vector<Phase>& phases, const std::vector<double>& force_N);

// Baseline and noise from the rows out of contact before the branch: the approach phases
// before it when they hold at least 10 rows, else every row before the branch; a log that
// starts in contact (fewer than 10 such rows) from the scatter along the branch, its
// baseline the instrument's own zero (lib/fit/noise_floor.hpp). σ's are floored at
// resolution/√12 and at 1e-9 of the channel's span (a channel with neither lattice nor
// scatter keeps finite weights). rows_begin/rows_end receive the rows used out of contact
// (equal when none).
NoiseFloor branch_noise_floor(const ApparatusLog& log, const std::vector<Phase>& phases, const LoadingBranch& branch,
                              const LogScales& scales, std::size_t* rows_begin, std::size_t* rows_end);

}  // namespace graincal::fit
