#pragma once
// sled_friction — the tangential sled's bearings resist its motion with a constant force
// that flips with the shearing direction; the load cell reads it with the contact force:
//   shear rows:  T_measured = T_contact + s·direction
// A leg's origin reading carries it too when the sled was moving there (every reversal
// point; the first leg's origin when it has no rest rows before it). A first leg whose
// origin is fitted (the record starts in motion: LegInfo::origin_fitted) has no origin
// reading: the contact left rest at T = 0 where the base law's first_leg_origin_m puts
// it, and s is only added to the readings.
// Plausible: max(2 mN, res_F/4) ≤ |s| ≤ 0.5 N (linear bearings of a micro-mechanical
// bench: friction coefficients 1e-3..1e-2 under the arm's weight, tens of mN; below a
// quarter of the load-cell step it is not separable from the first leg's origin). The
// 0.5 N is the bench's (0.02 N cell): 25 load-cell steps on any instrument (effect_scales.hpp).
#include <algorithm>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct SledFriction {
  Inner inner;
  static constexpr int kOwn = 1;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    if (q.row->kind != RowKind::shear) return inner.eval(p, q);
    const T s = p[inner.parameter_count()];
    const auto& legs = q.data->legs;
    const std::size_t k = static_cast<std::size_t>(q.row->leg);
    const LegInfo& leg = legs[k];
    Point<T> shifted = q;
    if (!leg.virgin && k > 0) {
      shifted.origin_force_shift = q.origin_force_shift + s * double(legs[k - 1].direction);
    } else if (leg.origin_moving && !leg.origin_fitted) {
      shifted.origin_force_shift = q.origin_force_shift + s * double(leg.direction);
    }
    return inner.eval(p, shifted) + s * double(leg.direction);
  }
};

inline std::vector<EffectParameter> sled_friction_parameters(const Data& data) {
  // Floor: a quarter of the load cell's step (5 mN at 0.02 N). Below it the force step at
  // a reversal is lost in the quantisation, and what is left to fit is the leg origin a
  // record starting in motion extrapolates to (uncertain by ~10 nm, i.e. k_t0 x 10 nm
  // ~ 5 mN): clean virtual logs gave "sled friction" of 2-3 mN at dBIC 35-85. With that
  // origin fitted (first_leg_origin_m) a clean log still gives -1.7 mN at dBIC 20 (seed 301).
  // The bench's numbers (N) in the log's load-cell steps (lib/effects/effect_scales.hpp):
  // the bench's 2 mN is a tenth of its step, below the quarter step, so the floor is that.
  const EffectScales s = effect_scales(data);
  const double f = s.force();
  const double floor = std::max(2e-3 * f, 0.25 * s.force_step_N);
  return {{"sled_friction_N", "N", 0.0, -2.0 * f, 2.0 * f, 0.01 * f, floor, 0.5 * f,
           "bearing friction of the tangential sled, above a quarter of the load-cell step and below 25 steps "
           "(0.5 N at 0.02 N)"}};
}

inline EffectInstance make_sled_friction(std::shared_ptr<const Layer> inner, const Data& data) {
  return {erase(SledFriction<ErasedLayer>{ErasedLayer{std::move(inner)}}), sled_friction_parameters(data), {}};
}

}  // namespace graincal::effects
