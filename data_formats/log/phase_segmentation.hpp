#pragma once
// Infers the phases of an apparatus run from which arm moves and in which direction,
// for logs without a phase column: approach (normal arm moving, force at its baseline),
// load / hold / unload (normal arm advancing / still / retracting in contact), and
// shear legs (tangential arm moving at about constant normal force; direction +1 in
// the sense of the first leg, -1 after a reversal). Robust to noise and to the
// sensors' resolution (0.02 N, 0.01 um) by judging motion over windows, not samples.
#include <cstddef>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal {

struct SegmentationSettings {
  double force_resolution_N = 0.02;  // load cell resolution (metadata force_resolution_N wins)
  double disp_resolution_m = 0.01e-6;  // displacement sensor (metadata disp_resolution_um wins)
  std::size_t min_phase_rows = 5;      // shorter runs are merged into their neighbours
};

std::vector<Phase> segment_phases(const ApparatusLog& log, const SegmentationSettings& settings = {});

// Splits rows [begin, end) of a shear run into legs by the direction the tangential
// arm moves (raw sign of its motion in the log's axis); used for phase columns, which
// name `shear` but not the leg.
std::vector<Phase> split_shear_legs(const ApparatusLog& log, std::size_t begin, std::size_t end,
                                    const SegmentationSettings& settings = {});

// Makes shear directions relative to the first shear leg (+1 = its sense, -1 = reversed).
void orient_shear_legs(std::vector<Phase>& phases);

// Per-row kind and direction from a list of phases (rows outside any phase: unclassified).
std::vector<PhaseKind> phase_kind_per_row(const std::vector<Phase>& phases, std::size_t rows);

}  // namespace graincal
