#pragma once
// LAMMPS' restricted triclinic box from a general periodic cell h = [a b c] (edge vectors
// as columns, origin 0). LAMMPS wants a = (lx,0,0), b = (xy,ly,0), c = (xz,yz,lz); any
// right-handed cell is rotated onto that form by an orthonormal Q (x_lammps = Q x):
//   lx = |a|, xy = b·â, ly = |â × b|, xz = c·â, yz = (b·c − xy xz)/ly, lz = √(|c|² − xz² − yz²)
// Reference: LAMMPS manual, Howto triclinic (general triclinic → restricted).
#include <array>

namespace graincal::formats {

struct LammpsBox {
  double lx = 0, ly = 0, lz = 0, xy = 0, xz = 0, yz = 0;
  std::array<double, 9> rotation{};  // Q, row-major: x_lammps = Q x
  bool triclinic() const { return xy != 0 || xz != 0 || yz != 0; }
  std::array<double, 3> rotate(const double* x) const;
  // Wraps a rotated point into [0,lx)×[0,ly)×[0,lz) of the restricted box.
  std::array<double, 3> wrap(std::array<double, 3> x) const;
};

// cell_m: row-major 3×3 with edge vectors as columns. Throws if det ≤ 0.
LammpsBox lammps_box_from_cell(const std::array<double, 9>& cell_m);

}  // namespace graincal::formats
