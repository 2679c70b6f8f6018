#include "data_formats/lammps/lammps_writer.hpp"

#include "data_formats/text/text_output.hpp"
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace graincal::formats {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("LAMMPS deck: " + what);
}

}  // namespace

void write_lammps_data(const std::string& path, const DemState& s, bool zero_velocities,
                       const std::string& title) {
  s.check_shapes();
  const LammpsBox box = lammps_box_from_cell(s.cell_m);
  auto out = open_for_writing(path);
  const std::size_t n = s.particles();
  out << "LAMMPS data file: " << title << " (written by GrainCal, SI units)\n\n"
      << n << " atoms\n1 atom types\n\n"
      << "0 " << exact_decimal(box.lx) << " xlo xhi\n"
      << "0 " << exact_decimal(box.ly) << " ylo yhi\n"
      << "0 " << exact_decimal(box.lz) << " zlo zhi\n";
  if (box.triclinic()) out << exact_decimal(box.xy) << " " << exact_decimal(box.xz) << " " << exact_decimal(box.yz) << " xy xz yz\n";
  out << "\nAtoms # sphere\n\n";
  for (std::size_t i = 0; i < n; ++i) {
    const std::array<double, 3> x = box.wrap(box.rotate(&s.position_m[3 * i]));
    out << i + 1 << " 1 " << exact_decimal(2 * s.radius_m[i]) << " " << exact_decimal(s.density_kg_m3[i]) << " "
        << exact_decimal(x[0]) << " " << exact_decimal(x[1]) << " " << exact_decimal(x[2]) << "\n";
  }
  out << "\nVelocities\n\n";
  const auto& L = s.strain_rate_1_s;
  for (std::size_t i = 0; i < n; ++i) {
    std::array<double, 3> v{0, 0, 0}, w{0, 0, 0};
    if (!zero_velocities) {
      const double* x = &s.position_m[3 * i];
      double full[3];
      for (int r = 0; r < 3; ++r)
        full[r] = s.velocity_m_s[3 * i + r] + L[3 * r] * x[0] + L[3 * r + 1] * x[1] + L[3 * r + 2] * x[2];
      v = box.rotate(full);
      w = box.rotate(&s.spin_rad_s[3 * i]);
    }
    out << i + 1 << " " << exact_decimal(v[0]) << " " << exact_decimal(v[1]) << " " << exact_decimal(v[2]) << " " << exact_decimal(w[0])
        << " " << exact_decimal(w[1]) << " " << exact_decimal(w[2]) << "\n";
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

void write_lammps_dump_frame(std::ostream& out, const LammpsFrame& f) {
  if (!f.position_m || !f.radius_m) throw std::invalid_argument("LAMMPS dump: positions and radii required");
  const std::size_t n = f.radius_m->size();
  if (f.position_m->size() != 3 * n || (f.velocity_m_s && f.velocity_m_s->size() != 3 * n) ||
      (f.force_N && f.force_N->size() != 3 * n))
    throw std::invalid_argument("LAMMPS dump: arrays must hold 3 values per particle");
  const LammpsBox box = lammps_box_from_cell(f.cell_m);
  out << "ITEM: TIMESTEP\n" << f.step << "\nITEM: NUMBER OF ATOMS\n" << n << "\n";
  if (box.triclinic()) {
    // Bounding box of the tilted cell, as LAMMPS writes it (manual, dump: triclinic).
    const double xlo = std::min({0.0, box.xy, box.xz, box.xy + box.xz});
    const double xhi = box.lx + std::max({0.0, box.xy, box.xz, box.xy + box.xz});
    const double ylo = std::min(0.0, box.yz), yhi = box.ly + std::max(0.0, box.yz);
    out << "ITEM: BOX BOUNDS xy xz yz pp pp pp\n"
        << exact_decimal(xlo) << " " << exact_decimal(xhi) << " " << exact_decimal(box.xy) << "\n"
        << exact_decimal(ylo) << " " << exact_decimal(yhi) << " " << exact_decimal(box.xz) << "\n"
        << "0 " << exact_decimal(box.lz) << " " << exact_decimal(box.yz) << "\n";
  } else {
    out << "ITEM: BOX BOUNDS pp pp pp\n0 " << exact_decimal(box.lx) << "\n0 " << exact_decimal(box.ly) << "\n0 "
        << exact_decimal(box.lz) << "\n";
  }
  out << "ITEM: ATOMS id radius x y z vx vy vz fx fy fz\n";
  const double zero[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const auto x = box.wrap(box.rotate(&(*f.position_m)[3 * i]));
    const auto v = box.rotate(f.velocity_m_s ? &(*f.velocity_m_s)[3 * i] : zero);
    const auto F = box.rotate(f.force_N ? &(*f.force_N)[3 * i] : zero);
    out << i + 1 << " " << exact_decimal((*f.radius_m)[i]);
    for (const auto* a : {&x, &v, &F})
      for (double c : *a) out << " " << exact_decimal(c);
    out << "\n";
  }
}

void write_lammps_input(const std::string& path, const LammpsDeck& d) {
  require(d.E_Pa > 0, "E_Pa must be > 0");
  require(d.poisson > -1 && d.poisson < 0.5, "poisson must lie in (-1, 0.5)");
  require(d.mu >= 0, "mu must be >= 0");
  require(d.restitution > 0 && d.restitution <= 1, "restitution must lie in (0, 1]");
  require(d.dt_s > 0, "dt_s must be > 0");
  require(d.skin_m > 0, "skin_m must be > 0");
  const std::uint64_t thermo = d.thermo_every ? d.thermo_every : std::max<std::uint64_t>(d.steps, 1);
  auto out = open_for_writing(path);
  out << "# Written by GrainCal (graincal dem export-lammps): the same contact law and time step\n"
      << "# as the GrainCal run, in a fixed periodic box. Run: lmp -in " << path.substr(path.find_last_of('/') + 1) << "\n"
      << "units           si\n"
      << "atom_style      sphere\n"
      << "atom_modify     map array\n"
      << "boundary        p p p\n"
      << "comm_modify     vel yes\n"
      << "newton          off\n"
      << "box             tilt large\n"
      << "read_data       " << d.data_file << "\n"
      << "pair_style      granular\n"
      << "pair_coeff      * * hertz/material " << exact_decimal(d.E_Pa) << " " << exact_decimal(d.restitution) << " "
      << exact_decimal(d.poisson) << " tangential mindlin NULL 1.0 " << exact_decimal(d.mu) << " damping tsuji\n"
      << "neighbor        " << exact_decimal(d.skin_m) << " bin\n"
      << "neigh_modify    delay 0 every 1 check yes\n"
      << "timestep        " << exact_decimal(d.dt_s) << "\n"
      << "compute         cn all contact/atom\n"
      << "compute         zsum all reduce sum c_cn\n"
      << "variable        Z equal c_zsum/atoms\n"
      << "compute         ppair all pressure NULL pair\n"
      << "variable        ppair equal c_ppair\n"
      << "thermo_style    custom step atoms press v_ppair pxx pyy pzz pxy pxz pyz v_Z ke cpu\n"
      << "thermo_modify   format float %.10g\n"
      << "thermo          " << thermo << "\n"
      << "fix             1 all nve/sphere\n";
  if (d.dump_every)
    out << "dump            1 all custom " << d.dump_every << " " << d.dump_file
        << " id radius x y z vx vy vz fx fy fz\n";
  out << "run             " << d.steps << "\n";
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace graincal::formats
