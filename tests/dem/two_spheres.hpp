#pragma once
// Two spheres on a line along x, in a 20 mm periodic cell: far enough from their images that
// a pair test sees one contact only. Sphere a (id 0) sits at x = 5 mm; they approach each
// other at relative speed v, each at v/2.

#include "dem_core/cell/periodic_cell.hpp"
#include "dem_core/system.hpp"

namespace graincal::dem::pair_setup {

inline constexpr double kTwoSphereCell_m = 20e-3;

inline Particles two_spheres_along_x(double r_a, double r_b, double centre_distance_m, double approach_speed = 0.0) {
  Particles p;
  p.resize(2);
  p.x = {5e-3, 5e-3 + centre_distance_m};
  p.y = {10e-3, 10e-3};
  p.z = {10e-3, 10e-3};
  p.radius = {r_a, r_b};
  p.vx = {0.5 * approach_speed, -0.5 * approach_speed};
  return p;
}

inline PeriodicCell two_sphere_cell() {
  return PeriodicCell::cuboid(kTwoSphereCell_m, kTwoSphereCell_m, kTwoSphereCell_m);
}

}  // namespace graincal::dem::pair_setup
