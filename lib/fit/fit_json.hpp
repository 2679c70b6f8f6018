#pragma once
// FitSummary as JSON, the shape every *.fit.json and store document uses:
//   "parameters": {name: {"value","stderr","ci95":[lo,hi],"unit","fixed","derived","at_bound"}}
//   "correlation": {"names":[...], "matrix":[[...]]}
//   "goodness": {...}, "fit_window": {...}, "converged", "usable", "point_estimate",
//   "message", "notes": [...], "law"
// A fit that must not be used ("usable": false because of missing data) has no
// parameters at all rather than numbers that look real; a point estimate (converged, no
// covariance: "point_estimate": true) has its values with null errors. NaN is written as null.
//   scales: {"force_span_N", "disp_span_m", "duration_s", "force_resolution_N":
//            {"step", "source": declared|inferred|continuous, "metadata_key"}, ...}
#include <nlohmann/json.hpp>

#include "lib/fit/fit_summary.hpp"
#include "lib/fit/log_scales.hpp"

namespace graincal::fit {

nlohmann::json to_json(const FitSummary& summary);
nlohmann::json to_json(const FitWindow& window);
nlohmann::json to_json(const Goodness& goodness);
nlohmann::json to_json(const SensorResolution& resolution);
nlohmann::json to_json(const LogScales& scales, bool tangential);

}  // namespace graincal::fit
