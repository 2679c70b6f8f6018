#pragma once
// How much of the asperity layer a normal test shows comes back on unloading — the number
// that decides whether that layer may be carried into a small-strain contact law.
// The fit describes the LOADING curve, δ(F) = δc + δ0(1 − e^{−F/F_y}) + δ_H(F)
// (lib/laws/hertz_plastic_offset.hpp). If the layer is elastic, unloading retraces it; if
// it is crushed (plastic), unloading from F_max follows Hertz about the offset contact,
//   δ_unload(F) = δc + δ0(1 − e^{−F_max/F_y}) + δ_H(F),
// so at a force F the unloading branch lies to the right of the loading one by
//   h(F) = δ0 (e^{−F/F_y} − e^{−F_max/F_y})   (fully plastic),   0   (fully elastic).
// Frame compliance and a force offset add the same to both branches and cancel; drift
// does not (v · Δt between the two passes; it is part of the stated accuracy).
//   reversible_fraction = 1 − h_measured(F_ref) / h_plastic(F_ref),   F_ref = F_y
// G_max probes an unload–reload stiffness at the prevailing force: only the reversible part
// of the layer, reversible_fraction · δ0, softens it (rough_hertz's δ_r is an ELASTIC layer).
// Reference: Johnson, K.L. (1985) Contact Mechanics §6 (elastic–plastic unloading follows
// the elastic law about the permanent set); Greenwood & Tripp (1967) (elastic asperities).
#include <cstddef>
#include <string>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal::pipeline {

struct AsperityReversibility {
  bool usable = false;
  std::string note;                  // why not usable / how it was measured
  double reference_force_N = 0;      // F_ref
  double max_force_N = 0;            // F_max of the first loading
  double hysteresis_m = 0;           // x_unload(F_ref) − x_load(F_ref), measured
  double hysteresis_if_plastic_m = 0;  // h_plastic(F_ref) from the fitted δ0, F_y
  double reversible_fraction = 0;    // 1 − measured / plastic (0: crushed, 1: elastic)
  std::size_t load_rows = 0, unload_rows = 0;  // rows averaged at F_ref on each branch
};

// plastic_offset_m, soft_start_force_N: the fitted δ0, F_y of this log's normal test.
AsperityReversibility measure_asperity_reversibility(const ApparatusLog& log, double plastic_offset_m,
                                                     double soft_start_force_N);

}  // namespace graincal::pipeline
