#pragma once
// DiagnosisResult as the JSON of DIR/<log>.diagnosis.json and the store's
// /diagnoses/<sha256>/diagnosis (schema "graincal-diagnosis/1"):
//   "base_law", "base_includes", "white_rule", "usable", "message"
//   "steps": [{"effect_added" ("" = base), "kept", "note", "parameters" (fits format),
//              "rmse_N", "bic", "delta_bic", "verdict", "p_value", "tests": [{name,statistic,p_value,detail}],
//              "candidates": [{effect, admissible, rejected_because, delta_bic, max_correlation}]}]
//   "effects_found": [names], "unexplained_structure": bool, "unexplained_where" (when true)
//   "error_before"/"error_after": {"rmse_N","rmse_pct_of_max"}
//   "parameters_before"/"parameters_after": {name: {"value","stderr","ci95":[lo,hi],"unit",...}}
#include <nlohmann/json.hpp>

#include "lib/diagnosis/diagnosis.hpp"

namespace graincal::diagnosis {

nlohmann::json to_json(const DiagnosisResult& result);

}  // namespace graincal::diagnosis
