#pragma once
// What a virtual run reports besides its log: the truth (everything declared, every
// apparatus effect and disturbance, the derived contact values) and the metadata a
// bench would write (which must NOT reveal the effects).
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data_formats/apparatus_config/virtual_apparatus_config.hpp"
#include "data_formats/log/apparatus_log.hpp"

namespace graincal::apparatus {

struct TruthExtras {
  std::size_t rows = 0;
  int reversals = 0;
  double final_plastic_offset_m = 0.0;  // layer crushed so far + creep + broken asperities
  double creep_total_m = 0.0;
  long step_row = -1;                   // row where the asperity broke, -1 if it did not
  double slip_accumulated_m = 0.0;
  double final_mu = 0.0;
  double largest_normal_force_N = 0.0;
  std::vector<long> popin_rows;         // rows where a pop-in happened
  std::size_t rows_not_recorded = 0;    // rows before recording.start_at_force_N, not in the log
};

nlohmann::json make_truth(const Config& config, const TruthExtras& extras, const std::vector<Phase>& phases);

// sample_rate_Hz, force_resolution_N, disp_resolution_um, apparatus.
std::map<std::string, std::string> bench_metadata(const Config& config);

}  // namespace graincal::apparatus
