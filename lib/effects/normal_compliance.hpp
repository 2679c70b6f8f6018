#pragma once
// normal_compliance — the load frame and sensor mounts in series with the contact: the
// displacement sensor reads the contact displacement plus the frame's deflection,
//   contact rows:  δ_measured = δ_contact + C_n·F
// Plausible: 0.1 nm/N ≤ C_n ≤ 0.2 µm/N (stiff inter-particle frames are 1e7–1e9 N/m,
// Senetakis et al. 2013 Soils Found. 53, 746; a frame softer than 5e6 N/m would be
// as soft as the grain contact itself). Carried to other instruments in their sensor
// steps: 2e-4..0.4 displacement steps per load-cell step (effect_scales.hpp).
#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct NormalCompliance {
  Inner inner;
  static constexpr int kOwn = 1;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    const T d = inner.eval(p, q);
    if (q.row->kind != RowKind::contact) return d;
    return d + p[inner.parameter_count()] * q.x;
  }
};

inline std::vector<EffectParameter> normal_compliance_parameters(const Data& data) {
  // The bench's numbers (m/N) in the log's displacement step per load-cell step
  // (lib/effects/effect_scales.hpp; 0.5 µm/N on the bench).
  const double c = effect_scales(data).compliance();
  return {{"normal_compliance_m_per_N", "m/N", 1e-9 * c, 0.0, 1e-6 * c, 1e-8 * c, 1e-10 * c, 2e-7 * c,
           "frame stiffness 5e6..1e10 N/m on a 0.02 N / 0.01 um bench: 2e-4..0.4 displacement steps per load-cell step"}};
}

inline EffectInstance make_normal_compliance(std::shared_ptr<const Layer> inner, const Data& data) {
  return {erase(NormalCompliance<ErasedLayer>{ErasedLayer{std::move(inner)}}), normal_compliance_parameters(data), {}};
}

}  // namespace graincal::effects
