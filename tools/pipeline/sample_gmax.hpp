#pragma once
// G_max of a DEM sample for any contact law, by the engine's own linear response
// (dem_core/gmax/linear_response.hpp: stiffness matrix of the frozen packing, rattlers
// removed, geometric pre-stress terms, relaxation of translations and rotations).
// The network keeps the engine's forces (f_n, f_t: statics at p′); only k_n and k_t are
// replaced by the law's values at each contact's f_n (lib/pipeline/contact_stiffness.hpp),
// so one prepared sample gives the smooth-Hertz and the rough-Hertz G_max force-matched,
// and the calibration's evaluations stay cheap (one sparse factorisation each).
// Settings: the sticking response (G_max: no sliding at small strain), geometric terms on,
// the engine's Δk_t ξ term off — it assumes k_t ∝ δ^½ (smooth Hertz), which the rough law
// does not have; for the smooth law it changes G by < 0.1 % (pipeline.json
// dem.gmax_cross_check compares with the engine's unmodified linear response).
// G = mean of the three shear moduli C44, C55, C66 (Voigt, engineering shear).
// Header-only: the pipeline (tools/) and its tests share it; lib/ never includes dem_core.
#include <array>
#include <string>

#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/pipeline/contact_stiffness.hpp"

namespace graincal::pipeline_tool {

struct SampleModuli {
  double G_Pa = 0;                             // relaxed, mean of C44, C55, C66
  std::array<double, 3> G_planes_Pa{0, 0, 0};  // C44 (yz), C55 (xz), C66 (xy)
  double G_affine_Pa = 0;                      // the same without relaxation
  bool valid = false;
  std::string note;
  std::size_t contacts = 0, rattlers = 0;
};

// The network with k_n, k_t from the law at each contact's elastic normal force.
inline dem::ContactNetwork with_contact_law(const dem::ContactNetwork& net, const pipeline::StiffnessParameters& p) {
  dem::ContactNetwork out = net;
  for (auto& c : out.contacts) {
    const double R_star = effective_radius(net.radius[c.a], net.radius[c.b]);
    const pipeline::ContactStiffness k = pipeline::contact_stiffness(c.fn, R_star, c.a, c.b, p);
    c.kn = k.kn_N_per_m;
    c.kt = k.kt_N_per_m;
  }
  return out;
}

inline dem::LinearResponseSettings sample_gmax_settings() {
  dem::LinearResponseSettings s;
  s.active_set = false;
  s.geometric_terms = true;
  s.engine_tangential_terms = false;
  return s;
}

inline SampleModuli moduli_of(const dem::LinearResponseResult& r) {
  SampleModuli m;
  const auto& C = r.stick.C;
  m.G_planes_Pa = {C(3, 3), C(4, 4), C(5, 5)};
  m.G_Pa = (C(3, 3) + C(4, 4) + C(5, 5)) / 3.0;
  m.G_affine_Pa = (r.affine.C(3, 3) + r.affine.C(4, 4) + r.affine.C(5, 5)) / 3.0;
  m.valid = r.stick.valid;
  m.note = r.stick.note;
  m.contacts = r.contacts;
  m.rattlers = r.rattlers;
  return m;
}

inline SampleModuli sample_shear_modulus(const dem::ContactNetwork& net, const pipeline::StiffnessParameters& p) {
  return moduli_of(dem::linear_response(with_contact_law(net, p), sample_gmax_settings()));
}

}  // namespace graincal::pipeline_tool
