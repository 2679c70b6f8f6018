#pragma once
// Verlet half list over cell bins, for a periodic (possibly triclinic) cell.
//   Bins are a regular grid in FRACTIONAL coordinates with n_k = ⌊d_k / r_cut⌋ bins along
//   edge k (d_k the cell's plane spacing), so two points in non-adjacent bins are farther
//   apart than r_cut; n_k ≥ 3 makes the 27-bin stencil visit each image of a partner once.
//   A pair (i, j) with image n ∈ {−1,0,1}³ is kept once (Newton's third law) when
//   |x_j + h n − x_i| < r_i + r_j + skin; n is stored as an image code so that the shift h n
//   follows the deforming cell between rebuilds. Which row keeps it (listed_from_row):
//   across the periodic boundary of the third cell vector (n₂ ≠ 0) the row that sees its
//   partner at n₂ = +1 — the top layer of bins lists the bottom layer —, otherwise the lower
//   row (j > i). Rows are sorted by bin with the third index slowest, so the threads'
//   contiguous row ranges are slabs along the third vector: with j > i everywhere, the
//   first slab would also reach the last one and only the first thread would read another
//   thread's rows (at both of its faces), while the last thread paid for both; this way
//   every thread reads its neighbour's rows at one face.
// Reference: Allen & Tildesley (2017) Computer Simulation of Liquids §5.3 (Verlet lists,
// cell structures).
#include <cstdint>
#include <vector>

#include "dem_core/cell/periodic_cell.hpp"

namespace graincal::dem {

// Per-pair state: only the tangential spring ξ (displacement of j relative to i at the
// contact, m), kept with the pair so the hot loop never looks anything up. The pair constants
// (R*, m*, E*, G*, μ, damping) are derived in the loop from per-particle data and the
// materials (24 B per pair instead of 72: the list of a 50k-sphere packing stays in cache).
struct PairHistory {
  double xi[3];
};

// Hot part: partner and image code; bit 31 of `image` flags a live tangential history.
struct NeighbourList {
  static constexpr std::uint32_t kLive = 1u << 31;
  std::vector<std::uint32_t> begin;  // CSR by i, size n+1
  std::vector<std::uint32_t> j;
  std::vector<std::uint32_t> image;  // (n0+1) + 3 (n1+1) + 9 (n2+1)  | kLive
  std::vector<PairHistory> state;
  std::size_t size() const { return j.size(); }
};

// The rule above, for row i, partner j and image code c (n₂ = c / 9 − 1).
inline bool listed_from_row(std::size_t i, std::size_t j, std::uint32_t code) {
  const int n2 = int(code / 9) - 1;
  return n2 == 0 ? j > i : n2 > 0 && j != i;
}

inline Eigen::Vector3d image_shift_multiplier(std::uint32_t code) {
  return Eigen::Vector3d(double(int(code % 3) - 1), double(int(code / 3 % 3) - 1),
                         double(int(code / 9) - 1));
}

struct BinGrid {
  int n[3] = {0, 0, 0};
  std::vector<std::uint32_t> bin_of;  // per particle
  int count() const { return n[0] * n[1] * n[2]; }
};

// Bins every particle (positions must lie in the cell, s ∈ [0,1)³). Throws
// std::invalid_argument when the cell is thinner than 3 r_cut along some direction.
BinGrid bin_particles(const PeriodicCell& cell, const double* x, const double* y,
                      const double* z, std::size_t n, double r_cut);

// Permutation `order` (new index → old index) that sorts particles by bin (stable).
std::vector<std::uint32_t> spatial_order(const BinGrid& grid);

// Half list of particles already sorted by bin (`grid` built on the sorted positions).
// History is left zero; the caller transfers it.
void build_half_list(const PeriodicCell& cell, const BinGrid& grid, const double* x,
                     const double* y, const double* z, const double* radius, std::size_t n,
                     double skin, NeighbourList& list);

}  // namespace graincal::dem
