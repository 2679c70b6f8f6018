#pragma once
// The pipeline's sample-scale stage: DEM samples at the target pressures (the embedded
// engine, one sample loaded in stages p′_1 < p′_2 < …, as a laboratory sample is), each
// frozen as the engine's contact network (dem_core/gmax/contact_network.hpp) whose
// linear-response G_max is then evaluated for any contact law — smooth Hertz–Mindlin or
// rough Hertz — at the forces the engine found (tools/pipeline/sample_gmax.hpp).
// Resume and reproducibility: after each pressure the state is checkpointed
// (state_dir/sample_p<k>.h5, the engine's exact-restart arrays) and the run CONTINUES FROM
// THAT FILE, re-read, whether or not it was interrupted — so a run killed after pressure k
// and resumed gives the same bits as one that was not (same thread count).
// A sample that misses the stop criteria (dem_core/prepare/isotropic_compression.hpp) is
// servoed and checked again from where it stands, up to `attempts` times — as an operator
// re-applies the cell pressure and waits — each attempt with `max_steps` steps.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem_core/contact/normal_law_settings.hpp"
#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/prepare/contact_change.hpp"
#include "dem_core/prepare/sample_recipe.hpp"

namespace graincal::pipeline_tool {

struct SampleSettings {
  dem::SampleRecipe recipe;  // what the sample is made of (dem_core/prepare/sample_recipe.hpp)
  std::vector<double> pressures_Pa;
  double inertial_number = 8e-4;
  long max_steps = 3'000'000;  // per attempt
  int attempts = 1;            // compress_isotropic calls per pressure until ready
  double gas_strain_per_step = 1e-5;
  std::filesystem::path psd;  // the grading file the recipe's grading was read from (empty: default grading)
};

struct SampleAtPressure {
  double p_target_Pa = 0;
  nlohmann::json report;  // the compression report (converged, p, e, Z, steps, attempts, ...)
  double void_ratio = 0;
  dem::ContactNetwork network;             // the engine's, forces and Hertz k_n, k_t as it has them
  std::vector<double> tangential_force_N;  // |f_t| per contact (k_t ξ of the engine, ≤ μ f_n)
  double E_engine_Pa = 0, poisson = 0;
};

// Prepares the samples; `done(k, sample)` is called after each pressure (the caller
// commits it) and `cached(k)` may return an already-prepared result (with its state file
// in state_dir, the run continues from there). progress(fraction, note) for a progress line.
std::vector<SampleAtPressure> prepare_samples(
    const SampleSettings& settings, const std::filesystem::path& state_dir,
    const std::function<std::optional<SampleAtPressure>(std::size_t k)>& cached,
    const std::function<void(std::size_t k, const SampleAtPressure&)>& done,
    const std::function<void(double fraction, const std::string& note)>& progress);

// The samples prepare_samples left in `from_dir`, each re-equilibrated at its own p′ under
// `change` (another normal law, E or μ: dem_core/prepare/contact_change.hpp) with its own
// checkpoint in state_dir. Each pressure starts from the prepared fabric at that pressure, as
// the seed re-equilibrates a prepared sample at a new μ; resume as for prepare_samples.
std::vector<SampleAtPressure> reequilibrate_samples(
    const SampleSettings& settings, const std::filesystem::path& from_dir, const dem::ContactChange& change,
    const std::filesystem::path& state_dir, const std::function<std::optional<SampleAtPressure>(std::size_t k)>& cached,
    const std::function<void(std::size_t k, const SampleAtPressure&)>& done,
    const std::function<void(double fraction, const std::string& note)>& progress);

nlohmann::json network_to_json(const SampleAtPressure& s);
SampleAtPressure network_from_json(const nlohmann::json& j);

}  // namespace graincal::pipeline_tool
