#include "lib/pipeline/asperity_reversibility.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace graincal::pipeline {

namespace {

// Median displacement of the rows in [begin, end) whose force lies within band of F.
double median_disp_at(const ApparatusLog& log, std::size_t begin, std::size_t end, double F, double band,
                      std::size_t* rows) {
  std::vector<double> x;
  for (std::size_t i = begin; i < end; ++i)
    if (std::abs(log.normal_force_N[i] - F) <= band) x.push_back(log.normal_disp_m[i]);
  *rows = x.size();
  if (x.empty()) return NAN;
  std::nth_element(x.begin(), x.begin() + long(x.size() / 2), x.end());
  return x[x.size() / 2];
}

}  // namespace

AsperityReversibility measure_asperity_reversibility(const ApparatusLog& log, double delta0, double F_y) {
  AsperityReversibility r;
  if (!(delta0 > 0) || !(F_y > 0)) {
    r.note = "no asperity layer fitted (plastic_offset_m or soft_start_force_N missing or not positive)";
    return r;
  }
  const std::size_t n = std::min(log.normal_force_N.size(), log.normal_disp_m.size());
  if (n < 10) {
    r.note = "too few rows";
    return r;
  }
  // the first loading ends at the largest force; the unloading is what follows it
  const std::size_t peak = std::size_t(std::max_element(log.normal_force_N.begin(), log.normal_force_N.begin() + long(n)) -
                                       log.normal_force_N.begin());
  r.max_force_N = log.normal_force_N[peak];
  r.reference_force_N = F_y;
  if (!(r.max_force_N > 3.0 * F_y)) {
    r.note = "the test does not load past 3 F_y: the layer is not crushed far enough to tell";
    return r;
  }
  std::size_t unload_end = n;
  for (std::size_t i = peak; i < n; ++i)
    if (log.normal_force_N[i] < 0.2 * F_y) { unload_end = i; break; }
  const double band = std::max(0.1 * F_y, 0.01);
  const double x_load = median_disp_at(log, 0, peak, F_y, band, &r.load_rows);
  const double x_unload = median_disp_at(log, peak, unload_end, F_y, band, &r.unload_rows);
  if (r.load_rows < 3 || r.unload_rows < 3) {
    r.note = "fewer than 3 rows near F_y on the loading or the unloading branch (no unloading in the log?)";
    return r;
  }
  r.hysteresis_m = x_unload - x_load;
  r.hysteresis_if_plastic_m = delta0 * (std::exp(-1.0) - std::exp(-r.max_force_N / F_y));
  r.reversible_fraction = 1.0 - r.hysteresis_m / r.hysteresis_if_plastic_m;
  r.usable = true;
  r.note = "median displacement within " + std::to_string(band).substr(0, 5) +
           " N of F_y on the first loading and on the unloading that follows it";
  return r;
}

}  // namespace graincal::pipeline
