#pragma once
// Files for LAMMPS (and for OVITO/ParaView, which read LAMMPS dumps):
//  - a data file, atom_style sphere ("id type diameter density x y z"), with a restricted
//    triclinic box when the cell is sheared, and a Velocities section (v and ω);
//  - dump frames, `dump custom` layout "id radius x y z vx vy vz fx fy fz";
//  - an input deck that reads the data file and runs N steps of
//      pair_style granular / hertz/material E e ν / tangential mindlin NULL 1.0 μ /
//      damping tsuji
//    at a given time step, in a fixed periodic box (nve/sphere), printing the pair
//    pressure tensor every `thermo_every` steps.
// Mapping (LAMMPS manual, pair_style granular, 29Sep2021): hertz/material takes E and ν
// per type and forms E_eff = [(1−ν_i²)/E_i + (1−ν_j²)/E_j]⁻¹ and F = (4/3) E_eff √(R δ) δ,
// which is GrainCal's E* and Hertz force; `tangential mindlin NULL` sets k_t = 8 G_eff a
// with 1/G_eff = 2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j, i.e. GrainCal's G*. damping
// tsuji takes the restitution coefficient e: η_n = α(e) √(m_eff (4/3) E_eff a), with
// tangential damping x_γ η_n (x_γ = 1.0 here).
// No physics is computed here: positions are rotated into LAMMPS' box frame and written.
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "data_formats/lammps/lammps_box.hpp"
#include "data_formats/state/dem_state.hpp"

namespace graincal::formats {

// Velocities written are velocity_m_s + L x when add_streaming_velocity is set (the state
// stores the fluctuation about the affine field), plain velocity_m_s otherwise.
void write_lammps_data(const std::string& path, const DemState& state, bool zero_velocities,
                       const std::string& title = "GrainCal DEM state");

struct LammpsFrame {
  std::uint64_t step = 0;
  const std::vector<double>* position_m = nullptr;    // 3N
  const std::vector<double>* radius_m = nullptr;      // N
  const std::vector<double>* velocity_m_s = nullptr;  // 3N or null (zeros written)
  const std::vector<double>* force_N = nullptr;       // 3N or null (zeros written)
  std::array<double, 9> cell_m{};
};
// Appends one frame; a file of several frames is an animation in OVITO.
void write_lammps_dump_frame(std::ostream& out, const LammpsFrame& frame);

struct LammpsDeck {
  std::string data_file = "state.data";
  double E_Pa = 0, poisson = 0, mu = 0, restitution = 0.5;
  double dt_s = 0;
  std::uint64_t steps = 0;
  double skin_m = 0;            // neighbour skin; LAMMPS default 'bin'
  std::uint64_t thermo_every = 0;  // 0: steps (first and last lines only)
  std::uint64_t dump_every = 0;    // 0: no dump
  std::string dump_file = "dump.lammpstrj";
};
void write_lammps_input(const std::string& path, const LammpsDeck& deck);

}  // namespace graincal::formats
