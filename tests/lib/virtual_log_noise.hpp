#pragma once
// The noise a virtual-apparatus log really carries, from its run's true signals: the
// independent reference for "the error after comes down to the log's own noise".
#include <cmath>
#include <cstddef>

#include "lib/apparatus/virtual_apparatus.hpp"

namespace graincal::test {

// The noise the simulator put into this log, in the diagnosis' force units: per row the
// reading errors e_F = F_read − F_contact − F_baseline and e_d = d_read − arm − v·t (from the
// run's true signals, lib/apparatus/virtual_apparatus.hpp), combined as a right model's
// residual would show them: contact rows k·e_d − e_F with k = dF/d(arm) along the branch
// (central differences of the true signals; in holds the k of the branch before), approach
// rows e_F. Rows as lib/diagnosis/log_rows.hpp takes them: approach rows before contact and
// load/hold/unload rows whose reading is 0.04 N (2 load-cell steps) above the baseline.
inline double realised_noise_rms_N(const apparatus::VirtualRun& run, const apparatus::Config& c) {
  const auto& S = run.signals;
  const auto& L = run.log;
  const double Fb = c.effects.normal_force_baseline_N, v = c.effects.normal_drift_m_per_s;
  double ss = 0, k = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < L.rows(); ++i) {
    const PhaseKind ph = run.true_phase[i];
    const double eF = L.normal_force_N[i] - S.normal_force_N[i] - Fb;
    if (ph == PhaseKind::approach) {
      if (S.normal_force_N[i] == 0.0) ss += eF * eF, ++n;
      continue;
    }
    if (ph != PhaseKind::load && ph != PhaseKind::hold && ph != PhaseKind::unload) continue;
    if (ph != PhaseKind::hold && i > 0 && i + 1 < L.rows() && run.true_phase[i - 1] == ph && run.true_phase[i + 1] == ph) {
      const double da = S.normal_arm_m[i + 1] - S.normal_arm_m[i - 1];
      if (da != 0) k = (S.normal_force_N[i + 1] - S.normal_force_N[i - 1]) / da;
    }
    if (L.normal_force_N[i] - Fb < 0.04) continue;
    const double ed = L.normal_disp_m[i] - S.normal_arm_m[i] - v * L.time_s[i];
    const double r = k * ed - eF;
    ss += r * r, ++n;
  }
  return std::sqrt(ss / double(n));
}

}  // namespace graincal::test
