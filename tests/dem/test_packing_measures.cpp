// Love–Weber stress, coordination and rattlers against closed forms and a second method.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dem_core/system.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"

using namespace graincal;
using namespace graincal::dem;

// Simple cubic lattice, spacing s < 2r: every sphere has 6 equal contacts. σ_xx = σ_yy =
// σ_zz = (N F s)/V with F the Hertz force at δ = 2r − s, off-diagonals 0. A small sphere in
// one cube centre touches nothing: a rattler, which Z counts and Z_mech does not.
TEST(DemPackingMeasures, SimpleCubicLatticeStressAndCoordination) {
  const int n = 4;
  const double r = 0.5e-3, s = 0.99e-3, L = n * s;
  Particles p;
  p.resize(n * n * n + 1);
  std::size_t k = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < n; ++c, ++k) {
        p.x[k] = (a + 0.5) * s; p.y[k] = (b + 0.5) * s; p.z[k] = (c + 0.5) * s; p.radius[k] = r;
      }
  p.x[k] = p.y[k] = p.z[k] = 1.0 * s;  // a cube centre
  p.radius[k] = 0.1e-3;
  const Material m{50e9, 0.12, 0.23, 2650};
  EngineSettings es;
  es.threads = 1;
  es.skin_m = 0.05e-3;
  System sys(PeriodicCell::cuboid(L, L, L), p, {m}, es);
  const double N = n * n * n;
  const double F = laws::hertz_force(2 * r - s, effective_modulus(m.E_Pa, m.poisson), effective_radius(r, r));
  const double sxx = N * F * s / (L * L * L);
  const StepMeasures& st = sys.measures();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      EXPECT_NEAR(st.stress_Pa(a, b), a == b ? sxx : 0.0, 1e-10 * sxx) << a << b;
  EXPECT_NEAR(st.mean_stress_Pa, sxx, 1e-10 * sxx);
  EXPECT_NEAR(st.deviator_stress_Pa, 0.0, 1e-8 * sxx);
  EXPECT_EQ(st.contacts, std::size_t(3 * N));
  const PackingMeasures pm = sys.packing_measures();
  EXPECT_DOUBLE_EQ(st.coordination, 6.0 * N / (N + 1));
  EXPECT_DOUBLE_EQ(pm.mechanical_coordination, 6.0);
  EXPECT_DOUBLE_EQ(pm.rattler_fraction, 1.0 / (N + 1));
  EXPECT_LT(pm.unbalanced_force_ratio, 1e-10) << "a symmetric lattice is in equilibrium";
  EXPECT_NEAR(pm.elastic_energy_J, 3 * N * 0.4 * F * (2 * r - s), 1e-10 * N * F * (2 * r - s));
}

// Second method: for frictionless contacts the elastic energy U(ε) of an affinely strained
// configuration gives the stress, −∂U/∂ε_ab = V σ_ab (compression positive), by central
// differences; any configuration will do (equilibrium is not needed).
TEST(DemPackingMeasures, LoveWeberStressIsTheStrainDerivativeOfTheEnergy) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double L = 8e-3;
  const std::size_t n = 120;
  Particles p;
  p.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    p.x[i] = L * U(rng); p.y[i] = L * U(rng); p.z[i] = L * U(rng);
    p.radius[i] = 0.5e-3 * (1 + U(rng));
  }
  PeriodicCell cell;
  cell.h << L, 0.3 * L, 0.0, 0.0, L, 0.1 * L, 0.0, 0.0, L;  // triclinic on purpose
  EngineSettings es;
  es.threads = 1;
  es.contact_damping = false;
  const Material m{50e9, 0.12, 0.0, 2650};
  System sys(cell, p, {m}, es);
  ASSERT_GT(sys.measures().contacts, 50u);
  const Eigen::Matrix3d sigma = sys.measures().stress_Pa;
  const double V = cell.volume();
  auto energy = [&](const Eigen::Matrix3d& eps) {
    const Eigen::Matrix3d F = Eigen::Matrix3d::Identity() + eps;
    PeriodicCell c = sys.cell();
    c.h = F * c.h;
    Particles q = sys.particles();
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d x = F * Eigen::Vector3d(q.x[i], q.y[i], q.z[i]);
      q.x[i] = x[0]; q.y[i] = x[1]; q.z[i] = x[2];
    }
    return System(c, q, {m}, es).packing_measures().elastic_energy_J;
  };
  const double e = 1e-7;
  for (int a = 0; a < 3; ++a)
    for (int b = a; b < 3; ++b) {
      Eigen::Matrix3d d = Eigen::Matrix3d::Zero();
      d(a, b) += 0.5 * e;
      d(b, a) += 0.5 * e;
      const double dU = (energy(d) - energy(-d)) / (2 * e);
      const double s_ab = 0.5 * (sigma(a, b) + sigma(b, a));
      EXPECT_NEAR(-dU / V, s_ab, 1e-5 * sigma.norm()) << a << b;
    }
  EXPECT_NEAR(sigma(0, 1), sigma(1, 0), 1e-12 * sigma.norm()) << "normal forces only: symmetric";
}

// The rattler rule of a frictional packing (Thornton 2000): a sphere held by 2 contacts can
// carry load with friction, one with a single contact cannot. On the simple cubic lattice a
// small sphere beside a face centre touches exactly the two nearest lattice spheres, another
// near a corner touches exactly one. Z_mech keeps the first and drops the second:
// Z_mech = 2 (3N + 2) / (N + 1). (The frictionless d+1 = 4 rule would drop both.)
TEST(DemPackingMeasures, FrictionalRattlerRuleKeepsTwoContactSpheres) {
  const int n = 4;
  const double r = 0.5e-3, s = 0.99e-3, L = n * s, h = 0.2e-3, rs = 0.1e-3;
  Particles p;
  p.resize(n * n * n + 2);
  std::size_t k = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < n; ++c, ++k) {
        p.x[k] = (a + 0.5) * s; p.y[k] = (b + 0.5) * s; p.z[k] = (c + 0.5) * s; p.radius[k] = r;
      }
  // two contacts: near the face centre (s, s) of the z = s/2 layer, shifted by h towards y = s/2
  p.x[k] = s; p.y[k] = s - h; p.z[k] = 0.5 * s; p.radius[k] = rs; ++k;
  // one contact: on the body diagonal of the cell at (2s..3s)³, 0.55 mm from its lower corner
  const double u = 0.55e-3 / std::sqrt(3.0);
  p.x[k] = 2.5 * s + u; p.y[k] = 2.5 * s + u; p.z[k] = 2.5 * s + u; p.radius[k] = rs;
  EngineSettings es;
  es.threads = 1;
  es.skin_m = 0.05e-3;
  System sys(PeriodicCell::cuboid(L, L, L), p, {Material{50e9, 0.12, 0.23, 2650}}, es);
  const double N = n * n * n;
  ASSERT_EQ(sys.measures().contacts, std::size_t(3 * N + 3)) << "geometry: 2 + 1 extra contacts";
  const PackingMeasures pm = sys.packing_measures();
  EXPECT_DOUBLE_EQ(pm.mechanical_coordination, 2.0 * (3 * N + 2) / (N + 1));
  EXPECT_DOUBLE_EQ(pm.rattler_fraction, 1.0 / (N + 2));
}
