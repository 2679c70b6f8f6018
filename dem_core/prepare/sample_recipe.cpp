#include "dem_core/prepare/sample_recipe.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "dem_core/prepare/contact_change.hpp"
#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "lib/calibration/parameter_ranges.hpp"

namespace graincal::dem {

namespace {

// Materials are indexed by a 16-bit id per sphere (dem_core/particles.hpp).
constexpr std::size_t kMaxMaterials = std::numeric_limits<std::uint16_t>::max();

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// The file's [normal] law through its registry row (lib/laws/normal_law_registry.hpp).
NormalLawSettings normal_law_of(const formats::DemParams& p) {
  return normal_law_settings(p.normal.law, formats::normal_law_values(p.normal));
}

std::vector<std::string> unused_parts(const formats::DemParams& p) {
  std::vector<std::string> notes;
  if (p.tangential.kt_ratio != 1.0)
    notes.push_back("tangential.kt_ratio " + number(p.tangential.kt_ratio) +
                    " is not used: the engine's k_t is Mindlin's 8 G* a");
  if (p.roughness && p.normal.law == "hertz")
    notes.push_back("[roughness] (the grain tests' asperity layer) is not used: the engine's normal law is smooth "
                    "Hertz unless [normal] law = \"rough_hertz\" is given");
  return notes;
}

}  // namespace

SampleRecipe sample_recipe_from_params(const formats::DemParams& p, std::size_t particles, std::uint64_t seed,
                                       int threads) {
  SampleRecipe r;
  r.particles = particles;
  r.seed = seed;
  r.E_Pa = p.E.mean_Pa;
  r.poisson = p.poisson;
  r.density_kg_m3 = p.density_kg_m3;
  r.mu = p.mu;
  r.mu_prep = p.mu_prep.value_or(p.mu);
  r.engine.threads = threads;
  r.engine.restitution = p.damping.restitution;
  r.engine.tangential_damping_ratio = p.damping.tangential_ratio;
  r.engine.normal_law = normal_law_of(p);
  r.local_damping = p.damping.local;
  if (!p.E.is_fixed()) {
    if (particles > kMaxMaterials)
      throw std::invalid_argument("the parameter file's E distribution needs one material per sphere, and the engine "
                                  "holds at most " + std::to_string(kMaxMaterials) + " materials: use at most " +
                                  std::to_string(kMaxMaterials) + " particles, or a fixed E ([material] E_Pa = value)");
    r.particle_E_Pa = calibration::draw_moduli(p.E, particles);
  }
  r.notes = unused_parts(p);
  r.notes.insert(r.notes.begin(), p.warnings.begin(), p.warnings.end());
  return r;
}

void validate(const SampleRecipe& r) {
  const auto positive = [](double v) { return v > 0 && std::isfinite(v); };
  if (r.particles < 2) throw std::invalid_argument("sample: at least 2 particles are needed, got " + std::to_string(r.particles));
  if (!positive(r.E_Pa)) throw std::invalid_argument("sample: E_Pa must be > 0 and finite, got " + number(r.E_Pa));
  if (!r.particle_E_Pa.empty() && r.particle_E_Pa.size() != r.particles)
    throw std::invalid_argument("sample: " + std::to_string(r.particle_E_Pa.size()) + " per-sphere moduli for " +
                                std::to_string(r.particles) + " spheres");
  if (!(r.poisson > -1 && r.poisson < 0.5)) throw std::invalid_argument("sample: poisson must be in (-1, 0.5), got " + number(r.poisson));
  if (!positive(r.density_kg_m3)) throw std::invalid_argument("sample: density_kg_m3 must be > 0, got " + number(r.density_kg_m3));
  if (!(r.mu >= 0 && std::isfinite(r.mu)) || !(r.mu_prep >= 0 && std::isfinite(r.mu_prep)))
    throw std::invalid_argument("sample: mu and mu_prep must be >= 0 and finite, got " + number(r.mu) + " and " + number(r.mu_prep));
  if (!(r.initial_solid_fraction > 0 && r.initial_solid_fraction < 0.6))
    throw std::invalid_argument("sample: initial solid fraction must be in (0, 0.6) for a loose gas, got " +
                                number(r.initial_solid_fraction));
  if (r.engine.threads < 0) throw std::invalid_argument("sample: threads must be >= 0 (0: all), got " + std::to_string(r.engine.threads));
  validate(r.engine.normal_law);
}

System prepare_sample(const SampleRecipe& r) {
  validate(r);
  const formats::GradingTable grading = r.grading.size_m.empty() ? default_grading() : r.grading;
  const auto diameters = sample_diameters(grading, r.particles, r.seed);
  LooseGas gas = make_loose_gas(diameters, r.initial_solid_fraction, r.seed);
  std::vector<Material> materials{Material{r.E_Pa, r.poisson, r.mu_prep, r.density_kg_m3}};
  if (!r.particle_E_Pa.empty()) {
    materials.clear();
    for (std::size_t i = 0; i < r.particles; ++i) {
      materials.push_back(Material{r.particle_E_Pa[i], r.poisson, r.mu_prep, r.density_kg_m3});
      gas.particles.material[i] = static_cast<std::uint16_t>(i);
    }
  }
  return System(gas.cell, std::move(gas.particles), std::move(materials), r.engine);
}

void switch_friction(System& system, double mu, int threads, std::uint64_t& base_step, double& base_time_s) {
  formats::DemState st = checkpoint_state(system, base_step, base_time_s);
  apply_contact_change(st, ContactChange{std::nullopt, std::nullopt, mu});
  base_step = st.step;
  base_time_s = st.time_s;
  system = system_from_state(st, threads);
}

}  // namespace graincal::dem
