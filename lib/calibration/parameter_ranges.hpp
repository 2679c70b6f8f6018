#pragma once
// From a set of fit / diagnosis results (their JSON values, handed in; no files read here)
// to the DEM parameters and their ranges across grains.
//
//  - E: the normal tests' E_Pa (a diagnosis' parameters_after wins over a fit of the same
//    log). Across grains: mean, sample std, quartiles (GSL, linear interpolation), and
//    std_measurement = rms of the fits' standard errors. The per-particle distribution's
//    std is the between-grain part, √max(0, s² − s_meas²) (the fits' own error removed);
//    truncation at mean ∓ `truncation_sigmas`·std (floored above 0). One grain: fixed E.
//  - μ: the tangential tests' mu, same statistics; the DEM μ is their mean.
//  - k_t ratio, per tangential log: Mindlin's no-slip stiffness of a smooth Hertz contact
//    carrying the log's normal force N is 8 G* a with a = (3 N R* / (4 E*))^{1/3}
//    (lib/laws/hertz.hpp inverted at F = N; E*, G*, R* from lib/laws/contact_geometry.hpp),
//    and ratio = k_t0,fit / (8 G* a). E is that grain pair's normal fit when one has the
//    same radii, else the mean E (said in `E_source`). Its standard error combines k_t0's
//    and E's: 8 G* a ∝ E^{2/3}, so (σ_r/r)² = (σ_kt/kt)² + (2/3 · σ_E/E)². Across logs the
//    inverse-variance mean (error: the larger of the propagated one and the logs' scatter/√n);
//    the file carries it only when its 95 % interval excludes 1
//    ("the data show one"), otherwise kt_ratio = 1 (Mindlin as is) and the range is kept.
//  - roughness: when a diagnosis lists asperity_layer among effects_found, the mean
//    plastic_offset_m (and crush/soft-start force when given) of the normal results.
// Reference: Johnson, K.L. (1985) Contact Mechanics, §4.2 and §7.2; Mindlin (1949).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data_formats/params/dem_params.hpp"

namespace graincal::calibration {

struct RangeInput {
  std::string file;    // where the JSON came from (for provenance and messages)
  std::string sha256;  // of its bytes
  nlohmann::json document;
};

struct RangeSettings {
  double density_kg_m3 = 2650.0;       // not measured by the apparatus: stated in notes
  std::optional<double> poisson;       // overrides the logs' Poisson's ratio
  double restitution = 0.5;
  double local_damping = 0.0;
  std::optional<double> mu_prep;
  std::optional<formats::ModulusDistribution::Kind> E_kind;  // default: lognormal (n ≥ 2)
  double truncation_sigmas = 2.0;
  std::uint64_t seed = 1;
};

// One tangential log's stiffness ratio and the numbers it came from.
struct StiffnessRatio {
  std::string file;
  double kt0_N_per_m = 0, kt0_stderr = 0;
  double normal_force_N = 0, R_star_m = 0, E_Pa = 0, E_stderr = 0, poisson = 0;
  double contact_radius_m = 0, G_star_Pa = 0, mindlin_kt_N_per_m = 0;
  double ratio = 0, ratio_stderr = 0;
  std::string E_source;
};

struct ParameterRanges {
  formats::DemParams params;
  std::vector<StiffnessRatio> stiffness_ratios;
  std::optional<double> kt_ratio_measured, kt_ratio_measured_stderr;
  std::vector<std::string> warnings;  // inputs skipped and why
};

// Statistics of values (with their standard errors, may be empty) across grains.
formats::RangeSummary summarize(std::vector<double> values, const std::vector<double>& stderrs);

// k_t0 / (8 G* a) for a Hertz contact of two grains of one material carrying N.
double mindlin_stiffness_ratio(double kt0_N_per_m, double normal_force_N, double R1_m, double R2_m,
                               double E_Pa, double poisson, StiffnessRatio* detail = nullptr);

// Throws std::invalid_argument when no input gives E or μ, naming what is missing.
ParameterRanges derive_parameter_ranges(const std::vector<RangeInput>& inputs, const RangeSettings& settings);

// Young's moduli for n particles drawn from the distribution (GSL mt19937 from its seed,
// so the same file gives the same draws everywhere); truncation by rejection.
std::vector<double> draw_moduli(const formats::ModulusDistribution& distribution, std::size_t n);

// μ for n draws: normal about `mean` with the between-test spread of the tangential tests
// (√max(0, std² − std_measurement²): the fits' own error removed, as for E), truncated at
// ±truncation_sigmas of it and above 0; the same GSL generator and seed rule as draw_moduli.
// Fewer than two tests, or no spread left: every draw is `mean`.
std::vector<double> draw_friction(const formats::RangeSummary& mu_range, double mean, double truncation_sigmas,
                                  std::uint64_t seed, std::size_t n);
// The between-test standard deviation draw_friction uses.
double between_test_std(const formats::RangeSummary& range);

}  // namespace graincal::calibration
