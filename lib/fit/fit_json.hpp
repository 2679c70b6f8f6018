#pragma once
// FitSummary as JSON, the shape every *.fit.json and store document uses:
//   "parameters": {name: {"value","stderr","ci95":[lo,hi],"unit","fixed","derived","at_bound"}}
//   "correlation": {"names":[...], "matrix":[[...]]}
//   "goodness": {...}, "fit_window": {...}, "converged", "usable", "message", "law"
// A fit that must not be used ("usable": false because of missing data) has no
// parameters at all rather than numbers that look real. NaN is written as null.
#include <nlohmann/json.hpp>

#include "lib/fit/fit_summary.hpp"

namespace graincal::fit {

nlohmann::json to_json(const FitSummary& summary);
nlohmann::json to_json(const FitWindow& window);
nlohmann::json to_json(const Goodness& goodness);

}  // namespace graincal::fit
