#pragma once
// What `graincal pipeline` found, and how it is written: DIR/pipeline.json (every number),
// DIR/plots/*.png with a *.json of its numbers beside each, and DIR/index.html.
#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data_formats/params/dem_params.hpp"
#include "lib/calibration/gmax_calibration.hpp"
#include "lib/calibration/parameter_ranges.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "lib/pipeline/contact_stiffness.hpp"
#include "lib/pipeline/gmax_target.hpp"
#include "tools/pipeline/dem_samples.hpp"

namespace graincal::pipeline_tool {

struct LogResult {
  std::string name, sha256, test;
  nlohmann::json fit, diagnosis;
  std::optional<fit::NormalFitResult> normal;          // present when fitted in this run
  std::optional<fit::TangentialFitResult> tangential;
};

struct PipelineResults {
  std::string config_file;
  std::filesystem::path out_dir;
  std::map<std::string, std::string> stages;  // name → "ran" | "skipped"
  std::vector<LogResult> logs;
  // Logs a stage gave no result: {"log", "stage" (fit | diagnose), "reason"}. Any makes the
  // run exit 1, as `graincal fit` and `diagnose` do for a rejected log.
  nlohmann::json rejected = nlohmann::json::array();
  formats::DemParams params;
  calibration::ParameterRanges ranges;
  std::size_t particles = 0;
  double dem_seconds = 0;
  std::vector<SampleAtPressure> samples;
  pipeline::GmaxTarget target;
  pipeline::StiffnessParameters smooth_parameters, rough_parameters;
  pipeline::GmaxComparison smooth, smooth_E_only, rough_measured;
  std::optional<pipeline::GmaxComparison> rough;
  calibration::GmaxCalibrationResult calibration, smooth_E_only_calibration;
  bool loop_available = false;
  std::string loop_unavailable_reason;
  bool asperity_found_by_diagnosis = false;
  double asperity_offset_m = 0, asperity_force_N = 0;
  std::vector<double> trace_mean_force_N, trace_kn_ratio;
  std::array<double, 2> E_bounds{0, 0};
  std::string E_bounds_source;
  int gmax_evaluations = 0;
  std::string band_mode;
  int band_draws = 0;
  formats::ModulusDistribution band_E_distribution;
  std::vector<double> band_low_Pa, band_high_Pa, band_median_Pa;
  std::vector<std::vector<double>> band_G_draws_Pa;  // [pressure][draw]
  std::string band_mu_mode = "off";                  // "per_sample" | "off"
  std::string band_mu_note;                          // why μ is not drawn, when it is not
  double band_mu_std = 0;                            // between-test std of μ
  std::vector<double> band_mu;                       // μ of each draw
  int band_not_ready = 0;                            // re-equilibrated band samples that missed a criterion
  nlohmann::json cross_check = nlohmann::json::array();
  // roughness mapping check: reversible part of each normal test's asperity layer
  nlohmann::json reversibility = nlohmann::json::array();
  double reversible_fraction = 0;  // mean over the usable normal tests (NaN: none)
  std::optional<pipeline::GmaxComparison> rough_reversible;
  pipeline::StiffnessParameters rough_reversible_parameters;
  calibration::GmaxCalibrationResult E_free_calibration;
  // the loop closed in the dynamic DEM: samples prepared with the calibrated rough law
  std::vector<SampleAtPressure> rough_samples;
  std::string rough_dem_start;
  std::string calibrated_params_file;  // relative to out_dir; empty when the loop did not run  // "prepared" (re-equilibrated smooth samples) | "gas"
  std::optional<pipeline::GmaxComparison> rough_dynamic;
  double rough_dem_seconds = 0;  // E over 0.5..3x: what the target wants  // network G vs dem_core/gmax linear response
};

// Why a fit or diagnosis document gives no result, "" when it gives one. A combined test's
// fit has no top-level "usable": each of its sections must be usable.
std::string unusable_reason(const nlohmann::json& doc);
// Logs with neither a usable fit nor a usable diagnosis: params.toml has nothing of them.
std::vector<std::string> left_out_of_params(const PipelineResults& r);

nlohmann::json results_json(const PipelineResults& r);
// Writes pipeline.json, the plots and index.html into r.out_dir.
void write_results(const PipelineResults& r);

}  // namespace graincal::pipeline_tool
