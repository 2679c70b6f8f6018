// Half list over fractional bins against a brute-force search over all 27 images, in a
// triclinic cell and on the smallest grid the bins allow.
#include <gtest/gtest.h>

#include <array>
#include <random>
#include <set>

#include "dem_core/neighbor/neighbor_list.hpp"

using namespace graincal::dem;

namespace {

// Every pair-image within r_i + r_j + skin, found by the binned half list exactly once (in
// the row listed_from_row names), against a brute-force search over all 27 images.
std::array<int, 3> expect_matches_brute_force(const PeriodicCell& cell, std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> x(n), y(n), z(n), r(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = cell.h * Eigen::Vector3d(U(rng), U(rng), U(rng));
    x[i] = p[0]; y[i] = p[1]; z[i] = p[2];
    r[i] = 0.5e-3 + 0.5e-3 * U(rng);
  }
  const double skin = 0.2e-3, rcut = 2 * 1e-3 + skin;
  BinGrid g = bin_particles(cell, x.data(), y.data(), z.data(), n, rcut);
  const auto order = spatial_order(g);
  std::vector<double> xs(n), ys(n), zs(n), rs(n);
  for (std::size_t k = 0; k < n; ++k) {
    xs[k] = x[order[k]]; ys[k] = y[order[k]]; zs[k] = z[order[k]]; rs[k] = r[order[k]];
  }
  g = bin_particles(cell, xs.data(), ys.data(), zs.data(), n, rcut);
  NeighbourList list;
  build_half_list(cell, g, xs.data(), ys.data(), zs.data(), rs.data(), n, skin, list);

  // every pair-image once, as (lower row, higher row, image seen from the lower row)
  std::set<std::tuple<std::size_t, std::size_t, std::uint32_t>> got, want;
  std::size_t across = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t q = list.begin[i]; q < list.begin[i + 1]; ++q) {
      const std::size_t j = list.j[q];
      const std::uint32_t c = list.image[q];
      EXPECT_TRUE(listed_from_row(i, j, c)) << i << " " << j << " " << c;
      if (c / 9 != 1) {
        EXPECT_EQ(c / 9, 2u) << "across the third vector's boundary the row seeing n2 = +1 lists the pair";
        ++across;
      }
      const bool inserted = j > i ? got.insert({i, j, c}).second : got.insert({j, i, 26 - c}).second;
      EXPECT_TRUE(inserted) << "pair-image listed twice: " << i << " " << j << " " << c;
    }
  EXPECT_GT(across, 10u);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      for (std::uint32_t c = 0; c < 27; ++c) {
        const Eigen::Vector3d d = Eigen::Vector3d(xs[j], ys[j], zs[j]) + cell.h * image_shift_multiplier(c) -
                                  Eigen::Vector3d(xs[i], ys[i], zs[i]);
        if (d.norm() < rs[i] + rs[j] + skin) want.insert({i, j, c});
      }
  EXPECT_GT(want.size(), 100u);
  EXPECT_EQ(got, want);
  return {g.n[0], g.n[1], g.n[2]};  // the grid's bins along each vector
}

}  // namespace

TEST(DemNeighborList, MatchesBruteForceInATriclinicCell) {
  PeriodicCell cell;
  cell.h << 12e-3, 3e-3, -2e-3, 0.0, 11e-3, 2.5e-3, 0.0, 0.0, 10e-3;
  expect_matches_brute_force(cell, 300, 17);
}

// The smallest grid, three bins along each vector: the top and bottom layers of bins are
// neighbours only through the periodic boundary, where the top layer's rows keep the pairs.
TEST(DemNeighborList, MatchesBruteForceOnTheSmallestGrid) {
  PeriodicCell cell;
  cell.h << 6.9e-3, 1e-3, 0.0, 0.0, 6.8e-3, 0.5e-3, 0.0, 0.0, 6.7e-3;  // r_cut 2.2 mm: 3 bins each
  EXPECT_EQ(expect_matches_brute_force(cell, 120, 5), (std::array<int, 3>{3, 3, 3}));
}

TEST(DemNeighborList, RefusesACellThinnerThanThreeCutoffs) {
  PeriodicCell cell = PeriodicCell::cuboid(5e-3, 20e-3, 20e-3);
  std::vector<double> x{1e-3}, y{1e-3}, z{1e-3};
  EXPECT_THROW(bin_particles(cell, x.data(), y.data(), z.data(), 1, 2.2e-3), std::invalid_argument);
}
