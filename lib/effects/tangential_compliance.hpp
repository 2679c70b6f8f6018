#pragma once
// tangential_compliance — the tangential arm and its mounts deflect in series with the
// contact:  measured displacement = contact displacement + C_t·T.
// The law gives T from the contact displacement, so T solves T = f(δ − C_t·T) (and the
// leg origin moves to δo − C_t·To); solved by fixed-point iteration, which contracts
// while C_t·k_t < 1 (k_t ≤ k_t0 = 3μN/(2δ_slip)); 12 iterations, Jets flow through.
// Plausible: 0.1 nm/N ≤ C_t ≤ 1 µm/N (tangential frames of inter-particle benches:
// 1e6–1e10 N/m, Senetakis et al. 2013) on the bench's 0.02 N / 0.01 µm sensors; on other
// instruments 2e-4..2 displacement steps per load-cell step (effect_scales.hpp).
#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct TangentialCompliance {
  Inner inner;
  static constexpr int kOwn = 1;
  static constexpr int kIterations = 12;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    if (q.row->kind != RowKind::shear) return inner.eval(p, q);
    const T C = p[inner.parameter_count()];
    const LegInfo& leg = q.data->legs[static_cast<std::size_t>(q.row->leg)];
    Point<T> contact = q;
    contact.origin_disp_shift = q.origin_disp_shift + C * (T(leg.origin_force_N) - q.origin_force_shift);
    contact.series_compliance = q.series_compliance + C;
    T force = inner.eval(p, contact);
    for (int i = 0; i < kIterations; ++i) {
      contact.x = q.x - C * force;
      force = inner.eval(p, contact);
    }
    return force;
  }
};

inline std::vector<EffectParameter> tangential_compliance_parameters(const Data& data) {
  // The bench's numbers (m/N) in the log's displacement step per load-cell step
  // (lib/effects/effect_scales.hpp; 0.5 µm/N on the bench).
  const double c = effect_scales(data).compliance();
  return {{"tangential_compliance_m_per_N", "m/N", 1e-8 * c, 0.0, 1.5e-6 * c, 1e-7 * c, 1e-10 * c, 1e-6 * c,
           "tangential frame stiffness 1e6..1e10 N/m on a 0.02 N / 0.01 um bench: 2e-4..2 displacement steps per "
           "load-cell step"}};
}

inline EffectInstance make_tangential_compliance(std::shared_ptr<const Layer> inner, const Data& data) {
  return {erase(TangentialCompliance<ErasedLayer>{ErasedLayer{std::move(inner)}}),
          tangential_compliance_parameters(data), {}};
}

}  // namespace graincal::effects
