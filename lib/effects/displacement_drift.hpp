#pragma once
// displacement_drift — the displacement sensor drifts in time (thermal expansion of the
// frame, LVDT/capacitive sensor drift), linearly over a test:
//   contact rows:  δ_measured = δ_contact + v·t
// On a displacement-controlled loading branch t and δ are proportional, so v is only
// identifiable where they part: holds, unloading, the approach (the diagnosis fits the
// whole log). Not applicable to a log with a loading branch only.
// Plausible: 1 pm/s ≤ |v| ≤ 2 nm/s (a 0.1 K/h drift of a 10 cm steel frame is ~0.3 nm/s;
// 2 nm/s would be 7 µm an hour, which a bench operator notices); on other instruments
// 1e-4..0.2 displacement steps per second (effect_scales.hpp).
#include <cmath>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct DisplacementDrift {
  Inner inner;
  static constexpr int kOwn = 1;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    const T d = inner.eval(p, q);
    if (q.row->kind != RowKind::contact) return d;
    return d + p[inner.parameter_count()] * T(q.row->t);
  }
};

inline std::vector<EffectParameter> displacement_drift_parameters(const Data& data) {
  // The bench's numbers (m/s) in the log's displacement steps per second
  // (lib/effects/effect_scales.hpp; seconds are seconds on every instrument).
  const double d = effect_scales(data).disp();
  return {{"disp_drift_m_per_s", "m/s", 0.0, -2e-8 * d, 2e-8 * d, 1e-10 * d, 1e-12 * d, 2e-9 * d,
           "thermal drift of a bench frame, 0.001..2 nm/s at a 0.01 um sensor step: 1e-4..0.2 steps/s"}};
}

inline EffectInstance make_displacement_drift(std::shared_ptr<const Layer> inner, const Data& data) {
  EffectInstance e{erase(DisplacementDrift<ErasedLayer>{ErasedLayer{std::move(inner)}}),
                   displacement_drift_parameters(data), {}};
  // Identifiable only if time does not follow force monotonically: need a hold or a
  // branch where force falls while time runs on.
  bool falls = !data.holds.empty();
  double peak = -1e300;
  for (const Row& r : data.rows) {
    if (r.kind != RowKind::contact) continue;
    if (r.x < peak - 0.2 * data.max_force_N) falls = true;  // a share of the log's own peak
    peak = std::max(peak, r.x);
  }
  if (!falls) e.not_applicable = "no hold or unloading in the log: drift and displacement are proportional";
  return e;
}

}  // namespace graincal::effects
