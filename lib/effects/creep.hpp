#pragma once
// creep — the contact keeps compressing at constant force while a hold lasts
// (time-dependent asperity yield), permanently:
//   contact rows:  δ += Σ_holds A ln(1 + min(t − t_h, D_h)⁺ / τ)
// t_h, D_h: start and length of each force-controlled hold (from the phases).
// Logarithmic creep of granular contacts: Lade, Liggio & Nam (2009) J. Geotech.
// Geoenviron. Eng. 135, 1567; Cavarretta et al. (2017).
// Plausible: 0.5 nm ≤ A ≤ 1 µm (bench, 0.01 µm sensor step: 0.05..100 displacement steps on
// any instrument, effect_scales.hpp), 0.05 s ≤ τ ≤ 1e4 s.
// Not applicable to a log without holds.
#include <algorithm>
#include <cmath>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct Creep {
  Inner inner;
  static constexpr int kOwn = 2;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    T d = inner.eval(p, q);
    if (q.row->kind != RowKind::contact) return d;
    using std::log;
    const int k = inner.parameter_count();
    for (const HoldInterval& h : q.data->holds) {
      const double elapsed = std::min(q.row->t, h.end_s) - h.start_s;
      if (elapsed > 0) d += p[k] * log(T(1) + T(elapsed) / p[k + 1]);
    }
    return d;
  }
};

inline std::vector<EffectParameter> creep_parameters(const Data& data) {
  // The amplitude: the bench's numbers (m) in the log's displacement steps
  // (lib/effects/effect_scales.hpp). The time scale is a material's, in seconds on every
  // instrument (a change of units does not touch time).
  const double d = effect_scales(data).disp();
  return {
      {"creep_amplitude_m", "m", 1e-9 * d, 0.0, 5e-6 * d, 1e-8 * d, 5e-10 * d, 1e-6 * d,
       "hold creep of grain contacts, nm to sub-um at a 0.01 um sensor step: 0.05..100 steps"},
      {"creep_time_s", "s", 5.0, 1e-3, 1e5, 10.0, 0.05, 1e4, "logarithmic creep time scale"},
  };
}

inline EffectInstance make_creep(std::shared_ptr<const Layer> inner, const Data& data) {
  EffectInstance e{erase(Creep<ErasedLayer>{ErasedLayer{std::move(inner)}}), creep_parameters(data), {}};
  if (data.holds.empty()) e.not_applicable = "no force-controlled hold in the log: creep is not seen";
  return e;
}

}  // namespace graincal::effects
