#pragma once
// The base normal law the diagnosis starts from, over the whole log (not the loading
// branch alone: drift and creep show only where time and displacement part ways).
//   contact rows:  δ = δc + δ_H(F),   δ_H(F) = (3F / (4E*√R*))^{2/3}     (Hertz 1882;
//                  Johnson 1985 eq. 4.22–4.23; kernel lib/laws/hertz.hpp, E* from
//                  lib/laws/contact_geometry.hpp)
//   free rows:     the load cell reads 0 (no contact)
// Parameters: E_Pa, contact_disp_m. The law "hertz_plastic_offset" of lib/laws is this
// base with the asperity_layer effect on it (lib/effects/asperity_layer.hpp), evaluated
// with the largest force carried so far so that unloading follows Hertz from the offset
// contact (the crushed layer does not recover).
#include "lib/effects/effect_model.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"

namespace graincal::effects {

struct HertzBase {
  double poisson = 0.12;
  double R_star_m = 1e-3;
  static constexpr int kParameters = 2;
  int parameter_count() const { return kParameters; }
  template <class T>
  T eval(const T* p, const Point<T>& q) const {
    if (q.row->kind != RowKind::contact) return T(0);
    const T E_star = effective_modulus(p[0], T(poisson));
    return p[1] + laws::hertz_overlap_at_force(q.x, E_star, T(R_star_m));
  }
};

}  // namespace graincal::effects
