#pragma once
// The base tangential law the diagnosis starts from: Mindlin–Deresiewicz on every shear
// leg of the log (virgin curve from rest, Masing's rule after a reversal, Coulomb limit),
// kernel lib/laws/mindlin_deresiewicz.hpp (mindlin_leg_force); references there.
//   shear rows:  T = leg force at δ, origin (δo − shift, (To − shift)·scale), N of the leg
// Parameters: mu, delta_slip_m, shared by the legs (one log is sheared at one N).
// Layers above may shift the leg origins (sled friction, compliance) through Point.
#include "lib/effects/effect_model.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"

namespace graincal::effects {

struct MindlinBase {
  static constexpr int kParameters = 2;  // p[0] = mu, p[1] = delta_slip_m (slip_hardening relies on it)
  int parameter_count() const { return kParameters; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    if (q.row->kind != RowKind::shear) return T(0);
    const LegInfo& leg = q.data->legs[static_cast<std::size_t>(q.row->leg)];
    return laws::mindlin_leg_force(q.x, T(leg.origin_disp_m) - q.origin_disp_shift,
                                   (T(leg.origin_force_N) - q.origin_force_shift) * q.origin_force_scale, leg.virgin, p[0],
                                   T(leg.normal_force_N), p[1]);
  }
};

}  // namespace graincal::effects
