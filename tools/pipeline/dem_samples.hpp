#pragma once
// The pipeline's sample-scale stage: DEM samples at the target pressures (the embedded
// engine, one sample loaded in stages p′_1 < p′_2 < …, as a laboratory sample is), each
// frozen as a contact network (lib/pipeline/network_stiffness.hpp) whose linear-response
// G_max is then evaluated for any contact law — smooth Hertz–Mindlin or rough Hertz — at
// the forces the engine found (force-matched: statics fixes the forces at p′).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lib/pipeline/network_stiffness.hpp"

namespace graincal::pipeline_tool {

struct SampleSettings {
  std::size_t particles = 1000;
  std::vector<double> pressures_Pa;
  double E_Pa = 70e9, poisson = 0.12, mu = 0.25, density_kg_m3 = 2650.0;
  std::uint64_t seed = 1;
  int threads = 0;
  double inertial_number = 8e-4;
  long max_steps = 3'000'000;
  double gas_strain_per_step = 1e-5;
  std::filesystem::path psd;  // empty: default grading
};

struct SampleAtPressure {
  double p_target_Pa = 0;
  nlohmann::json report;  // the compression report (converged, p, e, Z, steps, ...)
  double void_ratio = 0;
  pipeline::ContactNetwork network;
  std::vector<double> tangential_force_N;  // |f_t| per contact (k_t ξ of the engine)
  double E_engine_Pa = 0, poisson = 0;
};

// Prepares the samples; `done(k, sample)` is called after each pressure (the caller
// commits it) and `resume(k)` may return an already-prepared state file to continue from
// (so a killed run resumes at the pressure where it stopped). state_dir holds the
// checkpoint of each pressure. progress(fraction, note) for the progress line.
std::vector<SampleAtPressure> prepare_samples(
    const SampleSettings& settings, const std::filesystem::path& state_dir,
    const std::function<std::optional<SampleAtPressure>(std::size_t k)>& cached,
    const std::function<void(std::size_t k, const SampleAtPressure&)>& done,
    const std::function<void(double fraction, const std::string& note)>& progress);

nlohmann::json network_to_json(const SampleAtPressure& s);
SampleAtPressure network_from_json(const nlohmann::json& j);

}  // namespace graincal::pipeline_tool
