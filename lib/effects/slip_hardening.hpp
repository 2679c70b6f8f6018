#pragma once
// slip_hardening — friction that rises (or falls) with the distance slid, as asperities
// wear or gouge accumulates:  μ(s) = μ0 + h·s,  s = full-sliding distance so far
//   = Σ_{earlier legs} max(0, travel − reach) + max(0, |δ − δo| − reach),
//   reach = δ_slip on a virgin leg, 2δ_slip on a Masing leg (sliding starts there).
// Lays over a base whose p[0] is mu and p[1] delta_slip_m (lib/effects/tangential_base.hpp).
// Plausible: 10 /m ≤ |h| ≤ 5000 /m (μ changing by 4e-4..0.2 over a 40 µm leg; Senetakis &
// Coop 2014 saw μ of quartz change by a few hundredths over hundreds of µm).
#include <cmath>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct SlipHardening {
  Inner inner;
  static constexpr int kOwn = 1;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    if (q.row->kind != RowKind::shear) return inner.eval(p, q);
    const int n = inner.parameter_count();
    const T h = p[n];
    const auto& legs = q.data->legs;
    const std::size_t k = static_cast<std::size_t>(q.row->leg);
    T slid(0);
    for (std::size_t j = 0; j < k; ++j) {
      const T reach = legs[j].virgin ? p[1] : T(2) * p[1];
      const T beyond = T(legs[j].travel_m) - reach;
      if (beyond > T(0)) slid += beyond;
    }
    using std::abs;
    const T reach = legs[k].virgin ? p[1] : T(2) * p[1];
    const T here = abs(q.x - T(legs[k].origin_disp_m)) - reach;
    if (here > T(0)) slid += here;
    T shifted[kMaxParameters];
    for (int i = 0; i < n; ++i) shifted[i] = p[i];
    shifted[0] = p[0] + h * slid;
    return inner.eval(shifted, q);
  }
};

inline std::vector<EffectParameter> slip_hardening_parameters(const Data&) {
  return {{"slip_hardening_per_m", "1/m", 0.0, -2e4, 2e4, 100.0, 10.0, 5000.0, "mu change over tens of um of sliding"}};
}

inline EffectInstance make_slip_hardening(std::shared_ptr<const Layer> inner, const Data& data) {
  return {erase(SlipHardening<ErasedLayer>{ErasedLayer{std::move(inner)}}), slip_hardening_parameters(data), {}};
}

}  // namespace graincal::effects
