#pragma once
// Infers the phases of an apparatus run from which arm moves and in which direction,
// for logs without a phase column: approach (normal arm moving, force at its baseline),
// load / hold / unload (normal arm advancing / still / retracting in contact), and
// shear legs (tangential arm moving at about constant normal force; direction +1 in
// the sense of the first leg, -1 after a reversal). Robust to noise and to the
// sensors' resolution (0.02 N, 0.01 um) by judging motion over windows, not samples, and
// to what real logs carry: a force ripple, force-held holds, a record that starts in
// contact, an indentation column, stepped loading, pop-ins, a displacement that falls as
// the load rises, a clock that restarts (docs/formats/apparatus-log.md, section 5).
#include <cstddef>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal {

struct SegmentationSettings {
  double force_resolution_N = 0.02;  // load cell resolution (metadata force_resolution_N wins)
  double disp_resolution_m = 0.01e-6;  // displacement sensor (metadata disp_resolution_um wins)
  std::size_t min_phase_rows = 5;      // shorter runs are merged into their neighbours
};

std::vector<Phase> segment_phases(const ApparatusLog& log, const SegmentationSettings& settings = {});

// A displacement burst at about constant load inside a loading phase (a pop-in): the
// rows [begin, end) over which the displacement jumped, by size_m, at force_N.
struct PopIn {
  std::size_t begin = 0, end = 0;
  double size_m = 0.0;
  double force_N = 0.0;
};

// The phases and what the segmentation had to assume to find them, in the log's own
// scales: its force noise, the slow fluctuation of the force before contact (ripple,
// servo oscillation), where the baseline came from, a displacement column read with
// its sign reversed, a time column that restarts. `warnings` says each in words.
struct SegmentationReport {
  std::vector<Phase> phases;
  std::vector<std::string> warnings;
  std::vector<PopIn> pop_ins;
  double force_noise_N = 0.0;           // per-sample noise of the force reading
  double force_band_N = 0.0;            // half-width of the out-of-contact force band (noise + slow fluctuation)
  double force_baseline_N = 0.0;        // out-of-contact force level the contact is judged against
  std::string baseline_source;          // where force_baseline_N came from, in words
  bool starts_in_contact = false;       // no approach: the baseline is not measured, the contact point is extrapolated
  std::size_t contact_row = 0;          // first row taken as in contact
  bool normal_disp_reversed = false;    // the normal displacement fell as the load rose: read with its sign reversed
  std::size_t time_restarts = 0;        // rows where time went backwards
  std::vector<double> monotone_time_s;  // time with each restart continued at the median sample interval
};

SegmentationReport segment_phases_with_report(const ApparatusLog& log, const SegmentationSettings& settings = {});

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
