#pragma once
// A small jammed packing for the G_max tests: 300 spheres of the default grading,
// E = 5 GPa (softer than quartz: the steps to p′ scale as √(E/p′); the moduli scale
// as E^{2/3} p′^{1/3}, so nothing the tests check depends on it), μ = 0.23, at 100 kPa.
#include <cmath>
#include <stdexcept>
#include <string>

#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "dem_core/system.hpp"

namespace graincal::dem::gmax_testing {

inline System gmax_test_sample(std::size_t n = 300, double p_Pa = 1.0e5, std::uint64_t seed = 5) {
  const auto d = sample_diameters(default_grading(), n, seed);
  LooseGas g = make_loose_gas(d, 0.3, seed);
  EngineSettings e;
  e.threads = 1;
  System sys(g.cell, std::move(g.particles), {Material{5e9, 0.12, 0.23, 2650.0}}, e);
  CompressionSettings s;
  s.target_pressure_Pa = p_Pa;
  s.inertial_number = 9e-4;
  s.gas_strain_per_step = 3e-5;
  s.max_steps = 300000;
  const CompressionReport r = compress_isotropic(sys, s);
  // The G_max tests need a jammed state at rest near p′ (not the preparation's 0.5% stress
  // criterion, which is the sample-preparation tests' business).
  if (!(std::abs(r.p_Pa - p_Pa) < 0.05 * p_Pa) || !r.creep_ok)
    throw std::runtime_error("gmax test sample not ready: p' " + std::to_string(r.p_Pa) + " Pa, " + r.failure);
  return sys;
}

}  // namespace graincal::dem::gmax_testing
