#pragma once
// The base tangential law the diagnosis starts from: Mindlin–Deresiewicz on every shear
// leg of the log (virgin curve from rest, Masing's rule after a reversal, Coulomb limit),
// kernel lib/laws/mindlin_deresiewicz.hpp (mindlin_leg_force); references there.
//   shear rows:  T = leg force at δ, origin (δo − shift, (To − shift)·scale), N of the leg
// Parameters: mu, delta_slip_m, shared by the legs (one log is sheared at one N), and,
// when the record starts with the sled already moving, first_leg_origin_m: the measured
// displacement at which the contact left rest (T = 0). No row shows that point, and any
// pre-fit estimate of it is model-dependent: a line through the first 10 rows of the
// concave Mindlin start (and their 0.02 N steps) reached T = 0 at −22.7 nm on LBS-T02,
// where the fit puts the origin at +3.1 ± 4.0 nm; held fixed, that 26 nm (k_t0·26 nm ≈
// 8 mN at the leg start) was absorbed by a series compliance (ΔBIC 28). Fitted, the origin
// is the law's own zero-force displacement for every stack, whatever the layers above do
// to the ramp.
// Layers above may shift the leg origins (sled friction, compliance) through Point.
#include <cmath>

#include "lib/effects/effect_model.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"

namespace graincal::effects {

struct MindlinBase {
  // p[0] = mu, p[1] = delta_slip_m (slip_hardening relies on it), p[2] = first_leg_origin_m
  // when fitted_origin (a leg with LegInfo::origin_fitted).
  static constexpr int kOrigin = 2;
  bool fitted_origin = false;
  int parameter_count() const { return fitted_origin ? 3 : 2; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    if (q.row->kind != RowKind::shear) return T(0);
    const LegInfo& leg = q.data->legs[static_cast<std::size_t>(q.row->leg)];
    return laws::mindlin_leg_force(q.x, leg_origin_disp(p, leg) - q.origin_disp_shift,
                                   (T(leg.origin_force_N) - q.origin_force_shift) * q.origin_force_scale, leg.virgin, p[0],
                                   T(leg.normal_force_N), p[1]);
  }

  // A leg's measured displacement origin as the base law takes it (p: the base's parameters
  // first, as every layer passes them).
  template <class T>
  static T leg_origin_disp(const T* p, const LegInfo& leg) {
    return leg.origin_fitted ? p[kOrigin] : T(leg.origin_disp_m);
  }
  // The leg's measured travel |end − origin| from that origin.
  template <class T>
  static T leg_travel(const T* p, const LegInfo& leg) {
    using std::abs;
    return leg.origin_fitted ? T(abs(T(leg.end_disp_m) - p[kOrigin])) : T(leg.travel_m);
  }
};

}  // namespace graincal::effects
