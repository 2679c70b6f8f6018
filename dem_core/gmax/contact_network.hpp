#pragma once
// The contact network of a System frozen at one instant, as the linear response and the
// contact statistics need it: per contact the two particles, the minimum-image branch
// vector l (from a to b), the unit normal n = l/|l|, the overlap, the tangent stiffnesses
//   k_n = dF/dδ and a = k_n/(2E*) of the System's normal law (EngineSettings::normal_law:
//   smooth Hertz k_n = 2 E* √(R* δ), or rough Hertz; dem_core/contact/normal_law_policy.hpp),
//   k_t = 8 G* a (lib/laws/mindlin.hpp)
// and the elastic force of a on b, f = f_n n + f_t with f_n = F_law(δ) and
// f_t = −k_t ξ (ξ: the stored tangential spring of b relative to a; the engine's sign).
// Viscous parts are left out: the state is at rest (the prepare no-creep check); f_t is
// capped at μ f_n as the engine's next step would cap it.
// Rattlers: mechanically stable particles are found by iterated removal of those with
// fewer than `min_contacts` contacts (3 with tangential springs — two contacts leave a
// rotation about the line through the contact points; 4 for frictionless spheres).
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "dem_core/system.hpp"

namespace graincal::dem {

struct NetworkContact {
  std::size_t a, b;            // particle storage indices in the System
  Eigen::Vector3d l, n;        // branch vector (m) and unit normal, a → b
  double delta = 0;            // overlap, m
  double arm_a = 0, arm_b = 0; // centre-to-contact distances R − δ/2, m
  double kn = 0, kt = 0;       // N/m
  double kt_log_slope = 0;     // d ln k_t / dδ = (dk_n/dδ)/k_n, 1/m (Hertz: 1/(2δ))
  double fn = 0;               // N, ≥ 0
  Eigen::Vector3d ft = Eigen::Vector3d::Zero();  // N, tangential force of a on b
  double mu = 0;
};

struct ContactNetwork {
  std::vector<NetworkContact> contacts;   // every touching pair
  std::vector<double> radius;             // per particle, m
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  double volume_m3 = 0;
  double solid_fraction = 0;
  std::size_t particles = 0;
};

ContactNetwork contact_network(const System& system);

// Particles that are not rattlers: `stable[i]` true after iterated removal of those with
// fewer than min_contacts contacts among stable particles.
std::vector<bool> stable_particles(const ContactNetwork& net, int min_contacts);

// Love–Weber stress of the network's elastic forces, compression positive, Pa.
Eigen::Matrix3d network_stress(const ContactNetwork& net);

}  // namespace graincal::dem
