#pragma once
// Periodic, deformable cell: the boundary of the packing (no walls).
//   h = [a b c]  columns are the edge vectors, origin at 0; a point x has fractional
//   coordinates s = h⁻¹ x, the cell is s ∈ [0,1)³.
//   ḣ = L h      L is the imposed homogeneous velocity gradient; the affine (streaming)
//                velocity of a point is L x. Particle velocities are stored as the
//                fluctuation u = v − L x (SLLOD convention), so the relative velocity at a
//                contact is u_j − u_i + L (x_j − x_i): an imposed strain increment loads the
//                tangential springs (a positions-only remap would not).
// The cell may be triclinic. Minimum-image pairs are found through the plane spacings
// d_k = V / |h_i × h_j| (the distance between opposite faces).
// Reference: Evans & Morriss (2008) Statistical Mechanics of Nonequilibrium Liquids §6.3
// (SLLOD); Allen & Tildesley (2017) Computer Simulation of Liquids §1.5 (periodic cells).
#include <Eigen/Core>

namespace graincal::dem {

struct PeriodicCell {
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();  // edge vectors as columns, m
  Eigen::Matrix3d velocity_gradient = Eigen::Matrix3d::Zero();  // L, 1/s: ḣ = L h

  static PeriodicCell cuboid(double Lx_m, double Ly_m, double Lz_m);
  double volume() const;                    // m³, det h
  Eigen::Vector3d plane_spacing() const;    // m, distance between opposite faces
  Eigen::Vector3d to_fractional(const Eigen::Vector3d& x) const;
  Eigen::Vector3d wrap(const Eigen::Vector3d& x) const;  // into s ∈ [0,1)³
  // Throws std::invalid_argument naming what is wrong (det h ≤ 0, non-finite entries).
  void validate() const;
};

}  // namespace graincal::dem
