#pragma once
// Turns an apparatus log into what the diagnosis fits: the whole log's usable rows (not
// the loading branch alone), with weights, and the base law's layer and starting values.
//   normal tests:  contact rows (load, holds, unload, every cycle; force above baseline
//                  ≥ max(2·resolution, 3σ_F)) with y = displacement, and free rows (the
//                  approach before contact) with y = force, which show the load cell's zero.
//                  No baseline is subtracted: that is the force_offset effect's business.
//   tangential:    every row of every shear leg (lib/fit/tangential_fit.hpp's legs), y = T.
// Weights: σ from the approach / servo-held noise floors (lib/fit/noise_floor.hpp);
// contact rows σ² = σ_δ² + (dδ/dF)² σ_F², shear rows σ² = σ_T² + (dT/dδ)² σ_δ², slopes
// from the base fit and then held, so that every candidate is compared on the same χ².
#include <memory>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/effects/effect_model.hpp"
#include "lib/fit/fit_problem.hpp"

namespace graincal::diagnosis {

struct PreparedLog {
  std::shared_ptr<effects::Data> data;
  std::vector<fit::Sample> samples;  // one per data row; group = row index
  std::string base_law;              // "hertz", "hertz_plastic_offset", "mindlin_deresiewicz"
  std::vector<std::string> base_includes;  // effects already in the base ("asperity_layer")
  std::shared_ptr<const effects::Layer> base_layer;
  std::vector<fit::FitParameterSpec> base_specs;
  bool tangential = false;
  std::string message;  // non-empty: cannot be diagnosed (why)
};

// base_law "" picks hertz_plastic_offset for normal tests, mindlin_deresiewicz for
// tangential ones. Throws std::invalid_argument for missing geometry or an unknown base.
PreparedLog prepare_log(const ApparatusLog& log, const std::string& base_law = "");

}  // namespace graincal::diagnosis
