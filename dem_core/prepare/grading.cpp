#include "dem_core/prepare/grading.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace graincal::dem {

formats::GradingTable uniform_grading(double d_min_m, double d_max_m) {
  formats::GradingTable t;
  t.size_m = {d_min_m, d_max_m};
  t.percent_passing = {0.0, 100.0};
  t.source = "uniform grading";
  formats::validate_grading_table(t);
  return t;
}

formats::GradingTable default_grading() { return uniform_grading(1.18e-3, 2.36e-3); }

std::vector<double> sample_diameters(const formats::GradingTable& t, std::size_t n,
                                     std::uint64_t seed) {
  formats::validate_grading_table(t);
  if (n == 0) throw std::invalid_argument("sample_diameters: at least one grain expected");
  // Number weight of each sieve interval: (w/Δd) ∫ d⁻³ dd = (w/Δd)(d_a⁻² − d_b⁻²)/2.
  const std::size_t k_n = t.size_m.size() - 1;
  std::vector<double> weight(k_n), cum(k_n + 1, 0.0);
  for (std::size_t k = 0; k < k_n; ++k) {
    const double a = t.size_m[k], b = t.size_m[k + 1];
    const double w = (t.percent_passing[k + 1] - t.percent_passing[k]) / 100.0;
    weight[k] = w / (b - a) * 0.5 * (1.0 / (a * a) - 1.0 / (b * b));
    cum[k + 1] = cum[k] + weight[k];
  }
  std::vector<double> d(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double q = (static_cast<double>(i) + 0.5) / static_cast<double>(n) * cum.back();
    std::size_t k = std::upper_bound(cum.begin(), cum.end(), q) - cum.begin() - 1;
    k = std::min(k, k_n - 1);
    while (weight[k] == 0 && k + 1 < k_n) ++k;
    const double a = t.size_m[k], b = t.size_m[k + 1];
    const double u = weight[k] > 0 ? (q - cum[k]) / weight[k] : 0.5;
    // Inverse of the d⁻² cumulative inside the interval.
    const double inv2 = 1.0 / (a * a) - u * (1.0 / (a * a) - 1.0 / (b * b));
    d[i] = 1.0 / std::sqrt(inv2);
  }
  std::mt19937_64 rng(seed);
  std::shuffle(d.begin(), d.end(), rng);
  return d;
}

double percent_passing(const std::vector<double>& diameters_m, double d_m) {
  double below = 0, all = 0;
  for (double d : diameters_m) {
    const double m = d * d * d;
    all += m;
    if (d <= d_m) below += m;
  }
  return all > 0 ? 100.0 * below / all : 0.0;
}

}  // namespace graincal::dem
