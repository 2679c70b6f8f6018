#pragma once
// One recipe for a DEM sample and one place that builds it. `graincal dem prepare`,
// `graincal gmax --params` and the pipeline's sample stage all go through here, so one
// parameter file gives the same sample whichever command prepares it: the same material
// (E, or E drawn per sphere from the file's distribution), friction (μ_prep while the
// sample is made, μ after), damping and normal contact law.
//
// What a recipe holds is what the engine uses. What a parameter file says that the engine
// does not use is listed in `notes` (printed by the commands), never dropped silently.
#include <cstdint>
#include <string>
#include <vector>

#include "data_formats/params/dem_params.hpp"
#include "data_formats/state/grading_table.hpp"
#include "dem_core/system.hpp"

namespace graincal::dem {

struct SampleRecipe {
  std::size_t particles = 1000;
  std::uint64_t seed = 1;  // the grading shuffle and the loose gas
  formats::GradingTable grading;  // empty rows: dem::default_grading()
  double initial_solid_fraction = 0.3;
  double E_Pa = 50e9;  // every sphere, or the mean of particle_E_Pa
  std::vector<double> particle_E_Pa;  // one per sphere (an E distribution); empty: E_Pa for all
  double poisson = 0.12, density_kg_m3 = 2650.0;
  double mu = 0.23;       // the test friction
  double mu_prep = 0.23;  // the friction while the sample is prepared
  EngineSettings engine;  // threads, damping, normal law
  double local_damping = 0.0;  // the file's PFC α, recorded in the state for later stages
  std::vector<std::string> notes;  // what of the parameter file the engine does not use, and why
};

// The recipe a parameter file describes, for `particles` spheres from `seed`. The E
// distribution is drawn per sphere from the file's own seed (lib/calibration draw_moduli),
// so the same file gives the same moduli in every command. Throws std::invalid_argument
// when the file asks for what the engine cannot do, saying what and what to change.
SampleRecipe sample_recipe_from_params(const formats::DemParams& params, std::size_t particles,
                                       std::uint64_t seed, int threads);

// Throws std::invalid_argument naming the setting that is out of range.
void validate(const SampleRecipe& recipe);

// The recipe's loose gas as a System at μ_prep, ready for compress_isotropic.
System prepare_sample(const SampleRecipe& recipe);

// `system` continued at friction μ through a checkpoint (same bits as a restart from a
// file). base_step/base_time_s are the counters the state keeps; they are advanced to the
// checkpoint's.
void switch_friction(System& system, double mu, int threads, std::uint64_t& base_step, double& base_time_s);

}  // namespace graincal::dem
