#include "lib/fit/loading_verdict.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace graincal::fit {

namespace {

std::string text(double v) {
  char buffer[32];
  const auto written = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::general, 4);
  return std::string(buffer, written.ptr);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + std::ptrdiff_t(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

std::vector<PopIn> find_pop_ins(const std::vector<double>& disp_m, const std::vector<double>& force_N,
                                std::size_t begin, std::size_t end) {
  std::vector<PopIn> found;
  end = std::min({end, disp_m.size(), force_N.size()});
  constexpr std::size_t kHalfWindow = 5;
  if (end < begin + 4 * kHalfWindow) return found;
  // Advances per row and, for each, the median advance of its neighbours (the branch's own
  // running rate, which a slowly varying loading rate changes smoothly).
  const std::size_t n = end - begin - 1;
  std::vector<double> advance(n), excess(n);
  for (std::size_t i = 0; i < n; ++i) advance[i] = disp_m[begin + i + 1] - disp_m[begin + i];
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i > kHalfWindow ? i - kHalfWindow : 0, b = std::min(n, i + kHalfWindow + 1);
    std::vector<double> around;
    for (std::size_t j = a; j < b; ++j)
      if (j != i) around.push_back(advance[j]);
    excess[i] = advance[i] - median(around);
  }
  std::vector<double> absolute(n);
  for (std::size_t i = 0; i < n; ++i) absolute[i] = std::abs(excess[i]);
  const double sigma = 1.4826 * median(absolute);
  if (!(sigma > 0)) return found;
  // The force goes on as before across a pop-in: its change there is within the branch's
  // own spread of force changes (a displacement step with a force drop is a slip, not a
  // pop-in at constant load).
  std::vector<double> force_change(n);
  for (std::size_t i = 0; i < n; ++i) force_change[i] = force_N[begin + i + 1] - force_N[begin + i];
  const double typical_force_change = median(force_change);
  std::vector<double> force_dev(n);
  for (std::size_t i = 0; i < n; ++i) force_dev[i] = std::abs(force_change[i] - typical_force_change);
  const double force_spread = 1.4826 * median(force_dev);
  for (std::size_t i = 0; i < n;) {
    if (!(excess[i] > 6.0 * sigma)) { ++i; continue; }
    PopIn p;
    p.row = begin + i;
    p.force_N = force_N[p.row];
    p.disp_m = disp_m[p.row];
    bool constant_load = true;
    while (i < n && excess[i] > 6.0 * sigma) {
      p.size_m += excess[i];
      constant_load = constant_load && force_change[i] <= typical_force_change + 6.0 * force_spread + 1e-300;
      ++i;
    }
    if (constant_load) found.push_back(p);
  }
  return found;
}

std::optional<double> unloading_recovery(const ApparatusLog& log, const std::vector<Phase>& phases,
                                         std::size_t peak_row, double contact_disp_m, double baseline_force_N) {
  const auto& F = log.normal_force_N;
  const auto& D = log.normal_disp_m;
  if (peak_row >= D.size()) return std::nullopt;
  const double travel = D[peak_row] - contact_disp_m;
  const double peak_force = F[peak_row] - baseline_force_N;
  if (!(travel > 0) || !(peak_force > 0)) return std::nullopt;
  for (const Phase& p : phases) {
    if (p.kind != PhaseKind::unload || p.end <= peak_row || p.end <= p.begin) continue;
    const std::size_t b = std::max(p.begin, peak_row), e = std::min(p.end, D.size());
    if (e <= b) continue;
    std::size_t lowest = b;
    for (std::size_t i = b; i < e; ++i)
      if (F[i] < F[lowest]) lowest = i;
    // What an elastic contact gives back unloading to that force: the travel less the
    // Hertz overlap still carried there, (F/F_peak)^{2/3} of it.
    const double carried = std::clamp((F[lowest] - baseline_force_N) / peak_force, 0.0, 1.0);
    const double elastic = travel * (1.0 - std::cbrt(carried * carried));
    if (!(elastic > 0.2 * travel)) return std::nullopt;  // unloaded too little to judge
    return (D[peak_row] - D[lowest]) / elastic;
  }
  return std::nullopt;
}

std::string describe_pop_ins(const std::vector<PopIn>& pop_ins, std::size_t shown) {
  std::vector<PopIn> largest = pop_ins;
  std::sort(largest.begin(), largest.end(), [](const PopIn& a, const PopIn& b) { return a.size_m > b.size_m; });
  std::string out = std::to_string(pop_ins.size()) + " pop-in" + (pop_ins.size() == 1 ? "" : "s") +
                    " (displacement steps at constant load), the largest at ";
  for (std::size_t k = 0; k < std::min(shown, largest.size()); ++k)
    out += (k ? ", " : "") + text(largest[k].force_N) + " N (row " + std::to_string(largest[k].row) + ", " +
           text(largest[k].disp_m) + " m, +" + text(largest[k].size_m) + " m)";
  return out;
}

}  // namespace graincal::fit
