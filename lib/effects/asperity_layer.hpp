#pragma once
// asperity_layer — the initial plastic regime as a gradual softening at low force: a
// layer of soft asperities in series with the Hertzian bulk gives way over a force scale
// F_y, after which the contact is Hertzian about an origin shifted by its full extent δ0.
//   contact rows:  δ += δ0 (1 − exp(−F̂/F_y)),   F̂ = largest force carried so far
// (crushing is permanent, so unloading does not give the layer back). Greenwood &
// Tripp (1967) J. Appl. Mech. 34, 153 in spirit; the law form is the one of
// lib/laws/hertz_plastic_offset.hpp.
// Plausible: 5 nm ≤ δ0 ≤ 5 µm (asperity heights of sand grains: tenths of a µm, Cavarretta
// et al. 2010 Géotechnique 60, 413), 11 mN ≤ F_y ≤ 0.3·F_max (a layer still giving way at the
// top of the test is not a surface layer). Fit bound F_y ≥ 10 mN: far below the window's
// lowest force (≥ 0.04 N) the layer is a sharp offset, collinear with the contact point.
#include <algorithm>
#include <cmath>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/registry.hpp"

namespace graincal::effects {

template <class Inner>
struct AsperityLayer {
  Inner inner;
  static constexpr int kOwn = 2;
  int parameter_count() const { return inner.parameter_count() + kOwn; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    const T d = inner.eval(p, q);
    if (q.row->kind != RowKind::contact) return d;
    using std::exp;
    const int k = inner.parameter_count();
    const T carried = q.carried > T(0) ? q.carried : T(0);
    return d + p[k] * (T(1) - exp(-carried / p[k + 1]));
  }
};

inline std::vector<EffectParameter> asperity_layer_parameters(const Data& data) {
  const double Fmax = std::max(data.max_force_N, 0.1);
  return {
      {"plastic_offset_m", "m", 0.3e-6, 0.0, 20e-6, 1e-6, 5e-9, 5e-6, "asperity heights of sand grains, tenths of a um"},
      {"soft_start_force_N", "N", 0.05 * Fmax, 0.01, Fmax, 1.0, 0.011, 0.3 * Fmax,
       "a surface layer gives way well below the peak force"},
  };
}

inline EffectInstance make_asperity_layer(std::shared_ptr<const Layer> inner, const Data& data) {
  return {erase(AsperityLayer<ErasedLayer>{ErasedLayer{std::move(inner)}}), asperity_layer_parameters(data), {}};
}

}  // namespace graincal::effects
