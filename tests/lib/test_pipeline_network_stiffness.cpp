// Linear-response shear modulus of a contact network against closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lib/pipeline/contact_stiffness.hpp"
#include "lib/pipeline/network_stiffness.hpp"

using namespace graincal::pipeline;

namespace {

// m×m×m simple cubic lattice of spheres of radius r (spacing d = 2r), periodic; one
// contact per neighbour pair along x, y, z, each carrying force f.
ContactNetwork simple_cubic(int m, double r, double f) {
  ContactNetwork net;
  const double d = 2 * r;
  net.cell_h = Eigen::Matrix3d::Identity() * (m * d);
  net.radius_m.assign(std::size_t(m * m * m), r);
  auto id = [m](int i, int j, int k) { return std::size_t(((i % m) * m + (j % m)) * m + (k % m)); };
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < m; ++k)
        for (int a = 0; a < 3; ++a) {
          NetworkContact c;
          c.i = id(i, j, k);
          c.j = id(i + (a == 0), j + (a == 1), k + (a == 2));
          c.branch_m = {a == 0 ? d : 0.0, a == 1 ? d : 0.0, a == 2 ? d : 0.0};
          c.force_N = f;
          c.R_star_m = r / 2;
          net.contacts.push_back(c);
        }
  return net;
}

}  // namespace

TEST(PipelineNetworkStiffness, SimpleCubicShearModulusIsKtOver2d) {
  // Under ε_xy the x-contacts and y-contacts shear tangentially by γd/2; their torques on
  // each sphere cancel, so nothing relaxes and σ_xy = k_t γ d² / (2 d³): G = k_t / (2d).
  const double r = 0.5e-3, kn = 2e6, kt = 1.5e6;
  const auto net = simple_cubic(3, r, 1.0);
  const auto m = network_shear_modulus(net, [&](const NetworkContact&) { return ContactStiffness{kn, kt}; });
  const double expected = kt / (2 * 2 * r);
  EXPECT_NEAR(m.G_Pa, expected, 1e-6 * expected);
  for (double g : m.G_planes_Pa) EXPECT_NEAR(g, expected, 1e-6 * expected);
  EXPECT_NEAR(m.G_affine_Pa, expected, 1e-6 * expected);
  EXPECT_EQ(m.contacts, net.contacts.size());
}

TEST(PipelineNetworkStiffness, RelaxationNeverStiffensADisorderedNetwork) {
  // Minimum of the energy over u, θ: the relaxed G is at most the affine (Voigt) one.
  auto net = simple_cubic(3, 0.5e-3, 1.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.3, 3.0);
  std::vector<double> kn(net.contacts.size()), kt(net.contacts.size());
  for (std::size_t c = 0; c < kn.size(); ++c) kn[c] = 1e6 * u(rng), kt[c] = 1e6 * u(rng);
  std::size_t next = 0;
  std::map<std::pair<std::size_t, std::size_t>, std::size_t> index;
  for (const auto& c : net.contacts) index[{c.i, c.j}] = next++;
  const auto m = network_shear_modulus(net, [&](const NetworkContact& c) {
    const std::size_t k = index.at({c.i, c.j});
    return ContactStiffness{kn[k], kt[k]};
  });
  EXPECT_GT(m.G_Pa, 0.0);
  EXPECT_LT(m.G_Pa, m.G_affine_Pa * (1 - 1e-3));  // heterogeneous springs: strictly relaxes
}

TEST(PipelineNetworkStiffness, HertzNetworkScalesAsForceToTheOneThird) {
  // k_n, k_t ∝ a ∝ F^{1/3} on a fixed network: G(8F) = 2 G(F) exactly (n = 1/3).
  StiffnessParameters hertz;
  hertz.E_Pa = 70e9;
  const auto g1 = network_shear_modulus(simple_cubic(2, 0.5e-3, 0.1), make_stiffness_law(hertz)).G_Pa;
  const auto g8 = network_shear_modulus(simple_cubic(2, 0.5e-3, 0.8), make_stiffness_law(hertz)).G_Pa;
  EXPECT_NEAR(g8 / g1, 2.0, 1e-9);
}

TEST(PipelineNetworkStiffness, RoughContactsSteepenTheExponentAtLowForceOnly) {
  StiffnessParameters rough;
  rough.E_Pa = 70e9;
  rough.roughness_m = 0.4e-6;
  rough.roughness_force_N = 0.25;
  auto G = [&](double f) { return network_shear_modulus(simple_cubic(2, 0.5e-3, f), make_stiffness_law(rough)).G_Pa; };
  const double n_low = std::log(G(0.5) / G(0.25)) / std::log(2.0);  // F_r .. 2F_r: the layer flattens
  const double n_high = std::log(G(40.0) / G(20.0)) / std::log(2.0);
  EXPECT_GT(n_low, 0.45);               // markedly steeper than Hertz's 1/3
  EXPECT_NEAR(n_high, 1.0 / 3.0, 1e-6);  // the asperity layer is flat: Hertz again
}

TEST(PipelineNetworkStiffness, RejectsAContactToAMissingParticle) {
  auto net = simple_cubic(2, 0.5e-3, 1.0);
  net.contacts[0].j = 99;
  EXPECT_THROW(network_shear_modulus(net, [](const NetworkContact&) { return ContactStiffness{1, 1}; }),
               std::invalid_argument);
}
