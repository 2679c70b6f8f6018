// The engine as a whole: energy and momentum with elastic contacts, determinism, the
// affine load of tangential springs through the velocity gradient, history across rebuilds,
// and the threaded step (its force reduction against the one-thread sum, the persistent
// team against one region per phase, a restore mid-run with several threads), and the
// force loop's instruction-set paths against each other.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include "dem_core/system.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

using namespace graincal;
using namespace graincal::dem;

namespace {

// n³ spheres on a jittered cubic grid (no overlaps), random velocities of zero mean.
Particles gas(int n, double spacing, double speed, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Particles p;
  p.resize(std::size_t(n) * n * n);
  std::size_t k = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b)
      for (int c = 0; c < n; ++c, ++k) {
        p.radius[k] = 0.95e-3 + 0.05e-3 * U(rng);  // 0.9–1.0 mm
        p.x[k] = (a + 0.5) * spacing + 0.02 * spacing * U(rng);
        p.y[k] = (b + 0.5) * spacing + 0.02 * spacing * U(rng);
        p.z[k] = (c + 0.5) * spacing + 0.02 * spacing * U(rng);
        p.vx[k] = speed * U(rng); p.vy[k] = speed * U(rng); p.vz[k] = speed * U(rng);
      }
  for (auto* v : {&p.vx, &p.vy, &p.vz}) {
    double m = 0;
    for (double e : *v) m += e;
    for (double& e : *v) e -= m / double(v->size());  // equal masses not assumed below
  }
  return p;
}

double total_energy(const System& s) {
  return s.measures().kinetic_energy_J + s.packing_measures().elastic_energy_J;
}

Eigen::Vector3d momentum(const System& s) {
  const Particles& p = s.particles();
  Eigen::Vector3d P = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) P += p.mass[i] * Eigen::Vector3d(p.vx[i], p.vy[i], p.vz[i]);
  return P;
}

// A simple shear γ̇ (v_x = γ̇ y) plus a normal strain rate ε̇ along axis k: the velocity
// gradient most tests here drive the cell with.
Eigen::Matrix3d shear_with_strain(double shear_rate, int k, double strain_rate) {
  Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
  L(0, 1) = shear_rate;
  L(k, k) = strain_rate;
  return L;
}

}  // namespace

TEST(DemSystem, ElasticGasConservesEnergyAndMomentum) {
  const int n = 6;
  const double spacing = 2.2e-3, L = n * spacing;
  EngineSettings es;
  es.contact_damping = false;
  es.threads = 1;
  es.dt_safety = 0.1;
  for (double mu : {0.0, 0.1}) {
    System sys(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 5.0, 7), {Material{50e9, 0.12, mu, 2650}}, es);
    // remove the drift of the unequal masses, then measure
    const double E0 = total_energy(sys);
    const Eigen::Vector3d P0 = momentum(sys);
    double pscale = 0;
    for (std::size_t i = 0; i < sys.particles().size(); ++i)
      pscale += sys.particles().mass[i] * 2.0;
    std::size_t touching_steps = 0;
    double max_err = 0;
    for (int k = 0; k < 40; ++k) {
      sys.run(100);
      touching_steps += sys.measures().contacts > 0;
      max_err = std::max(max_err, std::abs(total_energy(sys) - E0) / E0);
      if (mu > 0) {
        EXPECT_LT(total_energy(sys), E0 * (1 + 1e-4)) << "slip only dissipates";
      }
    }
    EXPECT_GT(touching_steps, 20u) << "the test must see collisions";
    EXPECT_GT(sys.neighbour_rebuilds(), 1);
    if (mu == 0) {
      EXPECT_LT(max_err, 1e-4) << "frictionless elastic contacts conserve energy";
    }
    EXPECT_LT((momentum(sys) - P0).norm(), 1e-12 * pscale) << "Newton's third law, mu = " << mu;
  }
}

TEST(DemSystem, SameSeedAndThreadsGiveIdenticalBits) {
  const int n = 6;
  const double spacing = 2.05e-3, L = n * spacing;
  for (int threads : {1, 2, 3}) {
    std::vector<double> first;
    for (int rep = 0; rep < 2; ++rep) {
      EngineSettings es;
      es.threads = threads;
      System sys(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 1.0, 11), {Material{}}, es);
      const Eigen::Matrix3d Lg = shear_with_strain(50.0, 2, -20.0);
      sys.set_velocity_gradient(Lg);
      sys.run(250);
      const Particles& p = sys.particles();
      std::vector<double> state(p.size() * 4);
      for (std::size_t i = 0; i < p.size(); ++i) {
        state[4 * p.id[i]] = p.x[i];
        state[4 * p.id[i] + 1] = p.y[i];
        state[4 * p.id[i] + 2] = p.vz[i];
        state[4 * p.id[i] + 3] = p.wx[i];
      }
      state.push_back(sys.measures().stress_Pa(0, 1));
      if (rep == 0) {
        first = state;
        EXPECT_GT(sys.measures().contacts, 0u);
      } else {
        EXPECT_EQ(0, std::memcmp(first.data(), state.data(), state.size() * sizeof(double)))
            << threads << " threads";
      }
    }
  }
}

namespace {

// Every dynamic array of the particles, in stable-id order, and the measures of the last
// step: what "the same bits" compares.
std::vector<double> state_bits(const System& sys) {
  const Particles& p = sys.particles();
  const std::size_t n = p.size();
  std::vector<double> s(n * 15);
  for (std::size_t i = 0; i < n; ++i) {
    const double v[15] = {p.x[i], p.y[i], p.z[i], p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i],
                          p.wz[i], p.fx[i], p.fy[i], p.fz[i], p.tx[i], p.ty[i], p.tz[i]};
    std::copy(v, v + 15, s.begin() + 15 * p.id[i]);
  }
  for (int a = 0; a < 9; ++a) s.push_back(sys.measures().stress_Pa(a / 3, a % 3));
  s.push_back(sys.measures().kinetic_energy_J);
  s.push_back(double(sys.measures().contacts));
  s.push_back(double(sys.measures().sliding_contacts));
  return s;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

// Each thread adds the forces on its own rows in place and those on other threads' rows
// into buffers that the owners add afterwards: a row the reduction missed, or a buffer
// entry left non-zero for the next evaluation, would show as a force error of the order of
// a contact force. Against the one-thread sum (a different summation order only) every
// force must agree to round-off, on overlapping spheres and after steps with contacts made
// and lost.
TEST(DemSystem, ThreadedForcesEqualTheOneThreadSum) {
  const int n = 7;
  const double spacing = 1.96e-3, L = n * spacing;  // radii 0.9–1.0 mm: many neighbours overlap
  std::vector<std::vector<double>> f;              // [threads][6 id-ordered arrays]
  double scale = 0;
  for (int threads : {1, 2, 3, 4}) {
    EngineSettings es;
    es.threads = threads;
    es.skin_m = 2e-6;  // rebuilds within the run
    System sys(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 2.0, 3), {Material{}}, es);
    Eigen::Matrix3d Lg = Eigen::Matrix3d::Zero();
    Lg(0, 1) = 200.0;
    sys.set_velocity_gradient(Lg);
    for (int chunk = 0; chunk < 2; ++chunk) {
      if (chunk == 1) sys.run(40);
      const Particles& p = sys.particles();
      std::vector<double> v(6 * p.size());
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double g[6] = {p.fx[i], p.fy[i], p.fz[i], p.tx[i], p.ty[i], p.tz[i]};
        for (int a = 0; a < 6; ++a) v[6 * p.id[i] + a] = g[a];
      }
      if (threads == 1) {
        for (std::size_t k = 0; k < v.size(); k += 6) scale = std::max(scale, std::abs(v[k]));
        f.push_back(v);
        if (chunk == 1) {
          EXPECT_GT(sys.neighbour_rebuilds(), 2) << "the run must rebuild the list";
        }
        continue;
      }
      const std::vector<double>& ref = f[chunk];
      double worst = 0;
      for (std::size_t k = 0; k < v.size(); ++k) worst = std::max(worst, std::abs(v[k] - ref[k]) / (k % 6 < 3 ? 1.0 : 1e-3));
      EXPECT_LT(worst, 1e-9 * scale) << threads << " threads, " << (chunk ? "after 40 steps" : "at construction");
    }
  }
  EXPECT_GT(scale, 1.0) << "the packing must be loaded (N-scale contact forces)";
}

// run() keeps one parallel region for all its steps, and closes one step's kick and opens the
// next one's in one pass; the same steps with one region per phase and separate kick loops
// (EngineSettings::persistent_team = false) must give the same bits — across rebuilds (done
// by one thread between the team's barriers) and with 1, 2 and 3 threads.
TEST(DemSystem, PersistentTeamGivesTheBitsOfOneRegionPerPhase) {
  const int n = 6;
  const double spacing = 2.0e-3, L = n * spacing;
  for (int threads : {1, 2, 3}) {  // one thread too: the team's fused kick pass vs step()
    std::vector<std::vector<double>> out;
    std::vector<long> rebuilds;
    for (bool team : {true, false}) {
      EngineSettings es;
      es.threads = threads;
      es.persistent_team = team;
      es.skin_m = 2e-6;
      es.local_damping = 0.1;
      System sys(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 1.0, 17), {Material{}}, es);
      const Eigen::Matrix3d Lg = shear_with_strain(80.0, 1, -40.0);
      sys.set_velocity_gradient(Lg);
      sys.run(80);
      sys.run(0);
      sys.run(1);
      sys.run(69);
      out.push_back(state_bits(sys));
      rebuilds.push_back(sys.neighbour_rebuilds());
      EXPECT_GT(sys.measures().contacts, 0u);
    }
    EXPECT_GT(rebuilds[0], 3);
    EXPECT_EQ(rebuilds[0], rebuilds[1]);
    EXPECT_TRUE(same_bits(out[0], out[1])) << threads << " threads";
  }
}

// The force loop's AVX-512, AVX2 and SSE2 paths (EngineSettings::force_loop_isa) compute the
// same operations in the same order: a run must give the same bits on each that the CPU
// has — smooth and rough Hertz, one and two materials (per-pair constants), local damping,
// shear with rebuilds, one and two threads. A fused multiply-add on one path only (the
// compiler contracts a*b+c wherever the target has FMA) shows here in the last bits.
TEST(DemSystem, EveryForceLoopIsaGivesTheSameBits) {
  const int n = 6;
  const double spacing = 1.97e-3, L = n * spacing;  // overlapping neighbours from the start
  std::vector<ForceLoopIsa> paths;
  for (ForceLoopIsa isa : {ForceLoopIsa::baseline, ForceLoopIsa::avx2, ForceLoopIsa::avx512})
    if (cpu_supports(isa)) paths.push_back(isa);
  if (paths.size() < 2) GTEST_SKIP() << "this CPU has only the baseline path";
  for (bool rough : {false, true})
    for (bool two_materials : {false, true})
      for (int threads : {1, 2}) {
        std::vector<double> reference;
        for (ForceLoopIsa isa : paths) {
          EngineSettings es;
          es.threads = threads;
          es.force_loop_isa = isa;
          es.skin_m = 2e-6;
          es.local_damping = 0.05;
          if (rough) {
            es.normal_law.kind = NormalLawSettings::Kind::rough_hertz;
            es.normal_law.roughness_m = 2e-6;
            es.normal_law.roughness_force_N = 0.5;
          }
          Particles p = gas(n, spacing, 1.5, 29);
          std::vector<Material> materials{Material{}};
          if (two_materials) {
            materials.push_back(Material{70e9, 0.2, 0.4, 2650.0});
            p.material.assign(p.size(), 0);
            for (std::size_t i = 0; i < p.size(); i += 3) p.material[i] = 1;
          }
          System sys(PeriodicCell::cuboid(L, L, L), std::move(p), materials, es);
          const Eigen::Matrix3d Lg = shear_with_strain(120.0, 2, -40.0);
          sys.set_velocity_gradient(Lg);
          sys.run(60);
          EXPECT_GT(sys.neighbour_rebuilds(), 2);
          EXPECT_GT(sys.measures().contacts, 20u);
          if (reference.empty()) reference = state_bits(sys);
          else EXPECT_TRUE(same_bits(reference, state_bits(sys)))
              << name(isa) << " vs " << name(paths[0]) << ", " << (rough ? "rough" : "smooth") << " Hertz, "
              << (two_materials ? "two materials, " : "") << threads << " thread(s)";
        }
      }
}

// A System restored mid-run from particles (with the last forces), cell, contacts and list
// continues with the bits of the uninterrupted run, with two threads (force buffers of the
// restored System start from zero, the restored partition must be the writer's).
TEST(DemSystem, RestoreMidRunContinuesBitIdenticallyWithTwoThreads) {
  const int n = 6;
  const double spacing = 2.0e-3, L = n * spacing;
  EngineSettings es;
  es.threads = 2;
  es.skin_m = 2e-6;
  const Eigen::Matrix3d Lg = shear_with_strain(60.0, 2, -30.0);
  System whole(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 1.0, 23), {Material{}}, es);
  whole.set_velocity_gradient(Lg);
  whole.run(300);
  System first(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 1.0, 23), {Material{}}, es);
  first.set_velocity_gradient(Lg);
  first.run(170);
  System second(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 1.0, 23), {Material{}}, es);
  second.restore(first.cell(), first.particles(), first.contacts(), first.restart_list());
  second.run(130);
  EXPECT_GT(whole.neighbour_rebuilds(), 2);
  EXPECT_GT(whole.measures().contacts, 0u);
  EXPECT_TRUE(same_bits(state_bits(whole), state_bits(second)));
}

// A periodic column of equal spheres along y, pre-compressed: every contact is alike, so
// the particles feel no net force. A simple shear L_xy = γ̇ then moves each contact
// point of j relative to i by γ̇ d dt per step along x; with the rotations frozen (huge
// inertia) the tangential spring must read ξ = γ̇ d t and F_t = 8 G* a ξ (lib/laws), and
// Love–Weber σ_xy follows. A positions-only remap would leave ξ = 0.
TEST(DemSystem, VelocityGradientLoadsTangentialSprings) {
  const int N = 4;
  const double r = 1e-3, delta = 2e-6, d = 2 * r - delta;
  Particles p;
  p.resize(N);
  for (int k = 0; k < N; ++k) {
    p.x[k] = 4e-3; p.z[k] = 4e-3; p.y[k] = (k + 0.5) * d; p.radius[k] = r;
    p.mass[k] = 2650 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    p.inertia[k] = 1e12 * p.mass[k] * r * r;
  }
  const Material m{50e9, 0.12, 0.5, 2650};
  EngineSettings es;
  es.contact_damping = false;
  es.threads = 1;
  System sys(PeriodicCell::cuboid(8e-3, N * d, 8e-3), p, {m}, es);
  ASSERT_EQ(sys.measures().contacts, std::size_t(N));
  Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
  const double rate = 1.0;
  L(0, 1) = rate;
  sys.set_velocity_gradient(L);
  const long steps = 200;
  sys.run(steps);
  const double t = steps * sys.time_step();
  const double xi_expected = rate * d * t;
  const auto c = sys.contacts();
  ASSERT_EQ(c.size(), std::size_t(N));
  for (const auto& rec : c) {
    EXPECT_NEAR(std::abs(rec.xi_x), xi_expected, 1e-6 * xi_expected);
    EXPECT_NEAR(rec.xi_y, 0.0, 1e-4 * xi_expected) << "only the tilt of the contact (γ ~ 4e-5)";
    EXPECT_NEAR(rec.xi_z, 0.0, 1e-9 * xi_expected);
  }
  const double Gs = effective_shear_modulus(m.E_Pa, m.poisson);
  const double Rs = effective_radius(r, r);
  const double a = laws::hertz_contact_radius(delta, Rs);
  const double ft = laws::mindlin_no_slip_stiffness(Gs, a) * xi_expected;
  // σ_xy = (1/V) Σ f_x l_y, f of i on j = −F_t along x (the spring resists): compression
  // positive means a positive shear stress resisting positive γ̇ reads negative here, as LAMMPS pxy
  const double V = sys.cell().volume();
  EXPECT_NEAR(sys.measures().stress_Pa(0, 1), -N * ft * d / V, 2e-3 * N * ft * d / V);
}

// The same trajectory with frequent and with rare neighbour rebuilds: the tangential
// history must follow its pair through the spatial re-sorts (keyed by stable ids).
TEST(DemSystem, TangentialHistorySurvivesRebuilds) {
  const int n = 6;
  const double spacing = 2.02e-3, L = n * spacing;
  std::vector<std::vector<double>> results;
  std::vector<long> rebuilds;
  for (double skin : {2e-4, 1e-6}) {
    EngineSettings es;
    es.threads = 1;
    es.skin_m = skin;
    System sys(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 0.3, 5), {Material{}}, es);
    Eigen::Matrix3d Lg = Eigen::Matrix3d::Zero();
    Lg(0, 2) = 100.0;
    Lg(1, 1) = -200.0;
    sys.set_velocity_gradient(Lg);
    sys.run(3000);
    std::vector<double> s(sys.particles().size() * 2 + 1);
    for (std::size_t i = 0; i < sys.particles().size(); ++i) {
      s[2 * sys.particles().id[i]] = sys.particles().wx[i];
      s[2 * sys.particles().id[i] + 1] = sys.particles().vz[i];
    }
    s.back() = sys.measures().stress_Pa(0, 2);
    EXPECT_GT(sys.measures().contacts, 10u);
    results.push_back(s);
    rebuilds.push_back(sys.neighbour_rebuilds());
  }
  EXPECT_GT(rebuilds[1], 20 * rebuilds[0]);
  double scale = 0, diff = 0;
  for (std::size_t k = 0; k < results[0].size(); ++k) {
    scale = std::max(scale, std::abs(results[0][k]));
    diff = std::max(diff, std::abs(results[0][k] - results[1][k]));
  }
  EXPECT_LT(diff, 1e-6 * scale);
}

TEST(DemSystem, CheckpointOfContactsRoundTrips) {
  const int n = 6;
  const double spacing = 2.02e-3, L = n * spacing;
  EngineSettings es;
  es.threads = 1;
  es.contact_damping = false;  // forces then depend on positions and springs only
  System sys(PeriodicCell::cuboid(L, L, L), gas(n, spacing, 0.3, 5), {Material{}}, es);
  const Eigen::Matrix3d Lg = shear_with_strain(100.0, 2, -200.0);
  sys.set_velocity_gradient(Lg);
  sys.run(1500);
  const auto rec = sys.contacts();
  ASSERT_FALSE(rec.empty());
  const Eigen::Matrix3d sigma = sys.measures().stress_Pa;
  System copy(sys.cell(), sys.particles(), sys.materials(), sys.settings());
  copy.set_contacts(rec);
  const auto back = copy.contacts();
  ASSERT_EQ(back.size(), rec.size());
  for (std::size_t k = 0; k < rec.size(); ++k) {
    EXPECT_EQ(back[k].id_a, rec[k].id_a);
    EXPECT_EQ(back[k].xi_x, rec[k].xi_x);
    EXPECT_EQ(back[k].xi_z, rec[k].xi_z);
  }
  // forces re-evaluated without advancing the springs: same stress as the running system
  EXPECT_GT(copy.measures().sliding_contacts + rec.size(), 5u);
  EXPECT_LT((copy.measures().stress_Pa - sigma).norm(), 1e-9 * sigma.norm());
}

TEST(DemSystem, RejectsBadInputWithAMessage) {
  Particles p;
  p.resize(2);
  p.radius = {1e-3, -1e-3};
  try {
    System s(PeriodicCell::cuboid(1e-2, 1e-2, 1e-2), p, {Material{}});
    FAIL() << "negative radius accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("particle 1"), std::string::npos) << e.what();
  }
  p.radius = {1e-3, 1e-3};
  EXPECT_THROW(System(PeriodicCell::cuboid(1e-2, 1e-2, 1e-2), p, {Material{-1, 0.1, 0.2, 2650}}),
               std::invalid_argument);
  EXPECT_THROW(System(PeriodicCell::cuboid(4e-3, 1e-2, 1e-2), p, {Material{}}), std::invalid_argument)
      << "cell thinner than 3 cutoffs";
  for (ForceLoopIsa isa : {ForceLoopIsa::avx2, ForceLoopIsa::avx512}) {
    if (cpu_supports(isa)) continue;  // (on a CPU that has both, nothing to refuse)
    EngineSettings es;
    es.force_loop_isa = isa;
    try {
      System s(PeriodicCell::cuboid(1e-2, 1e-2, 1e-2), p, {Material{}}, es);
      FAIL() << name(isa) << " accepted on a CPU without it";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name(isa)), std::string::npos) << e.what();
    }
  }
}

TEST(DemSystem, InertialNumberOfSimpleShear) {
  Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
  L(0, 1) = 1e-3;
  EXPECT_NEAR(shear_rate(L), 1e-3, 1e-15);
  EXPECT_NEAR(inertial_number(1e-3, 1.5e-3, 2650, 1e5), 1e-3 * 1.5e-3 * std::sqrt(2650 / 1e5), 1e-18);
}
