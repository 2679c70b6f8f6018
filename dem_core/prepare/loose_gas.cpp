#include "dem_core/prepare/loose_gas.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <stdexcept>

namespace graincal::dem {

LooseGas make_loose_gas(const std::vector<double>& d, double phi, std::uint64_t seed) {
  if (!(phi > 0 && phi <= 0.3))
    throw std::invalid_argument("loose gas: solid fraction must lie in (0, 0.3], got " +
                                std::to_string(phi));
  if (d.empty()) throw std::invalid_argument("loose gas: no diameters");
  double vs = 0, dmax = 0;
  for (double di : d) {
    if (!(di > 0)) throw std::invalid_argument("loose gas: diameters must be positive");
    vs += std::numbers::pi / 6 * di * di * di;
    dmax = std::max(dmax, di);
  }
  const double L = std::cbrt(vs / phi);
  if (L < 3 * dmax)
    throw std::invalid_argument("loose gas: too few spheres for a periodic cell (edge " +
                                std::to_string(L / dmax) + " × d_max, at least 3 needed)");
  // Insertion order: largest first (indices keep the caller's order in the output).
  std::vector<std::size_t> order(d.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return d[a] > d[b]; });

  const int nb = std::max(1, static_cast<int>(std::floor(L / dmax)));  // bin ≥ d_max
  const double bw = L / nb;
  std::vector<std::vector<std::size_t>> bins(static_cast<std::size_t>(nb) * nb * nb);
  const auto bin_index = [&](int a, int b, int c) {
    a = (a % nb + nb) % nb; b = (b % nb + nb) % nb; c = (c % nb + nb) % nb;
    return (static_cast<std::size_t>(a) * nb + b) * nb + c;
  };
  LooseGas gas;
  gas.cell = PeriodicCell::cuboid(L, L, L);
  Particles& p = gas.particles;
  p.resize(d.size());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, L);
  for (std::size_t k : order) {
    const double r = d[k] / 2;
    bool placed = false;
    for (int attempt = 0; attempt < 100000 && !placed; ++attempt) {
      const double x[3] = {u(rng), u(rng), u(rng)};
      const int b[3] = {static_cast<int>(x[0] / bw), static_cast<int>(x[1] / bw),
                        static_cast<int>(x[2] / bw)};
      bool overlap = false;
      for (int i = -1; i <= 1 && !overlap; ++i)
        for (int j = -1; j <= 1 && !overlap; ++j)
          for (int l = -1; l <= 1 && !overlap; ++l)
            for (std::size_t q : bins[bin_index(b[0] + i, b[1] + j, b[2] + l)]) {
              double s2 = 0;
              const double xq[3] = {p.x[q], p.y[q], p.z[q]};
              for (int c = 0; c < 3; ++c) {
                double dx = x[c] - xq[c];
                dx -= L * std::round(dx / L);
                s2 += dx * dx;
              }
              const double rr = r + p.radius[q];
              if (s2 < rr * rr) { overlap = true; break; }
            }
      if (overlap) continue;
      p.x[k] = x[0]; p.y[k] = x[1]; p.z[k] = x[2];
      p.radius[k] = r;
      bins[bin_index(b[0], b[1], b[2])].push_back(k);
      placed = true;
    }
    if (!placed) throw std::runtime_error("loose gas: could not place a sphere without overlap");
  }
  return gas;
}

}  // namespace graincal::dem
