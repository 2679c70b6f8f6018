#include "dem_core/neighbor/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

namespace graincal::dem {

BinGrid bin_particles(const PeriodicCell& cell, const double* x, const double* y,
                      const double* z, std::size_t n, double r_cut) {
  BinGrid g;
  const Eigen::Vector3d d = cell.plane_spacing();
  for (int k = 0; k < 3; ++k) {
    g.n[k] = int(std::floor(d[k] / r_cut));
    if (g.n[k] < 3)
      throw std::invalid_argument(
          "neighbour list: the periodic cell is " + std::to_string(d[k]) +
          " m thick along edge " + std::to_string(k) + ", less than 3 x the neighbour cutoff " +
          std::to_string(r_cut) + " m (2 r_max + skin); use a larger cell");
  }
  const Eigen::Matrix3d hinv = cell.h.inverse();
  g.bin_of.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d s = hinv * Eigen::Vector3d(x[i], y[i], z[i]);
    int b[3];
    for (int k = 0; k < 3; ++k) b[k] = std::clamp(int(std::floor(s[k] * g.n[k])), 0, g.n[k] - 1);
    g.bin_of[i] = std::uint32_t(b[0] + g.n[0] * (b[1] + g.n[1] * b[2]));
  }
  return g;
}

std::vector<std::uint32_t> spatial_order(const BinGrid& grid) {
  std::vector<std::uint32_t> start(grid.count() + 1, 0);
  for (auto b : grid.bin_of) ++start[b + 1];
  for (int b = 0; b < grid.count(); ++b) start[b + 1] += start[b];
  std::vector<std::uint32_t> order(grid.bin_of.size());
  for (std::size_t i = 0; i < grid.bin_of.size(); ++i) order[start[grid.bin_of[i]]++] = std::uint32_t(i);
  return order;
}

void build_half_list(const PeriodicCell& cell, const BinGrid& grid, const double* x,
                     const double* y, const double* z, const double* radius, std::size_t n,
                     double skin, NeighbourList& list) {
  const int nb = grid.count();
  std::vector<std::uint32_t> start(nb + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++start[grid.bin_of[i] + 1];
  for (int b = 0; b < nb; ++b) start[b + 1] += start[b];
  for (std::size_t i = 1; i < n; ++i)
    if (grid.bin_of[i] < grid.bin_of[i - 1])
      throw std::logic_error("build_half_list: particles are not sorted by bin");

  Eigen::Vector3d shift[27];
  for (std::uint32_t c = 0; c < 27; ++c) shift[c] = cell.h * image_shift_multiplier(c);

  list.begin.assign(n + 1, 0);
  list.j.clear();
  list.image.clear();
  list.j.reserve(n * 8);
  list.image.reserve(n * 8);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> row;
  const int n0 = grid.n[0], n1 = grid.n[1], n2 = grid.n[2];
  for (std::size_t i = 0; i < n; ++i) {
    list.begin[i] = std::uint32_t(list.j.size());
    row.clear();
    const int b = int(grid.bin_of[i]);
    const int b0 = b % n0, b1 = b / n0 % n1, b2 = b / (n0 * n1);
    for (int d2 = -1; d2 <= 1; ++d2) {
      int c2 = b2 + d2, m2 = 0;
      if (c2 < 0) { c2 += n2; m2 = -1; } else if (c2 >= n2) { c2 -= n2; m2 = 1; }
      for (int d1 = -1; d1 <= 1; ++d1) {
        int c1 = b1 + d1, m1 = 0;
        if (c1 < 0) { c1 += n1; m1 = -1; } else if (c1 >= n1) { c1 -= n1; m1 = 1; }
        for (int d0 = -1; d0 <= 1; ++d0) {
          int c0 = b0 + d0, m0 = 0;
          if (c0 < 0) { c0 += n0; m0 = -1; } else if (c0 >= n0) { c0 -= n0; m0 = 1; }
          const std::uint32_t code = std::uint32_t((m0 + 1) + 3 * (m1 + 1) + 9 * (m2 + 1));
          const Eigen::Vector3d& sh = shift[code];
          const int cb = c0 + n0 * (c1 + n1 * c2);
          if (m2 < 0) continue;  // listed from the partner's row (listed_from_row)
          for (std::uint32_t j = m2 > 0 ? start[cb] : std::max<std::uint32_t>(start[cb], std::uint32_t(i + 1));
               j < start[cb + 1]; ++j) {
            if (j == i) continue;
            const double dx = x[j] + sh[0] - x[i], dy = y[j] + sh[1] - y[i],
                         dz = z[j] + sh[2] - z[i];
            const double rc = radius[i] + radius[j] + skin;
            if (dx * dx + dy * dy + dz * dz < rc * rc)
              row.emplace_back(j, code);
          }
        }
      }
    }
    std::sort(row.begin(), row.end());  // partners in memory order: cache-friendly scatter
    for (const auto& [j, code] : row) {
      list.j.push_back(j);
      list.image.push_back(code);
    }
  }
  list.begin[n] = std::uint32_t(list.j.size());
  list.state.assign(list.j.size(), PairHistory{});
}

}  // namespace graincal::dem
