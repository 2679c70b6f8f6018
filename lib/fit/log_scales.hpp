#pragma once
// The scales a log carries in itself, from which the fits and the diagnosis derive every
// starting point, bound, step and threshold: so that the same test written in other units
// (force × 10^k, displacement × 10^m) gives the same fit, scaled, and the same verdicts,
// whatever instrument wrote it (a bench load cell in newtons, a nanoindenter in µN and nm).
//   force_span_N, disp_span_m: max − min of the normal force / displacement readings
//   duration_s:                time from the first row to the last
//   resolution of each channel: declared in the metadata (force_resolution_N,
//   disp_resolution_um; a caller's value wins over both), else inferred from the lattice of
//   the readings (the step every change of reading is a whole multiple of), else
//   `continuous` (the readings show no lattice: the noise floor alone limits them).
// Noise floors are per fit window (lib/fit/noise_floor.hpp); they use these resolutions.
#include <optional>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal::fit {

struct SensorResolution {
  enum class Source { declared, inferred, continuous };
  double step = 0;  // SI; 0 when continuous
  Source source = Source::continuous;
  std::string metadata_key;  // where a declared value would go (force_resolution_N, disp_resolution_um)
  const char* source_name() const {
    return source == Source::declared ? "declared" : source == Source::inferred ? "inferred" : "continuous";
  }
};

struct LogScales {
  double force_span_N = 0, disp_span_m = 0, duration_s = 0;
  double tangential_force_span_N = 0, tangential_disp_span_m = 0;
  SensorResolution force_resolution, disp_resolution;  // normal channels; the tangential
  // channels of a bench share the sensors' kind: the tangential ones are inferred separately
  SensorResolution tangential_force_resolution, tangential_disp_resolution;
};

// The step of the lattice the readings lie on: at least 95 % of the nonzero changes
// between consecutive readings (ignoring changes below 1e-9 of the span, which are
// rounding in a unit conversion) are whole multiples of it; the largest such step that is
// the smallest change or a whole fraction of it (down to 1/20). nullopt when there is none
// (continuous readings) or too few changes to tell (fewer than 10). The step is written to
// 6 significant digits, as a decimal lattice is (0.02 N, not 0.019999...).
std::optional<double> infer_lattice_step(const std::vector<double>& readings);

// caller_force_N / caller_disp_m: a caller's resolutions (NormalFitSettings), winning over
// the metadata; they are reported as declared.
LogScales log_scales(const ApparatusLog& log, std::optional<double> caller_force_N = std::nullopt,
                     std::optional<double> caller_disp_m = std::nullopt);

// One line for a fit's output: "0.02 N (inferred from the readings' lattice)".
std::string describe(const SensorResolution& r, const char* unit);

}  // namespace graincal::fit
