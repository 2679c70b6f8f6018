#pragma once
// m×m×m simple cubic lattice of spheres (radius r, periodic) as the engine's contact
// network (dem_core/gmax/contact_network.hpp): one contact per neighbour pair along x, y, z,
// each carrying the normal force f with its Hertz overlap and Hertz–Mindlin stiffnesses.
// Simple cubic at isotropic stress p: f = p d² (one contact per face of each cell).
#include <cstddef>

#include <Eigen/Dense>

#include "dem_core/gmax/contact_network.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::test {

inline dem::ContactNetwork simple_cubic_network(int m, double r, double f, double E_Pa = 70e9, double nu = 0.12) {
  dem::ContactNetwork net;
  const double R_star = effective_radius(r, r);
  const double E_star = effective_modulus(E_Pa, nu), G_star = effective_shear_modulus(E_Pa, nu);
  const double delta = laws::hertz_overlap_at_force(f, E_star, R_star);
  const double d = 2 * r - delta;
  net.h = Eigen::Matrix3d::Identity() * (m * d);
  net.volume_m3 = net.h.determinant();
  net.particles = std::size_t(m * m * m);
  net.radius.assign(net.particles, r);
  auto id = [m](int i, int j, int k) { return std::size_t(((i % m) * m + (j % m)) * m + (k % m)); };
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k)
        for (int ax = 0; ax < 3; ++ax) {
          dem::NetworkContact c;
          c.a = id(i, j, k);
          c.b = id(i + (ax == 0), j + (ax == 1), k + (ax == 2));
          c.n = Eigen::Vector3d::Unit(ax);
          c.l = d * c.n;
          c.delta = delta;
          c.arm_a = c.arm_b = r - 0.5 * delta;
          c.kn = laws::hertz_tangent_stiffness(delta, E_star, R_star);
          c.kt = laws::mindlin_no_slip_stiffness(G_star, laws::hertz_contact_radius(delta, R_star));
          c.fn = f;
          c.mu = 0.25;
          net.contacts.push_back(c);
        }
  return net;
}

}  // namespace graincal::test
