#pragma once
// CONFIG.toml of `graincal pipeline` (format "graincal-pipeline", version 1). Files only:
// values are checked for range, their physics lives in lib/pipeline.
//
//   format = "graincal-pipeline"          # optional
//   version = 1                           # optional
//   [logs]      files = ["logs/a.csv", ...]   and/or  dirs = ["logs/normal"]  (every *.csv)
//               paths are relative to the CONFIG file's folder
//   [target]    kind = "hardin" | "points",  name = "..." (optional)
//               hardin: A (kPa units), B (of F(e) = (B − e)²/(1 + e)), n
//               points: p_kPa = [...], G_MPa = [...]  (same length, p′ increasing)
//   [dem]       pressures_kPa = [...] (≥ 2, increasing), particles (default 1000),
//               particles_full (default 13000: used with --full), seed (default 1),
//               threads (0: all), density_kg_m3 (default 2650), psd (optional grading
//               table, relative to CONFIG), inertial_number (default 8e-4),
//               max_steps (per stage and attempt, default 3e6), attempts (default 3:
//               a sample that misses the stop criteria is servoed and checked again from
//               where it stands, up to this many times), gas_strain_per_step (default
//               1e-5: strain per step while the loose gas is compressed to 5 % of p′)
//   [calibration]  max_evaluations (default 40), roughness_upper_factor (default 4:
//               roughness bound = factor × the asperity offset the normal tests show),
//               rough_dem (default true: rerun the DEM with the calibrated rough law as the
//               engine's normal law; false keeps the frozen-packing evaluation only — the
//               rough law costs ~8× smooth Hertz per contact-step),
//               rough_dem_start = "prepared" (default: each smooth sample re-equilibrated at
//               its p′ under the rough law — the same fabric, so the change is the law's) |
//               "gas" (a new sample compressed from the loose gas with the rough law)
//   [uncertainty]  draws (default 8; 0 = no band), mode = "per_particle" | "per_sample" (how E
//               is drawn), friction (default true: each draw also draws one μ for the
//               sample and re-equilibrates the smooth samples with it; false: E only)
//
// Errors: PipelineConfigError naming file:line:column, the dotted key and what was expected
// (unknown keys, wrong types, missing required keys, values out of range).
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace graincal::formats {

struct PipelineConfigError : std::runtime_error {
  PipelineConfigError(std::string file, std::size_t line, std::size_t column, std::string key,
                      const std::string& message);
  std::string file;
  std::size_t line = 0, column = 0;
  std::string key;
};

struct PipelineTargetConfig {
  std::string kind = "hardin";
  std::string name;
  double A = 6908.0, B = 2.17, n = 0.5;
  std::vector<double> p_kPa, G_MPa;
};

struct PipelineDemConfig {
  std::vector<double> pressures_kPa;
  std::size_t particles = 1000, particles_full = 13000;
  std::uint64_t seed = 1;
  int threads = 0;
  double density_kg_m3 = 2650.0;
  std::filesystem::path psd;  // empty: the default grading
  double inertial_number = 8e-4;
  long max_steps = 3'000'000;
  int attempts = 3;
  double gas_strain_per_step = 1e-5;  // compression of the loose gas before it jams
};

struct PipelineConfig {
  std::filesystem::path source;       // the CONFIG file
  std::vector<std::filesystem::path> log_files;  // resolved, sorted within each dir
  PipelineTargetConfig target;
  PipelineDemConfig dem;
  int max_evaluations = 40;
  double roughness_upper_factor = 4.0;
  bool rough_dem = true;
  std::string rough_dem_start = "prepared";
  int uncertainty_draws = 8;
  bool uncertainty_friction = true;
  std::string uncertainty_mode = "per_sample";
};

PipelineConfig parse_pipeline_config(const std::string& text, const std::filesystem::path& source);
PipelineConfig read_pipeline_config(const std::filesystem::path& path);

}  // namespace graincal::formats
