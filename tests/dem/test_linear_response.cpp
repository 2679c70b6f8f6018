// Linear response (stiffness matrix) of DEM packings against independent references:
//  - a compressed FCC crystal: every sphere is a centre of symmetry, so the non-affine
//    relaxation vanishes and the relaxed moduli equal the affine ones (exact); with normal
//    springs only C11 = 2k_n/a, C12 = C44 = k_n/a, and on the triaxial path along a cube
//    axis G = (C11 − C12)/2 = k_n/(2a) (Born–Huang);
//  - a simple cubic lattice of spheres overlapping by δ, built as a System so that the
//    contact network's k_n, k_t and f_n come from the engine: against Hertz–Mindlin in
//    closed form (Johnson 1985: k_n = 2E*a, k_t = 8G*a, f_n = 4/3 E*√R* δ^{3/2}), and
//    C66 = k_t/(2s), C11 = k_n/s, C12 = 0 exactly for bare springs; with the engine's
//    pre-stress terms C66 = k_t/(2s) − p′ and C12 = p′ (derived below);
//  - the affine tensor of the random packing against its definition, summed here over the
//    contacts (Walton's contact springs, no rotations): every component, and its triaxial
//    G derived here from the tensor; its isotropic (Voigt) average against Walton's (1987)
//    moduli;
//  - the second method on the same random packing: the strain probe (a drained triaxial
//    load–unload in the DEM, dem_core/gmax/strain_probe.hpp). Its unload slope is the
//    all-sticking response (within the probe's 3% rate and servo error, see
//    tests/dem/test_strain_probe.cpp), its first-loading slope the active set's;
//  - the relaxed tensor of the bare (symmetric, positive semi-definite) network lies below
//    the affine one in the Loewner order (minimum potential energy: C_affine − C_relaxed is
//    positive semi-definite), and sliding contacts only soften it;
//  - the two solvers (CHOLMOD-preconditioned BiCGSTAB on K, and Eigen's SparseLU on K)
//    give the same tensors, sticking and with the active set.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/Eigenvalues>

#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/gmax/contact_statistics.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/gmax/strain_probe.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "tests/dem/gmax_test_sample.hpp"
#include "tests/dem/rattlers_reference.hpp"

using namespace graincal::dem;

namespace {
System fcc_crystal(int cells, double R, double overlap) {
  const double nn = 2 * R - overlap, a = nn * std::sqrt(2.0);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  Particles p;
  p.resize(std::size_t(4 * cells * cells * cells));
  std::size_t k = 0;
  for (int i = 0; i < cells; ++i)
    for (int j = 0; j < cells; ++j)
      for (int l = 0; l < cells; ++l)
        for (const auto& b : basis) {
          p.x[k] = (i + b[0] + 0.25) * a;
          p.y[k] = (j + b[1] + 0.25) * a;
          p.z[k] = (l + b[2] + 0.25) * a;
          p.radius[k] = R;
          ++k;
        }
  EngineSettings e;
  e.threads = 1;
  return System(PeriodicCell::cuboid(cells * a, cells * a, cells * a), std::move(p),
                {Material{5e9, 0.12, 0.23, 2650.0}}, e);
}

// A simple cubic lattice of equal spheres (spacing a = 2R − δ, n³ spheres, periodic), its
// lattice axes e1, e3 turned by 45° about y so that the triaxial axis z lies along
// (e1 + e3)/√2. Sticking, with bare springs (no pre-stress terms), it is exactly affine
// (every sphere is a centre of symmetry, and the torques of the e1 and e3 contacts cancel):
// cubic, C11 = k_n/a, C12 = 0, C44 = k_t/(2a), and on the triaxial path (lateral normal
// stresses held, cell shear strains zero) G = 4 C11 C44/(3 C11 + 2 C44) = 2 k_n k_t/(a (3 k_n + k_t)),
// 0 without tangential springs. The e1 and e3 contacts carry a pre-shear τ13 at the Coulomb
// limit, |f_t| = μ f_n (f_t along ±e3 at e1 contacts and ±e1 at e3 contacts: torque- and
// force-balanced); the e2 contacts carry none. `sign` sets τ13 with (+1) or against (−1)
// the shear that the triaxial loading adds.
ContactNetwork preloaded_cubic_lattice(int n, double R, double delta, double mu, double sign) {
  const double E = 5e9, nu = 0.12;
  const double Es = graincal::effective_modulus(E, nu, E, nu);
  const double Gs = graincal::effective_shear_modulus(E, nu, E, nu);
  const double Rs = R / 2, ac = std::sqrt(Rs * delta), a = 2 * R - delta;
  const double kn = 2 * Es * ac, kt = 8 * Gs * ac, fn = 4.0 / 3.0 * Es * std::sqrt(Rs) * std::pow(delta, 1.5);
  const double c = std::sqrt(0.5);
  const Eigen::Vector3d e[3] = {{c, 0, -c}, {0, 1, 0}, {c, 0, c}};  // lattice axes in the cell frame
  ContactNetwork net;
  net.particles = std::size_t(n * n * n);
  net.radius.assign(net.particles, R);
  net.volume_m3 = double(net.particles) * a * a * a;
  net.solid_fraction = double(net.particles) * 4.0 / 3.0 * M_PI * R * R * R / net.volume_m3;
  const auto id = [n](int i, int j, int k) { return std::size_t(((i + n) % n) * n * n + ((j + n) % n) * n + (k + n) % n); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (int ax = 0; ax < 3; ++ax) {
          NetworkContact nc;
          nc.a = id(i, j, k);
          nc.b = id(i + (ax == 0), j + (ax == 1), k + (ax == 2));
          nc.n = e[ax];
          nc.l = a * e[ax];
          nc.delta = delta;
          nc.arm_a = nc.arm_b = R - delta / 2;
          nc.kn = kn;
          nc.kt = kt;
          nc.kt_log_slope = 1 / (2 * delta);
          nc.fn = fn;
          nc.mu = mu;
          // f_t of a on b: along −e3 (−e1) drives the shear that triaxial compression along z adds
          if (ax == 0) nc.ft = -sign * mu * fn * e[2];
          if (ax == 2) nc.ft = -sign * mu * fn * e[0];
          net.contacts.push_back(nc);
        }
  return net;
}

// --- references written out here, from their definitions -------------------------------

using graincal::test::non_rattlers;

// The affine stiffness of the bare spring network (Walton's contacts: k_n n nᵀ + k_t P, no
// particle rotations, no pre-stress), Voigt order xx yy zz yz xz xy with engineering shear,
// compression positive: column J is the stress (1/V) Σ Δf ⊗ l, symmetrised, under the unit
// strain J, Δf = −k_n n (n·Δ) − k_t (Δ − n (n·Δ)) and Δ = −ε l the affine displacement of b
// relative to a.
Voigt6 affine_bare_tensor(const ContactNetwork& net, bool frictionless) {
  const std::vector<bool> keep = non_rattlers(net);
  static const int ij[6][2] = {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}};
  Voigt6 C = Voigt6::Zero();
  for (int J = 0; J < 6; ++J) {
    Eigen::Matrix3d eps = Eigen::Matrix3d::Zero();
    if (J < 3) eps(J, J) = 1;
    else eps(ij[J][0], ij[J][1]) = eps(ij[J][1], ij[J][0]) = 0.5;
    Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
    for (const auto& c : net.contacts) {
      if (!keep[c.a] || !keep[c.b]) continue;
      const Eigen::Vector3d d = -eps * c.l, dn = c.n.dot(d) * c.n;
      const Eigen::Vector3d df = -c.kn * dn - (frictionless ? 0.0 : c.kt) * (d - dn);
      sigma += df * c.l.transpose();
    }
    const Eigen::Matrix3d sym = 0.5 * (sigma + sigma.transpose()) / net.volume_m3;
    for (int I = 0; I < 6; ++I) C(I, J) = sym(ij[I][0], ij[I][1]);
  }
  return C;
}

// G on the drained triaxial path along z: axial strain 1, lateral stresses zero, cell shear
// strains zero; G = Δq / (3 Δε_q) with q = σ_z − (σ_x + σ_y)/2, ε_q = (2/3)(ε_z − (ε_x + ε_y)/2).
double triaxial_G(const Voigt6& C) {
  Eigen::Matrix2d A;
  A << C(0, 0), C(0, 1), C(1, 0), C(1, 1);
  const Eigen::Vector2d lateral = A.inverse() * Eigen::Vector2d(-C(0, 2), -C(1, 2));
  Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
  e << lateral[0], lateral[1], 1, 0, 0, 0;
  const Eigen::Matrix<double, 6, 1> s = C * e;
  return (s[2] - 0.5 * (s[0] + s[1])) / (3 * (2.0 / 3.0) * (e[2] - 0.5 * (e[0] + e[1])));
}

// Hertz–Mindlin between equal spheres of radius R at overlap δ (Johnson 1985, §4.2, §7.2).
struct HertzMindlin {
  double kn, kt, fn;
};
HertzMindlin hertz_mindlin(double E, double nu, double R, double delta) {
  const double Es = E / (2 * (1 - nu * nu));            // 1/E* = 2(1 − ν²)/E
  const double Gs = E / (2 * (1 + nu)) / (2 * (2 - nu)); // 1/G* = 2(2 − ν)/G
  const double Rs = R / 2, a = std::sqrt(Rs * delta);
  return {2 * Es * a, 8 * Gs * a, 4.0 / 3.0 * Es * std::sqrt(Rs) * std::pow(delta, 1.5)};
}

// A simple cubic lattice n³ of spheres R, spacing s = 2R − δ, axis-aligned, at rest.
System simple_cubic_lattice(int n, double R, double delta, double E, double nu) {
  const double s = 2 * R - delta;
  Particles p;
  p.resize(std::size_t(n * n * n));
  std::size_t k = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int l = 0; l < n; ++l, ++k) {
        p.x[k] = (i + 0.5) * s;
        p.y[k] = (j + 0.5) * s;
        p.z[k] = (l + 0.5) * s;
        p.radius[k] = R;
      }
  EngineSettings e;
  e.threads = 1;
  return System(PeriodicCell::cuboid(n * s, n * s, n * s), std::move(p), {Material{E, nu, 0.23, 2650.0}}, e);
}

class LinearResponseRandom : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { sys_ = new System(gmax_testing::gmax_test_sample()); }
  static void TearDownTestSuite() { delete sys_; }
  static System* sys_;
};
System* LinearResponseRandom::sys_ = nullptr;
}  // namespace

TEST(LinearResponseFcc, RelaxedEqualsAffineAndCubicSymmetry) {
  System sys = fcc_crystal(3, 1e-3, 2e-6);
  const ContactNetwork net = contact_network(sys);
  ASSERT_EQ(net.contacts.size(), 108u * 12u / 2u);
  const LinearResponseResult r = linear_response(net);
  ASSERT_TRUE(r.stick.valid) << r.stick.note;
  EXPECT_EQ(r.rattlers, 0u);
  EXPECT_EQ(r.zero_modes_stick, 0u);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      EXPECT_NEAR(r.stick.C(i, j), r.affine.C(i, j), 1e-7 * r.affine.C(0, 0)) << i << "," << j;
  // cubic: C11 = C22 = C33, C44 = C55 = C66
  EXPECT_NEAR(r.stick.C(0, 0), r.stick.C(2, 2), 1e-9 * r.stick.C(0, 0));
  EXPECT_NEAR(r.stick.C(3, 3), r.stick.C(5, 5), 1e-9 * r.stick.C(3, 3));
  // normal springs only, FCC nearest neighbours, no pre-stress term:
  // C11 = 2 k_n / a_lat, C12 = C44 = k_n / a_lat (Born–Huang; k_n = 2E*√(R*δ))
  LinearResponseSettings fr;
  fr.frictionless = true;
  fr.geometric_terms = false;
  const LinearResponseResult f = linear_response(net, fr);
  const double Es = 5e9 / (2 * (1 - 0.12 * 0.12));
  const double kn = 2 * Es * std::sqrt(0.5e-3 * 2e-6);
  const double alat = (2e-3 - 2e-6) * std::sqrt(2.0);
  EXPECT_NEAR(f.stick.C(0, 0), 2 * kn / alat, 1e-6 * kn / alat);
  EXPECT_NEAR(f.stick.C(0, 1), kn / alat, 1e-6 * kn / alat);
  EXPECT_NEAR(f.stick.C(3, 3), kn / alat, 1e-6 * kn / alat);
  // the triaxial path along a cube axis: G = (C11 − C12)/2 = k_n/(2a), relaxed = affine
  EXPECT_NEAR(f.stick.G_triaxial_Pa, kn / (2 * alat), 1e-6 * kn / alat);
  EXPECT_NEAR(f.affine.G_triaxial_Pa, kn / (2 * alat), 1e-6 * kn / alat);
  EXPECT_NEAR(triaxial_G(f.stick.C), kn / (2 * alat), 1e-6 * kn / alat);  // the reference's own check
}

TEST_F(LinearResponseRandom, AffineIsotropicAverageIsWaltonAtTheContacts) {
  const ContactNetwork net = contact_network(*sys_);
  const WaltonModuli w = walton_moduli(net);
  LinearResponseSettings s;
  s.geometric_terms = false;
  s.engine_tangential_terms = false;  // Walton's contacts: k_n and k_t springs only
  s.active_set = false;
  const LinearResponseResult r = linear_response(net, s);
  EXPECT_NEAR(r.affine.G_isotropic_Pa, w.G_no_slip_Pa, 1e-9 * w.G_no_slip_Pa);
  EXPECT_NEAR(r.affine.K_isotropic_Pa, w.K_Pa, 1e-9 * w.K_Pa);
  s.frictionless = true;
  const LinearResponseResult f = linear_response(net, s);
  ASSERT_TRUE(f.affine.valid) << f.affine.note;
  EXPECT_NEAR(f.affine.G_isotropic_Pa, w.G_frictionless_Pa, 1e-9 * w.G_frictionless_Pa);
  EXPECT_NEAR(f.affine.G_isotropic_Pa, 0.6 * f.affine.K_isotropic_Pa, 1e-9 * f.affine.K_isotropic_Pa);
  // every component of the affine tensor, with and without tangential springs, against the
  // sum over the contacts written out here; the triaxial-path G (which sees the fabric,
  // not only its isotropic average) against the reference tensor's
  for (const bool frictionless : {false, true}) {
    const Voigt6 ref = affine_bare_tensor(net, frictionless);
    const Voigt6& C = frictionless ? f.affine.C : r.affine.C;
    const double scale = ref.cwiseAbs().maxCoeff();
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        EXPECT_NEAR(C(i, j), ref(i, j), 1e-9 * scale) << i << "," << j << (frictionless ? " frictionless" : " no-slip");
    const double G_ref = triaxial_G(ref);
    EXPECT_NEAR((frictionless ? f : r).affine.G_triaxial_Pa, G_ref, 1e-9 * G_ref);
  }
  std::printf("  affine frictionless G (triaxial path) / Walton frictionless = %.4f\n",
              f.affine.G_triaxial_Pa / w.G_frictionless_Pa);
}

TEST_F(LinearResponseRandom, FrictionlessNetworkOfAFrictionalPackingIsAMechanism) {
  // Z ≈ 5 < 6 (the isostatic count of frictionless spheres): without tangential springs
  // the network has floppy modes and no shear stiffness: detected, no number given.
  LinearResponseSettings s;
  s.frictionless = true;
  const LinearResponseResult f = linear_response(*sys_, s);
  EXPECT_GT(f.zero_modes_stick, 0u);
  EXPECT_FALSE(f.stick.valid);
  EXPECT_NE(f.stick.note.find("mechanism"), std::string::npos) << f.stick.note;
}

// The second method on the same state: the strain probe with the real μ. Its unload slope
// is the all-sticking response (on a reversal every contact sticks again), its load slope
// the first-loading one. The linear response's sticking G must match the unload slope
// within the probe's own 3% (its rate and servo error: tests/dem/test_strain_probe.cpp),
// and the active set's G the load slope: from above by at most that 3%, from below by at
// most 7% — the active set is the tangent at ε → 0, the probe's slope a fit over its ramp
// (to ε_q ~ 1e-6), on which more contacts reach the Coulomb limit. How well this tells first
// loading from sticking depends on how many contacts are at the limit: on the sample that
// the preparation before commit b3b52a5 made (56 sliding, G_stick/G_active 1.126) the probe gave load/active 0.967, and the
// window excluded the sticking value; with the preparation that also servoes the shear
// stresses, few contacts end at the limit (2 slide, G_stick/G_active 1.002), and the check
// is of the two methods' first-loading values only. (A state with many contacts at the
// limit — the committed 500-sphere state re-equilibrated at μ 0.1, 14% at the limit and 42%
// within 1% of it — is no test of a tangent: its load slope over 1e-6 is 0.82 of the active
// set's, and its unload slope 0.73 of the sticking one, contacts sliding on the way back.)
TEST_F(LinearResponseRandom, StickingAndFirstLoadingMatchTheStrainProbe) {
  const ContactNetwork net = contact_network(*sys_);
  const LinearResponseResult r = linear_response(net);
  ASSERT_TRUE(r.stick.valid) << r.stick.note;
  ASSERT_TRUE(r.has_active);
  ASSERT_TRUE(r.active_settled) << r.active_iterations << " iterations";
  ASSERT_TRUE(r.active.valid) << r.active.note;
  const StrainProbeResult pr = strain_probe(to_state(*sys_), StrainProbeSettings{});
  ASSERT_TRUE(pr.valid) << pr.note;
  EXPECT_NEAR(pr.G_unload_Pa / r.stick.G_triaxial_Pa, 1.0, 0.03);
  EXPECT_LT(pr.G_load_Pa / r.active.G_triaxial_Pa, 1.03);
  EXPECT_GT(pr.G_load_Pa / r.active.G_triaxial_Pa, 0.93);
  EXPECT_LE(pr.G_load_Pa, pr.G_unload_Pa * 1.01);  // first loading is not stiffer than reversal
  std::printf("  probe (mu 0.23): unload %.5g Pa / linear stick %.5g = %.4f; load %.5g / active set %.5g = %.4f "
              "(%zu sliding in the linear response, up to %zu in the probe; stick/active %.4f)\n",
              pr.G_unload_Pa, r.stick.G_triaxial_Pa, pr.G_unload_Pa / r.stick.G_triaxial_Pa, pr.G_load_Pa,
              r.active.G_triaxial_Pa, pr.G_load_Pa / r.active.G_triaxial_Pa, r.sliding_contacts,
              pr.max_sliding_contacts, r.stick.G_triaxial_Pa / r.active.G_triaxial_Pa);
}

TEST_F(LinearResponseRandom, RelaxedBelowAffineAndSlidingSoftens) {
  const ContactNetwork net = contact_network(*sys_);
  const WaltonModuli w = walton_moduli(net);
  const LinearResponseResult r = linear_response(net);
  ASSERT_TRUE(r.stick.valid) << r.stick.note;
  EXPECT_LT(r.stick.G_triaxial_Pa, r.affine.G_triaxial_Pa);
  EXPECT_LT(r.stick.K_isotropic_Pa, r.affine.K_isotropic_Pa * 1.0001);
  ASSERT_TRUE(r.has_active);
  ASSERT_TRUE(r.active.valid) << r.active.note;
  EXPECT_LE(r.active.G_triaxial_Pa, r.stick.G_triaxial_Pa * (1 + 1e-9));
  EXPECT_LE(r.sliding_contacts, r.near_limit_contacts);
  // the bare network (symmetric, positive semi-definite K): the relaxed tensor is below the
  // affine one in the Loewner order — minimum potential energy, for every strain, not only
  // on the triaxial path
  LinearResponseSettings bare;
  bare.geometric_terms = false;
  bare.engine_tangential_terms = false;
  bare.active_set = false;
  const LinearResponseResult b = linear_response(net, bare);
  ASSERT_TRUE(b.stick.valid) << b.stick.note;
  const Voigt6 D = b.affine.C - b.stick.C;
  const Eigen::SelfAdjointEigenSolver<Voigt6> eig(0.5 * (D + D.transpose()));
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-9 * b.affine.C.cwiseAbs().maxCoeff()) << eig.eigenvalues().transpose();
  // the pre-stress term softens (repulsive forces): a small effect, p′/G ~ 1e-3
  LinearResponseSettings ng;
  ng.geometric_terms = false;
  ng.active_set = false;
  const LinearResponseResult g = linear_response(net, ng);
  EXPECT_GT(g.stick.G_triaxial_Pa, r.stick.G_triaxial_Pa);
  EXPECT_LT(g.stick.G_triaxial_Pa, 1.05 * r.stick.G_triaxial_Pa);
  std::printf("  random packing: Z %.2f  phi %.4f  rattlers %zu  G affine %.4g  stick %.4g  active %.4g (%zu sliding)  Walton no-slip %.4g  frictionless %.4g Pa (stick/no-slip %.3f)\n",
              2.0 * double(r.contacts) / double(r.particles), net.solid_fraction, r.rattlers,
              r.affine.G_triaxial_Pa, r.stick.G_triaxial_Pa, r.active.G_triaxial_Pa, r.sliding_contacts,
              w.G_no_slip_Pa, w.G_frictionless_Pa, r.stick.G_triaxial_Pa / w.G_no_slip_Pa);
}

TEST_F(LinearResponseRandom, ContactStatisticsAreConsistent) {
  const ContactNetwork net = contact_network(*sys_);
  const ContactStatistics s = contact_statistics(net, 10);
  std::size_t total = 0;
  for (auto c : s.kn_counts) total += c;
  EXPECT_EQ(total, net.contacts.size());
  EXPECT_LE(s.ft_fn_quartiles[4], 0.23 * (1 + 1e-6));  // Coulomb: f_s ≤ μ f_n
  EXPECT_LE(s.ft_fn_quartiles[1], s.ft_fn_quartiles[2]);
  EXPECT_GT(s.kn_max_N_m, s.kn_min_N_m);
  // Love–Weber of the elastic network = the engine's stress (state at rest)
  const Eigen::Matrix3d sn = network_stress(net);
  EXPECT_NEAR(sn.trace() / 3, sys_->measures().mean_stress_Pa, 0.01 * sys_->measures().mean_stress_Pa);
}

TEST_F(LinearResponseRandom, CholmodPathAgreesWithSparseLU) {
  const ContactNetwork net = contact_network(*sys_);
  // the default factor driven to 1e-12 (by default it stops at |r| ≤ 1e-6 |b|, which moves the
  // sliding set's softer G by ~1e-7: SinglePrecisionPreconditionerAndLooseToleranceKeepG)
  LinearResponseSettings lu, tight;
  lu.sparse_lu = true;
  tight.relative_residual = 1e-12;
  const LinearResponseResult a = linear_response(net, tight), b = linear_response(net, lu);
  ASSERT_TRUE(a.stick.valid && b.stick.valid) << a.stick.note << " / " << b.stick.note;
  EXPECT_NE(a.stick_timings.solver.find("supernodal LLT"), std::string::npos) << a.stick_timings.solver;
  EXPECT_NE(b.stick_timings.solver.find("SparseLU"), std::string::npos) << b.stick_timings.solver;
  EXPECT_EQ(a.zero_modes_stick, 0u);
  const double scale = b.stick.C.cwiseAbs().maxCoeff();
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(a.stick.C(i, j), b.stick.C(i, j), 1e-8 * scale) << i << "," << j;
  EXPECT_NEAR(a.stick.G_triaxial_Pa, b.stick.G_triaxial_Pa, 1e-8 * b.stick.G_triaxial_Pa);
  // the active set: same zero modes (both count a pivot below 1e-6 of its dof's own
  // stiffness; SparseLU's former 1e-10 of the largest pivot counted soft rotations on this
  // sample and regularised them: G_active 17.83 against 17.55 MPa), same sliding set, same
  // first-loading modulus
  ASSERT_TRUE(a.has_active && b.has_active);
  EXPECT_EQ(a.zero_modes_active, b.zero_modes_active);
  EXPECT_EQ(a.alternating_contacts, b.alternating_contacts);
  EXPECT_EQ(a.sliding_contacts, b.sliding_contacts);
  ASSERT_TRUE(a.active.valid) << a.active.note;
  ASSERT_TRUE(b.active.valid) << b.active.note;
  EXPECT_NEAR(a.active.G_triaxial_Pa, b.active.G_triaxial_Pa, 1e-7 * b.active.G_triaxial_Pa);
}

TEST_F(LinearResponseRandom, SinglePrecisionPreconditionerAndLooseToleranceKeepG) {
  // the default (single-precision factor, particle-graph order, |r| ≤ 1e-6 |b|) against the
  // former path (CHOLMOD's double factor, dof-graph order, 1e-12): the factor is only the
  // preconditioner, so driven to 1e-12 both converge to the same double-precision solution,
  // and the loose tolerance moves G by far less than the 1e-7 a G_max needs
  const ContactNetwork net = contact_network(*sys_);
  LinearResponseSettings former, tight;
  former.single_precision_factor = false;
  former.particle_ordering = false;
  former.relative_residual = 1e-12;
  tight.relative_residual = 1e-12;
  const LinearResponseResult a = linear_response(net), b = linear_response(net, former),
                             t = linear_response(net, tight);
  ASSERT_TRUE(a.stick.valid && b.stick.valid && t.stick.valid);
  EXPECT_NE(a.stick_timings.solver.find("single-precision"), std::string::npos) << a.stick_timings.solver;
  EXPECT_NE(t.stick_timings.solver.find("single-precision"), std::string::npos) << t.stick_timings.solver;
  EXPECT_NE(b.stick_timings.solver.find("CHOLMOD"), std::string::npos) << b.stick_timings.solver;
  EXPECT_EQ(a.zero_modes_stick, b.zero_modes_stick);
  const double G = b.stick.G_triaxial_Pa;
  EXPECT_NEAR(t.stick.G_triaxial_Pa, G, 1e-10 * G);
  EXPECT_NEAR(a.stick.G_triaxial_Pa, G, 1e-7 * G);
  const double scale = b.stick.C.cwiseAbs().maxCoeff();
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) {
      EXPECT_NEAR(t.stick.C(i, j), b.stick.C(i, j), 1e-10 * scale) << i << "," << j;
      EXPECT_NEAR(a.stick.C(i, j), b.stick.C(i, j), 1e-7 * scale) << i << "," << j;
    }
  EXPECT_LT(a.stick_timings.iterations, b.stick_timings.iterations);
  // the active set sees the same sliding contacts and the same first-loading modulus: it
  // settles (a contact with no consistent state is kept sliding, not left to alternate to the
  // iteration limit), and a margin within the solver's noise does not change a contact's state
  EXPECT_TRUE(a.active_settled && b.active_settled) << a.active_iterations << " / " << b.active_iterations << " iterations";
  EXPECT_EQ(a.alternating_contacts, b.alternating_contacts);
  EXPECT_EQ(a.sliding_contacts, b.sliding_contacts);
  ASSERT_TRUE(a.active.valid) << a.active.note;
  ASSERT_TRUE(b.active.valid) << b.active.note;
  EXPECT_NEAR(a.active.G_triaxial_Pa, b.active.G_triaxial_Pa, 1e-6 * b.active.G_triaxial_Pa);
  std::printf("  G active: former %.12g Pa, default %.12g (%zu sliding, %zu alternating, %d / %d solves)\n",
              b.active.G_triaxial_Pa, a.active.G_triaxial_Pa, a.sliding_contacts, a.alternating_contacts,
              a.active_iterations, b.active_iterations);
  std::printf("  G stick: former %.12g Pa, single tight %.12g, default %.12g (%ld vs %ld iterations)\n", G,
              t.stick.G_triaxial_Pa, a.stick.G_triaxial_Pa, a.stick_timings.iterations, b.stick_timings.iterations);
}

TEST_F(LinearResponseRandom, MechanismFallsBackToSparseLUAndIsStillReported) {
  // the frictionless network is singular: the preconditioned iteration cannot converge on
  // it, the SparseLU path takes over (and says so), and the verdict is the same
  LinearResponseSettings s;
  s.frictionless = true;
  const LinearResponseResult f = linear_response(*sys_, s);
  EXPECT_NE(f.stick_timings.solver.find("SparseLU fallback"), std::string::npos) << f.stick_timings.solver;
  EXPECT_GT(f.zero_modes_stick, 0u);
  EXPECT_FALSE(f.stick.valid);
}

TEST(LinearResponseLattice, PreShearedCubicLatticeIsAMechanismOnceItsLimitContactsSlide) {
  const double R = 1e-3, delta = 2e-6, mu = 0.23;
  const ContactNetwork net = preloaded_cubic_lattice(3, R, delta, mu, +1.0);
  const NetworkContact& c0 = net.contacts.front();
  const double a = 2 * R - delta, G_exact = 2 * c0.kn * c0.kt / (a * (3 * c0.kn + c0.kt));
  // sticking, bare springs: the analytic lattice value; the pre-shear does not enter
  LinearResponseSettings bare;
  bare.geometric_terms = false;
  bare.engine_tangential_terms = false;
  const LinearResponseResult b = linear_response(net, bare);
  ASSERT_TRUE(b.stick.valid) << b.stick.note;
  EXPECT_EQ(b.rattlers, 0u);
  EXPECT_NEAR(b.stick.G_triaxial_Pa, G_exact, 1e-8 * G_exact);
  EXPECT_NEAR(b.stick.C(1, 1), c0.kn / a, 1e-8 * c0.kn / a);  // y is the lattice axis e2: C11
  // frictionless, the same lattice is a mechanism for this loading (C44 = 0 → G = 0)
  LinearResponseSettings fr = bare;
  fr.frictionless = true;
  const LinearResponseResult f = linear_response(net, fr);
  EXPECT_FALSE(f.stick.valid) << f.stick.G_triaxial_Pa;
  // with friction: the e1 and e3 contacts are at the limit, the loading drives them on, they
  // slide, and the shear that carried G is gone: a mechanism, reported, no number
  const LinearResponseResult r = linear_response(net, bare);
  ASSERT_TRUE(r.has_active);
  EXPECT_EQ(r.near_limit_contacts, 2 * 27u);
  EXPECT_EQ(r.sliding_contacts, 2 * 27u);
  EXPECT_FALSE(r.active.valid) << "G_active " << r.active.G_triaxial_Pa << " Pa, stick " << r.stick.G_triaxial_Pa;
  EXPECT_NE(r.active.note.find("mechanism"), std::string::npos) << r.active.note;
  // the engine's full tangent (pre-stress, Δk_t ξ): still finite sticking, still a mechanism
  const LinearResponseResult d = linear_response(net);
  ASSERT_TRUE(d.stick.valid) << d.stick.note;
  EXPECT_FALSE(d.active.valid) << "G_active " << d.active.G_triaxial_Pa << " Pa";
  std::printf("  pre-sheared cubic lattice: G stick %.5g Pa (exact %.5g, engine tangent %.5g), active: %s\n",
              b.stick.G_triaxial_Pa, G_exact, d.stick.G_triaxial_Pa, d.active.note.c_str());
  // the pre-shear against the loading: the limit contacts unload elastically, nothing slides
  const LinearResponseResult u = linear_response(preloaded_cubic_lattice(3, R, delta, mu, -1.0), bare);
  ASSERT_TRUE(u.active.valid) << u.active.note;
  EXPECT_EQ(u.sliding_contacts, 0u);
  EXPECT_NEAR(u.active.G_triaxial_Pa, G_exact, 1e-8 * G_exact);
}

// A simple cubic lattice as a System (axis-aligned, spacing s = 2R − δ, 5³ spheres: an odd
// period, so the contact graph is not bipartite and has no gear modes — with an even period,
// rows of spheres counter-rotating like gears about each axis stretch no spring: 3n zero
// modes that carry no stress). Every sphere is a centre of symmetry and the torques of its
// x and y contacts cancel under shear in xy, so relaxed = affine and, with bare springs, C66 = k_t/(2s) (each x- and y-bond carries a
// tangential spring of s γ/2), C11 = k_n/s, C12 = 0, and the triaxial G along a cube axis
// (C11 − C12)/2 = k_n/(2s). With the engine's pre-stress terms (at rest: f_t = 0, ξ = 0, so
// the Δk_t ξ terms vanish): under γ in xy the normal force f_n turns with the bond
// (Δf = f_n PΔ/s) and f ⊗ Δl adds −f_n s γ/2 per bond, so C66 = k_t/(2s) − f_n/s² =
// k_t/(2s) − p′; under ε_zz the z-bond's f ⊗ Δl (−f_n s ε) cancels the volume term −σ tr E
// in σ_zz and leaves +p′ε in σ_xx: C11 = k_n/s, C12 = p′, G_triaxial = (k_n/s − p′)/2.
TEST(LinearResponseLattice, SimpleCubicLatticeIsHertzMindlinInClosedForm) {
  const double R = 1e-3, delta = 2e-6, E = 5e9, nu = 0.12, s = 2 * R - delta;
  const System sys = simple_cubic_lattice(5, R, delta, E, nu);
  const ContactNetwork net = contact_network(sys);
  ASSERT_EQ(net.contacts.size(), 3u * 125u);
  const HertzMindlin hm = hertz_mindlin(E, nu, R, delta);
  for (const auto& c : net.contacts) {
    ASSERT_NEAR(c.delta, delta, 1e-12 * R);
    ASSERT_NEAR(c.kn, hm.kn, 1e-9 * hm.kn);
    ASSERT_NEAR(c.kt, hm.kt, 1e-9 * hm.kt);
    ASSERT_NEAR(c.fn, hm.fn, 1e-9 * hm.fn);
    ASSERT_LT(c.ft.norm(), 1e-12 * hm.fn);
  }
  const double p = hm.fn / (s * s);  // p′ = (1/3V) Σ f·l = 3 f_n s / (3 s³)
  EXPECT_NEAR(sys.measures().mean_stress_Pa, p, 1e-9 * p);

  LinearResponseSettings bare;
  bare.geometric_terms = false;
  bare.engine_tangential_terms = false;
  const LinearResponseResult b = linear_response(net, bare);
  ASSERT_TRUE(b.stick.valid) << b.stick.note;
  EXPECT_EQ(b.rattlers, 0u);
  EXPECT_EQ(b.zero_modes_stick, 0u);
  const double c66 = hm.kt / (2 * s), c11 = hm.kn / s;
  for (int k = 3; k < 6; ++k) EXPECT_NEAR(b.stick.C(k, k), c66, 1e-8 * c66) << k;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.stick.C(k, k), c11, 1e-8 * c11) << k;
  EXPECT_NEAR(b.stick.C(0, 1), 0.0, 1e-8 * c11);
  EXPECT_NEAR(b.stick.C(0, 2), 0.0, 1e-8 * c11);
  EXPECT_NEAR(b.stick.G_triaxial_Pa, c11 / 2, 1e-8 * c11);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(b.stick.C(i, j), b.affine.C(i, j), 1e-8 * c11) << i << "," << j;
  // nothing at the Coulomb limit (f_t = 0): the active set is the sticking response
  ASSERT_TRUE(b.active.valid) << b.active.note;
  EXPECT_EQ(b.near_limit_contacts, 0u);
  EXPECT_NEAR(b.active.G_triaxial_Pa, b.stick.G_triaxial_Pa, 1e-9 * b.stick.G_triaxial_Pa);

  // the engine's full tangent: the pre-stress corrections in closed form
  const LinearResponseResult d = linear_response(net);
  ASSERT_TRUE(d.stick.valid) << d.stick.note;
  for (int k = 3; k < 6; ++k) EXPECT_NEAR(d.stick.C(k, k), c66 - p, 1e-8 * c66) << k;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.stick.C(k, k), c11, 1e-8 * c11) << k;
  EXPECT_NEAR(d.stick.C(0, 1), p, 1e-8 * c11);
  EXPECT_NEAR(d.stick.G_triaxial_Pa, (c11 - p) / 2, 1e-8 * c11);
  std::printf("  simple cubic lattice: C66 %.8g Pa (k_t/2s %.8g, - p' %.8g), C11 %.8g (k_n/s %.8g), C12 %.6g (p' %.6g)\n",
              d.stick.C(5, 5), c66, c66 - p, d.stick.C(0, 0), c11, d.stick.C(0, 1), p);
}

