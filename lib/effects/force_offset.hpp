#pragma once
// force_offset — the load cell's zero is off by F_b (zeroing error, temperature):
//   every reading F_measured = F_contact + F_b, so the contact sees F − F_b and, while the
//   grains do not touch (approach rows), the cell reads F_b instead of 0.
// The approach phase shows it; the carried force shifts with it.
// Plausible: 2 mN ≤ |F_b| ≤ 0.5 N (a few per cent of a 10–50 N cell's full scale) on the
// bench's 0.02 N cell, i.e. 0.1..25 load-cell steps on any instrument (effect_scales.hpp).
#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct ForceOffset {
  Inner inner;
  static constexpr int kOwn = 1;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    const T b = p[inner.parameter_count()];
    if (q.row->kind == RowKind::free) return inner.eval(p, q) + b;
    if (q.row->kind != RowKind::contact) return inner.eval(p, q);
    Point<T> shifted = q;
    shifted.x = q.x - b;
    shifted.carried = q.carried - b;
    return inner.eval(p, shifted);
  }
};

inline std::vector<EffectParameter> force_offset_parameters(const Data& data) {
  // The bench's numbers (N) in the log's load-cell steps (lib/effects/effect_scales.hpp):
  // 0.1..25 steps plausible, fit within ±100.
  const double f = effect_scales(data).force();
  return {{"force_offset_N", "N", 0.0, -2.0 * f, 2.0 * f, 0.01 * f, 2e-3 * f, 0.5 * f,
           "zero error of a load cell, a few % of its full scale: 0.1..25 load-cell steps (2 mN..0.5 N at 0.02 N)"}};
}

inline EffectInstance make_force_offset(std::shared_ptr<const Layer> inner, const Data& data) {
  EffectInstance e{erase(ForceOffset<ErasedLayer>{ErasedLayer{std::move(inner)}}), force_offset_parameters(data), {}};
  std::size_t free_rows = 0;
  for (const Row& r : data.rows) free_rows += r.kind == RowKind::free ? 1 : 0;
  if (free_rows < 10) e.not_applicable = "fewer than 10 approach rows: the load cell's zero is not seen";
  return e;
}

}  // namespace graincal::effects
