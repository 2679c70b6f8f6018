#include "lib/fit/log_access.hpp"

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

}  // namespace graincal::fit
