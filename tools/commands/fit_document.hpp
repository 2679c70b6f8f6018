#pragma once
// The one writer of the fit document (schema graincal-fit/1, docs/formats/json.md): what
// `graincal fit` writes to DIR/<log>.fit.json and what `graincal pipeline` stores and passes
// to the parameter ranges. Both commands call fit_log(), so the two documents of one log
// differ only in provenance.tool.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"

namespace graincal::cli {

struct FitSettings {
  fit::NormalFitSettings normal;
  fit::TangentialFitSettings tangential;
  std::string robust = "none";       // the robust loss asked for: none, huber or cauchy
  std::string tool = "graincal fit";  // provenance.tool
};

// One log's results: the document, the fits behind it (for plots and the pair test), and why
// it has no usable fit ("" when it has one, or a point estimate).
struct LogFit {
  nlohmann::json doc;
  std::optional<fit::NormalFitResult> normal;
  std::optional<fit::TangentialFitResult> tangential;
  std::string problems;
};

LogFit fit_log(const ApparatusLog& log, const FitSettings& settings);

}  // namespace graincal::cli
