#pragma once
// A loose, non-overlapping "gas" of spheres in a cubic periodic cell: the start of every
// sample. Random sequential insertion (uniform positions, rejected on overlap with any
// earlier sphere, periodic images included) at a low solid fraction, largest spheres
// first so the insertion never stalls. Reproducible from the seed.
// Reference: Widom (1966) J. Chem. Phys. 44, 3888 (random sequential addition); the
// jamming limit of RSA spheres is φ ≈ 0.38, so φ ≤ 0.30 is always reachable quickly.
#include <cstdint>
#include <vector>

#include "dem_core/system.hpp"

namespace graincal::dem {

struct LooseGas {
  PeriodicCell cell;
  Particles particles;  // radius, x/y/z set; velocities zero; material 0
};

// Throws std::invalid_argument if φ is not in (0, 0.3] or diameters are not positive,
// std::runtime_error if a sphere cannot be placed after many tries.
LooseGas make_loose_gas(const std::vector<double>& diameters_m, double solid_fraction,
                        std::uint64_t seed);

}  // namespace graincal::dem
