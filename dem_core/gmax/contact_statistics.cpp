#include "dem_core/gmax/contact_statistics.hpp"

#include <algorithm>
#include <cmath>

namespace graincal::dem {

namespace {
double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double pos = q * double(sorted.size() - 1);
  const std::size_t i = std::size_t(std::floor(pos));
  const double f = pos - double(i);
  return i + 1 < sorted.size() ? sorted[i] * (1 - f) + sorted[i + 1] * f : sorted[i];
}
}  // namespace

ContactStatistics contact_statistics(const ContactNetwork& net, int bins) {
  ContactStatistics s;
  s.contacts = net.contacts.size();
  if (net.contacts.empty() || bins < 1) return s;
  std::vector<double> ratio;
  s.kn_min_N_m = net.contacts.front().kn;
  s.kn_max_N_m = s.kn_min_N_m;
  std::size_t near = 0;
  for (const auto& c : net.contacts) {
    s.kn_mean_N_m += c.kn / double(s.contacts);
    s.kn_min_N_m = std::min(s.kn_min_N_m, c.kn);
    s.kn_max_N_m = std::max(s.kn_max_N_m, c.kn);
    const double r = c.fn > 0 ? c.ft.norm() / c.fn : 0.0;
    ratio.push_back(r);
    near += c.mu > 0 && r >= 0.99 * c.mu;
  }
  s.near_limit_fraction = double(near) / double(s.contacts);
  std::sort(ratio.begin(), ratio.end());
  for (int k = 0; k < 5; ++k) s.ft_fn_quartiles[k] = quantile(ratio, 0.25 * k);
  const double lo = std::log(s.kn_min_N_m), hi = std::log(s.kn_max_N_m) + 1e-12;
  s.kn_counts.assign(std::size_t(bins), 0);
  for (int b = 0; b <= bins; ++b) s.kn_bin_edges_N_m.push_back(std::exp(lo + (hi - lo) * b / bins));
  for (const auto& c : net.contacts) {
    int b = int((std::log(c.kn) - lo) / (hi - lo) * bins);
    b = std::clamp(b, 0, bins - 1);
    ++s.kn_counts[std::size_t(b)];
  }
  return s;
}

}  // namespace graincal::dem
