#include "dem_core/gmax/contact_network.hpp"

#include <cmath>
#include <numbers>
#include <unordered_map>

#include <Eigen/Dense>

#include "dem_core/contact/normal_law_policy.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::dem {

ContactNetwork contact_network(const System& sys) {
  const Particles& p = sys.particles();
  ContactNetwork net;
  net.particles = p.size();
  net.radius = p.radius;
  net.h = sys.cell().h;
  net.volume_m3 = sys.cell().volume();
  double vs = 0;
  for (double r : p.radius) vs += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  net.solid_fraction = vs / net.volume_m3;
  std::unordered_map<std::uint32_t, std::size_t> at;
  at.reserve(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) at[p.id[k]] = k;
  const Eigen::Matrix3d h = net.h, hinv = h.inverse();
  const auto& mats = sys.materials();
  for (const ContactRecord& c : sys.contacts()) {
    NetworkContact nc;
    nc.a = at.at(c.id_a);
    nc.b = at.at(c.id_b);
    Eigen::Vector3d dx(p.x[nc.b] - p.x[nc.a], p.y[nc.b] - p.y[nc.a], p.z[nc.b] - p.z[nc.a]);
    Eigen::Vector3d s = hinv * dx;
    for (int k = 0; k < 3; ++k) s[k] -= std::round(s[k]);
    nc.l = h * s;
    const double d = nc.l.norm();
    nc.delta = p.radius[nc.a] + p.radius[nc.b] - d;
    if (!(nc.delta > 0)) continue;
    nc.n = nc.l / d;
    nc.arm_a = p.radius[nc.a] - 0.5 * nc.delta;
    nc.arm_b = p.radius[nc.b] - 0.5 * nc.delta;
    const Material& ma = mats[p.material[nc.a]];
    const Material& mb = mats[p.material[nc.b]];
    const double E_star = effective_modulus(ma.E_Pa, ma.poisson, mb.E_Pa, mb.poisson);
    const double G_star = effective_shear_modulus(ma.E_Pa, ma.poisson, mb.E_Pa, mb.poisson);
    const double R_star = effective_radius(p.radius[nc.a], p.radius[nc.b]);
    // the System's normal law (smooth or rough Hertz): f_n, k_n, a = k_n/(2E*), dk_n/dδ
    const NormalLawPoint law = normal_law_point(sys.settings().normal_law, nc.delta, E_star, R_star);
    const double a = law.response.contact_radius_m;
    nc.kn = law.response.stiffness_N_per_m;
    nc.kt = laws::mindlin_no_slip_stiffness(G_star, a);
    nc.fn = law.response.force_N;
    nc.kt_log_slope = nc.kn > 0 ? law.stiffness_slope_N_per_m2 / nc.kn : 0.0;  // Hertz: 1/(2δ)
    const Eigen::Vector3d xi(c.xi_x, c.xi_y, c.xi_z);
    nc.ft = -nc.kt * (xi - xi.dot(nc.n) * nc.n);
    nc.mu = std::min(ma.friction, mb.friction);
    // at rest the engine's next step caps k_t ξ at μ f_n (the stored ξ can exceed it by
    // the viscous part η v_t of the last step, visible on barely touching pairs)
    const double ft = nc.ft.norm();
    if (ft > nc.mu * nc.fn && ft > 0) nc.ft *= nc.mu * nc.fn / ft;
    net.contacts.push_back(nc);
  }
  return net;
}

std::vector<bool> stable_particles(const ContactNetwork& net, int min_contacts) {
  std::vector<bool> stable(net.particles, true);
  std::vector<int> count(net.particles);
  for (bool changed = true; changed;) {
    changed = false;
    std::fill(count.begin(), count.end(), 0);
    for (const auto& c : net.contacts)
      if (stable[c.a] && stable[c.b]) { ++count[c.a]; ++count[c.b]; }
    for (std::size_t i = 0; i < net.particles; ++i)
      if (stable[i] && count[i] < min_contacts) { stable[i] = false; changed = true; }
  }
  return stable;
}

Eigen::Matrix3d network_stress(const ContactNetwork& net) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& c : net.contacts) s += (c.fn * c.n + c.ft) * c.l.transpose();
  return s / net.volume_m3;
}

}  // namespace graincal::dem
