#pragma once
// Normal contact of a real grain pair: an asperity layer in series with Hertz.
//
// A grain's surface carries asperities far softer than the bulk; the first tenths of a
// newton crush them, after which the bulk contact is Hertzian but displaced by the
// layer's full extent δ0 (the "initial plastic regime"). In series the force is common
// and the displacements add:
//   x_c(F) = x0 + δ0 (1 − exp(−F̂/F_c)) + s + δ_H(F),   F̂ = max(F, largest F carried)
// with δ_H(F) = (3F / (4E*√R*))^{2/3} (Hertz, lib/laws/hertz.hpp), x0 the point of first
// touch and s the permanent extra offset of creep and broken asperities. The layer's
// stiffness starts at F_c/δ0 (soft) and the layer is 95 % crushed at 3F_c. Crushing is
// permanent, so unloading (and reloading below the largest force) follows Hertz from
// the offset contact: at high force F ≈ Hertz(x − x0 − δ0).
// The layer's curve is lib/laws/asperity_layer.hpp (δ0 = δ_r = roughness_m, F_c = F_r =
// roughness_force_N). x_c plus the frame's C·F is
// strictly increasing in F, so "arm position → force" inverts by bisection (the laws'
// inversion solves the contact alone; here the frame and the carried force enter too).
#include <cmath>

#include "lib/laws/asperity_layer.hpp"
#include "lib/laws/hertz.hpp"

namespace graincal::apparatus {

class AsperityLayerContact {
 public:
  // roughness_m, roughness_force_N: the layer's δ_r and F_r (the config's grain
  // plastic_offset_m and asperity_crush_force_N)
  AsperityLayerContact(double E_star_Pa, double R_star_m, double contact_point_m, double roughness_m,
                       double roughness_force_N)
      : E_star_(E_star_Pa), R_star_(R_star_m), x0_(contact_point_m), roughness_(roughness_m),
        roughness_force_(roughness_force_N) {}

  // Layer compression if the contact now carries F (and has carried largest_force_ before).
  double layer_compression_m(double force_N) const {
    const double carried = std::max(force_N, largest_force_);
    if (roughness_ <= 0.0) return 0.0;
    return laws::asperity_layer_compression(carried, roughness_, roughness_force_);
  }

  // Contact displacement (from the arm's start) at which the contact carries F ≥ 0.
  double contact_disp_at_force(double force_N) const {
    return x0_ + layer_compression_m(force_N) + extra_offset_m_ +
           laws::hertz_overlap_at_force(force_N, E_star_, R_star_);
  }

  // Force when the arm stands at arm_m with a frame compliance C in series:
  // solves arm = x_c(F) + C·F for F ≥ 0 by bisection (h(F) is increasing).
  double force_at_arm(double arm_m, double compliance_m_per_N) const {
    auto h = [&](double F) { return contact_disp_at_force(F) + compliance_m_per_N * F - arm_m; };
    if (h(0.0) >= 0.0) return 0.0;
    // Layer, offset and C·F are ≥ 0, so δ_H(F) ≤ arm − x0: F ≤ Hertz(arm − x0).
    double lo = 0.0;
    double hi = laws::hertz_force(arm_m - x0_, E_star_, R_star_);
    for (int i = 0; i < 200 && hi - lo > 1e-16 * hi; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (mid <= lo || mid >= hi) break;
      (h(mid) < 0.0 ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  }

  // The contact has carried F: crushing up to it is now permanent.
  void carry(double force_N) { largest_force_ = std::max(largest_force_, force_N); }
  // Creep or a broken asperity: a permanent offset added to the layer's.
  void add_permanent_offset(double offset_m) { extra_offset_m_ += offset_m; }

  double largest_force_N() const { return largest_force_; }
  double extra_offset_m() const { return extra_offset_m_; }
  // Plastic offset now: what unloading to zero force leaves beyond the touch point.
  double plastic_offset_now_m() const { return layer_compression_m(0.0) + extra_offset_m_; }
  double E_star() const { return E_star_; }
  double R_star() const { return R_star_; }

 private:
  double E_star_, R_star_, x0_, roughness_, roughness_force_;
  double largest_force_ = 0.0;
  double extra_offset_m_ = 0.0;
};

}  // namespace graincal::apparatus
