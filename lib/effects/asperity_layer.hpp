#pragma once
// asperity_layer — the initial plastic regime as a gradual softening at low force: a
// layer of soft asperities in series with the Hertzian bulk gives way over a force scale
// F_y, after which the contact is Hertzian about an origin shifted by its full extent δ0.
//   contact rows:  δ += δ0 (1 − exp(−F̂/F_y)),   F̂ = largest force carried so far
// (crushing is permanent, so unloading does not give the layer back). The layer's curve is
// lib/laws/asperity_layer.hpp (Greenwood & Tripp 1967 J. Appl. Mech. 34, 153), the law the
// fit estimates lib/laws/hertz_plastic_offset.hpp. Its parameters keep the fit's names
// (plastic_offset_m = the laws' roughness_m, soft_start_force_N = roughness_force_N) while
// the fit and the diagnosis write them so.
// Plausible: 5 nm ≤ δ0 ≤ 5 µm (asperity heights of sand grains: tenths of a µm, Cavarretta
// et al. 2010 Géotechnique 60, 413), 11 mN ≤ F_y ≤ 0.3·F_max (a layer still giving way at the
// top of the test is not a surface layer). Fit bound F_y ≥ 10 mN: far below the window's
// lowest force (≥ 0.04 N) the layer is a sharp offset, collinear with the contact point.
// Those are the bench's numbers (0.02 N, 0.01 µm steps); other instruments get them in their
// own sensor steps (lib/effects/effect_scales.hpp): δ0 0.5..500 displacement steps, F_y ≥ 0.55
// load-cell steps.
#include <algorithm>
#include <cmath>

#include "lib/effects/effect_model.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"
#include "lib/laws/asperity_layer.hpp"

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
    const int k = inner.parameter_count();
    return d + laws::asperity_layer_compression(q.carried, p[k], p[k + 1]);
  }
};

inline std::vector<EffectParameter> asperity_layer_parameters(const Data& data) {
  // The bench's numbers in the log's sensor steps (lib/effects/effect_scales.hpp): heights
  // in displacement steps (0.01 um on the bench), forces in load-cell steps (0.02 N).
  const EffectScales s = effect_scales(data);
  const double d = s.disp(), f = s.force();
  const double Fmax = std::max(data.max_force_N, 0.1 * f);
  return {
      {"plastic_offset_m", "m", 0.3e-6 * d, 0.0, 20e-6 * d, 1e-6 * d, 5e-9 * d, 5e-6 * d,
       "asperity heights of sand grains, tenths of a um at a 0.01 um sensor step: 0.5..500 steps"},
      {"soft_start_force_N", "N", 0.05 * Fmax, 0.01 * f, Fmax, 1.0 * f, 0.011 * f, 0.3 * Fmax,
       "a surface layer gives way well below the peak force"},
  };
}

inline EffectInstance make_asperity_layer(std::shared_ptr<const Layer> inner, const Data& data) {
  return {erase(AsperityLayer<ErasedLayer>{ErasedLayer{std::move(inner)}}), asperity_layer_parameters(data), {}};
}

}  // namespace graincal::effects
