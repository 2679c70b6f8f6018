#pragma once
// slip_hardening — friction that rises (or falls) with the distance slid, as asperities
// wear or gouge accumulates:  μ(s) = μ0 + h·s,  s = full-sliding distance so far
//   = Σ_{earlier legs} max(0, travel − reach) + max(0, |δ − δo| − reach),
//   reach = δ_slip on a virgin leg, 2δ_slip on a Masing leg (sliding starts there), with
//   the δ_slip of μ at that leg's start; travel and δ are the contact's (a series
//   compliance above this layer says so through Point::series_compliance).
// Two consequences of a μ that changes, both from Mindlin's solution at fixed N and a:
//   - δ_slip = 3μN/(16 G* a) (Johnson 1985 eq. 7.48) is proportional to μ, so the slip
//     displacement hardens with it: δ_slip(s) = δ_slip0·μ(s)/μ0. (A fixed δ_slip puts the
//     return leg's elastic branch on the wrong curvature: ~16 % at h = 1000 /m over 35 µm.)
//   - the stick state is the ratio τ = T/(μN) (Mindlin & Deresiewicz 1953), so after a
//     reversal at (δr, Tr) the branch is T = μ(s)·N·[τr − 2 f1((δr − δ)/2)], τr = Tr/(μr N):
//     the origin force is scaled by μ(s)/μr (Point::origin_force_scale). With a plain
//     Tr − 2 f, a falling μ leaves the returning plateau at (μr − 2μ(s))N instead of
//     −μ(s)N: an error of (μr − μ(s))N that grows along the leg.
// Lays over a base whose p[0] is mu and p[1] delta_slip_m (lib/effects/tangential_base.hpp):
// the μ0 and δ_slip0 of the first leg's start; leg origins and travels are the base's
// (MindlinBase::leg_origin_disp / leg_travel: a fitted first-leg origin included).
// Plausible: 10 /m ≤ |h| ≤ 5000 /m (μ changing by 4e-4..0.2 over a 40 µm leg; Senetakis &
// Coop 2014 saw μ of quartz change by a few hundredths over hundreds of µm), at the bench's
// 0.01 µm sensor step; per displacement step on other instruments (effect_scales.hpp).
#include <cmath>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"
#include "lib/effects/tangential_base.hpp"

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
    const T h = p[n], mu0 = p[0], ds0 = p[1];
    const auto& legs = q.data->legs;
    const std::size_t k = static_cast<std::size_t>(q.row->leg);
    const auto reach_of = [&](const LegInfo& leg, const T& mu) { return (leg.virgin ? ds0 : T(2) * ds0) * (mu / mu0); };
    T slid(0);
    for (std::size_t j = 0; j < k; ++j) {
      // The contact's travel: a series compliance above took C·|ΔT| of the measured one.
      const T travel =
          MindlinBase::leg_travel(p, legs[j]) - q.series_compliance * std::abs(legs[j].end_force_N - legs[j].origin_force_N);
      const T beyond = travel - reach_of(legs[j], mu0 + h * slid);
      if (beyond > T(0)) slid += beyond;
    }
    using std::abs;
    const T mu_start = mu0 + h * slid;  // held while this leg sticks
    const T here = abs(q.x - (MindlinBase::leg_origin_disp(p, legs[k]) - q.origin_disp_shift)) - reach_of(legs[k], mu_start);
    if (here > T(0)) slid += here;
    const T mu = mu0 + h * slid;
    T shifted[kMaxParameters];
    for (int i = 0; i < n; ++i) shifted[i] = p[i];
    shifted[0] = mu;
    shifted[1] = ds0 * (mu / mu0);
    Point<T> scaled = q;
    scaled.origin_force_scale = q.origin_force_scale * (mu / mu_start);
    return inner.eval(shifted, scaled);
  }
};

inline std::vector<EffectParameter> slip_hardening_parameters(const Data& data) {
  // Per metre slid: the bench's numbers over the log's displacement steps
  // (lib/effects/effect_scales.hpp; 0.01 um on the bench).
  const double per_d = 1.0 / effect_scales(data).disp();
  return {{"slip_hardening_per_m", "1/m", 0.0, -2e4 * per_d, 2e4 * per_d, 100.0 * per_d, 10.0 * per_d, 5000.0 * per_d,
           "mu change over tens of um of sliding: 1e-7..5e-5 per displacement step (10..5000 /m at 0.01 um)"}};
}

inline EffectInstance make_slip_hardening(std::shared_ptr<const Layer> inner, const Data& data) {
  return {erase(SlipHardening<ErasedLayer>{ErasedLayer{std::move(inner)}}), slip_hardening_parameters(data), {}};
}

}  // namespace graincal::effects
