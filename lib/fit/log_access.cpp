#include "lib/fit/log_access.hpp"

#include <algorithm>
#include <stdexcept>

#include "data_formats/log/phase_segmentation.hpp"

namespace graincal::fit {

std::optional<double> metadata_number(const ApparatusLog& log, const std::string& key) {
  const auto it = log.metadata.find(key);
  if (it == log.metadata.end()) return std::nullopt;
  try {
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used == 0) return std::nullopt;
    return v;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::vector<Phase> phases_of(const ApparatusLog& log, double force_resolution_N, double disp_resolution_m) {
  if (!log.phases.empty()) return log.phases;
  SegmentationSettings s;
  s.force_resolution_N = force_resolution_N;
  s.disp_resolution_m = disp_resolution_m;
  return segment_phases(log, s);
}

ContactGeometry geometry_of(const ApparatusLog& log) {
  const std::string where = log.source_path.empty() ? std::string("log") : log.source_path;
  if (!log.radius1_m || !log.radius2_m)
    throw std::invalid_argument(where + ": fitting needs both grain radii (radius1_mm, radius2_mm); " +
                                (log.radius1_m ? "radius2_mm" : "radius1_mm") + " is missing");
  if (!log.poisson)
    throw std::invalid_argument(where + ": fitting needs Poisson's ratio (metadata 'poisson' or --poisson)");
  return ContactGeometry(*log.radius1_m, *log.radius2_m, *log.poisson);
}

LoadingBranch first_loading_branch(const std::vector<Phase>& phases, const std::vector<double>& F) {
  LoadingBranch branch;
  if (F.empty()) return branch;
  const auto [lo, hi] = std::minmax_element(F.begin(), F.end());
  const double half_rise = 0.5 * (*hi - *lo);
  std::size_t chosen = phases.size();
  for (std::size_t k = 0; k < phases.size() && chosen == phases.size(); ++k) {
    const Phase& p = phases[k];
    if (p.kind != PhaseKind::load || p.end <= p.begin || p.begin >= F.size()) continue;
    const double top = *std::max_element(F.begin() + std::ptrdiff_t(p.begin), F.begin() + std::ptrdiff_t(std::min(p.end, F.size())));
    if (top - *lo >= half_rise) chosen = k;
  }
  if (chosen == phases.size()) return branch;
  branch.found = true;
  branch.begin = phases[chosen].begin;
  branch.end = std::min(phases[chosen].end, F.size());
  for (std::size_t k = chosen; k-- > 0;) {
    if (phases[k].kind != PhaseKind::load && phases[k].kind != PhaseKind::hold) break;
    branch.begin = phases[k].begin;
  }
  return branch;
}

NoiseFloor branch_noise_floor(const ApparatusLog& log, const std::vector<Phase>& phases, const LoadingBranch& branch,
                              const LogScales& scales, std::size_t* rows_begin, std::size_t* rows_end) {
  constexpr std::size_t kMinRows = 10;
  const double res_F = scales.force_resolution.step, res_d = scales.disp_resolution.step;
  std::size_t begin = branch.begin, end = branch.begin;
  for (const Phase& p : phases)
    if (p.kind == PhaseKind::approach && p.end <= branch.begin) begin = std::min(begin, p.begin), end = std::max(end, p.end);
  end = std::min(end, branch.begin);
  if (end < begin + kMinRows) begin = 0, end = branch.begin;
  NoiseFloor noise;
  if (end >= begin + kMinRows) {
    noise = estimate_noise_floor(log.time_s, log.normal_disp_m, log.normal_force_N, begin, end, res_F, res_d);
  } else {
    begin = end = branch.begin;
    noise = estimate_noise_from_scatter(log.normal_disp_m, log.normal_force_N, branch.begin, branch.end, res_F, res_d);
  }
  noise.force_sigma_N = std::max(noise.force_sigma_N, 1e-9 * scales.force_span_N);
  noise.disp_sigma_m = std::max(noise.disp_sigma_m, 1e-9 * scales.disp_span_m);
  if (rows_begin) *rows_begin = begin;
  if (rows_end) *rows_end = end;
  return noise;
}

}  // namespace graincal::fit
