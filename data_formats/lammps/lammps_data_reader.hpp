#pragma once
// Reads a LAMMPS data file of spheres back into a DemState — what `write_data` of LAMMPS
// (atom_style sphere) and LIGGGHTS (atom_style granular) writes, and what the GrainCal
// YADE script writes after its relaxation, so the three engines' relaxed packings can be
// measured by GrainCal's own linear response on exactly the state the engine probed.
//
// Layout (LAMMPS manual, read_data): a header of "N atoms", "K atom types",
// "xlo xhi", "ylo yhi", "zlo zhi" and optionally "xy xz yz" lines, then sections;
// "Atoms" lines are  id type diameter density x y z [ix iy iz]  and "Velocities" lines
//  id vx vy vz wx wy wz. Other sections (Masses, Pair Coeffs, …) are skipped.
// The box becomes the cell h = [a b c] with a = (lx,0,0), b = (xy,ly,0), c = (xz,yz,lz) and
// origin (xlo,ylo,zlo); positions are kept as written (wrapped; image flags are not needed
// by a periodic engine). Particles are returned in id order. No contact history: a data
// file has none, so every contact of the returned state starts with a zero spring.
// Errors name the file, line and column and what was expected.
#include <cstdint>
#include <string>
#include <vector>

#include "data_formats/state/dem_state.hpp"

namespace graincal::formats {

struct LammpsData {
  DemState state;               // positions, radii, densities, velocities, spins, cell
  std::vector<int> type;        // N atom types (1-based), id order
  std::vector<std::int64_t> id; // N ids, ascending
  int atom_types = 0;
};

LammpsData read_lammps_data(const std::string& path);

}  // namespace graincal::formats
