// G_max of a sample for a chosen contact law through the engine's linear response
// (tools/pipeline/sample_gmax.hpp): closed forms on a simple cubic lattice, the engine's
// own stiffnesses recovered for the smooth law, and the rough law's low-force steepening.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/lib/test_pipeline_lattice.hpp"
#include "tools/pipeline/sample_gmax.hpp"

using namespace graincal;

TEST(PipelineSampleGmax, SimpleCubicShearModulusIsKtOver2d) {
  // Under ε_xy the x- and y-contacts shear tangentially by γd/2 and their torques on each
  // sphere cancel: nothing relaxes, σ_xy = k_t γ d²/(2d³), G = k_t/(2d). The pre-stress
  // terms (normal forces turning with the branches) change it by O(f_n/(k_t d)) < 1e-3 here.
  const double r = 0.5e-3, f = 0.2;
  const auto net = test::simple_cubic_network(3, r, f);
  pipeline::StiffnessParameters hm;
  hm.E_Pa = 70e9;
  const auto m = pipeline_tool::sample_shear_modulus(net, hm);
  const double d = net.contacts[0].l.norm(), kt = net.contacts[0].kt;
  const double expected = kt / (2 * d);
  ASSERT_TRUE(m.valid) << m.note;
  EXPECT_NEAR(m.G_Pa, expected, 1e-3 * expected);
  for (double g : m.G_planes_Pa) EXPECT_NEAR(g, m.G_Pa, 1e-9 * m.G_Pa);  // cubic symmetry
  EXPECT_EQ(m.contacts, net.contacts.size());
  EXPECT_EQ(m.rattlers, 0u);
}

TEST(PipelineSampleGmax, SmoothLawReproducesTheEngineStiffnesses) {
  // Second method: the lattice carries the engine's k_n = 2E*a, k_t = 8G*a from its overlap;
  // the law evaluated at the contact force must give the same springs and the same G.
  const auto net = test::simple_cubic_network(2, 0.6e-3, 0.35, 61e9);
  pipeline::StiffnessParameters hm;
  hm.E_Pa = 61e9;
  const auto relawed = pipeline_tool::with_contact_law(net, hm);
  for (std::size_t c = 0; c < net.contacts.size(); ++c) {
    EXPECT_NEAR(relawed.contacts[c].kn / net.contacts[c].kn, 1.0, 1e-12);
    EXPECT_NEAR(relawed.contacts[c].kt / net.contacts[c].kt, 1.0, 1e-12);
  }
  const auto engine = dem::linear_response(net, pipeline_tool::sample_gmax_settings());
  const auto ours = pipeline_tool::sample_shear_modulus(net, hm);
  EXPECT_NEAR(ours.G_Pa / pipeline_tool::moduli_of(engine).G_Pa, 1.0, 1e-10);
}

TEST(PipelineSampleGmax, HertzNetworkScalesAsForceToTheOneThird) {
  // k_n, k_t ∝ a ∝ F^{1/3} on a fixed network: G(8F) = 2 G(F) (n = 1/3), up to the
  // pre-stress terms (∝ F, relative size f_n/(k_t d) < 1e-3 here).
  pipeline::StiffnessParameters hertz;
  hertz.E_Pa = 70e9;
  const double g1 = pipeline_tool::sample_shear_modulus(test::simple_cubic_network(2, 0.5e-3, 0.1), hertz).G_Pa;
  const double g8 = pipeline_tool::sample_shear_modulus(test::simple_cubic_network(2, 0.5e-3, 0.8), hertz).G_Pa;
  EXPECT_NEAR(g8 / g1, 2.0, 2e-3);
}

TEST(PipelineSampleGmax, RoughContactsSteepenTheExponentAtLowForceOnly) {
  pipeline::StiffnessParameters rough;
  rough.E_Pa = 70e9;
  rough.roughness_m = 0.4e-6;
  rough.roughness_force_N = 0.25;
  auto G = [&](double f) {
    return pipeline_tool::sample_shear_modulus(test::simple_cubic_network(2, 0.5e-3, f), rough).G_Pa;
  };
  const double n_low = std::log(G(0.5) / G(0.25)) / std::log(2.0);  // F_r .. 2F_r: the layer flattens
  const double n_high = std::log(G(40.0) / G(20.0)) / std::log(2.0);
  EXPECT_GT(n_low, 0.45);               // markedly steeper than Hertz's 1/3
  EXPECT_NEAR(n_high, 1.0 / 3.0, 5e-3);  // the asperity layer is flat: Hertz again (pre-stress aside)
}

TEST(PipelineSampleGmax, PerParticleModuliEnterThroughThePairModulus) {
  // Every particle at E: the same as the scalar E. Doubling every E doubles k_n, k_t at a
  // fixed force only through a ∝ (F/E*)^{1/3}: G ∝ E*^{2/3}.
  const auto net = test::simple_cubic_network(2, 0.5e-3, 0.3);
  pipeline::StiffnessParameters p;
  p.E_Pa = 60e9;
  const double g = pipeline_tool::sample_shear_modulus(net, p).G_Pa;
  std::vector<double> E(net.particles, 60e9);
  p.particle_E_Pa = &E;
  EXPECT_NEAR(pipeline_tool::sample_shear_modulus(net, p).G_Pa / g, 1.0, 1e-12);
  E.assign(net.particles, 120e9);
  EXPECT_NEAR(pipeline_tool::sample_shear_modulus(net, p).G_Pa / g, std::pow(2.0, 2.0 / 3.0), 2e-3);
}
