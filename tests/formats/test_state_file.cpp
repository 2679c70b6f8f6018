// HDF5 DEM state: every array round-trips bit for bit, errors name the file, and a
// checkpoint + restart continues bit-identically.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/prepare/system_state.hpp"

using graincal::formats::DemState;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("graincal_state_" + std::to_string(::getpid()) + "_" + name)).string();
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}
template <class T, std::size_t N>
bool same_bits(const std::array<T, N>& a, const std::array<T, N>& b) {
  return std::memcmp(a.data(), b.data(), N * sizeof(T)) == 0;
}

void expect_same_state(const DemState& a, const DemState& b, bool compare_counters = true) {
  EXPECT_TRUE(same_bits(a.position_m, b.position_m));
  EXPECT_TRUE(same_bits(a.velocity_m_s, b.velocity_m_s));
  EXPECT_TRUE(same_bits(a.spin_rad_s, b.spin_rad_s));
  EXPECT_TRUE(same_bits(a.radius_m, b.radius_m));
  EXPECT_TRUE(same_bits(a.density_kg_m3, b.density_kg_m3));
  EXPECT_TRUE(same_bits(a.E_Pa, b.E_Pa));
  EXPECT_TRUE(same_bits(a.mu, b.mu));
  EXPECT_TRUE(same_bits(a.cell_m, b.cell_m));
  EXPECT_TRUE(same_bits(a.strain_rate_1_s, b.strain_rate_1_s));
  EXPECT_TRUE(same_bits(a.contact_i, b.contact_i));
  EXPECT_TRUE(same_bits(a.contact_j, b.contact_j));
  EXPECT_TRUE(same_bits(a.contact_image, b.contact_image));
  EXPECT_TRUE(same_bits(a.contact_tangential_m, b.contact_tangential_m));
  EXPECT_EQ(a.extra_arrays.size(), b.extra_arrays.size());
  for (const auto& [k, v] : a.extra_arrays) EXPECT_TRUE(same_bits(v, b.extra_arrays.at(k))) << k;
  if (compare_counters) {
    EXPECT_EQ(a.step, b.step);
    EXPECT_EQ(std::memcmp(&a.time_s, &b.time_s, sizeof(double)), 0);
  }
}

DemState random_state(std::size_t n, std::size_t m) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g;
  DemState s;
  auto fill = [&](std::vector<double>& v, std::size_t len) { v.resize(len); for (double& x : v) x = g(rng); };
  fill(s.position_m, 3 * n); fill(s.velocity_m_s, 3 * n); fill(s.spin_rad_s, 3 * n);
  fill(s.radius_m, n); fill(s.density_kg_m3, n); fill(s.mu, n);
  for (double& x : s.cell_m) x = g(rng);
  for (double& x : s.strain_rate_1_s) x = g(rng);
  for (std::size_t c = 0; c < m; ++c) {
    s.contact_i.push_back(rng() % n); s.contact_j.push_back(rng() % n);
    for (int k = 0; k < 3; ++k) s.contact_image.push_back(int(rng() % 3) - 1);
  }
  fill(s.contact_tangential_m, 3 * m);
  s.step = 123456789012ull; s.time_s = g(rng); s.dt_s = 1e-7; s.seed = 99; s.rng_state = "mt19937_64 state";
  fill(s.extra_arrays["storage_order_id"], n);
  s.run = {{"E_Pa", 5e10}, {"poisson", 0.12}};
  s.text = {{"statistics_json", "{\"p_Pa\": 1e5}"}};
  return s;
}

// A dense random packing without preparation: spheres on a cubic lattice, radii a little
// larger than half the spacing (overlaps everywhere), random velocities and spins.
graincal::dem::System overlapping_lattice(int k, std::uint64_t seed) {
  using namespace graincal::dem;
  const double a = 1.6e-3;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Particles p;
  p.resize(std::size_t(k * k * k));
  std::size_t i = 0;
  for (int x = 0; x < k; ++x)
    for (int y = 0; y < k; ++y)
      for (int z = 0; z < k; ++z, ++i) {
        p.x[i] = (x + 0.5 + 0.02 * u(rng)) * a; p.y[i] = (y + 0.5 + 0.02 * u(rng)) * a;
        p.z[i] = (z + 0.5 + 0.02 * u(rng)) * a;
        p.radius[i] = 0.5 * a * (1.003 + 0.002 * u(rng));
        p.vx[i] = 0.01 * u(rng); p.vy[i] = 0.01 * u(rng); p.vz[i] = 0.01 * u(rng);
        p.wx[i] = 5 * u(rng); p.wy[i] = 5 * u(rng); p.wz[i] = 5 * u(rng);
      }
  EngineSettings e;
  e.threads = 1;
  System sys(PeriodicCell::cuboid(k * a, k * a, k * a), std::move(p), {Material{5e10, 0.12, 0.23, 2650}}, e);
  Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
  L(0, 1) = 50.0;  // shear, so that the tangential springs load and the cell deforms
  sys.set_velocity_gradient(L);
  return sys;
}

}  // namespace

TEST(StateFile, RoundTripIsBitIdentical) {
  const DemState s = random_state(257, 1031);
  const std::string path = temp_path("roundtrip.h5");
  graincal::formats::write_dem_state(path, s);
  const DemState r = graincal::formats::read_dem_state(path);
  expect_same_state(s, r);
  EXPECT_EQ(r.seed, s.seed);
  EXPECT_EQ(r.rng_state, s.rng_state);
  EXPECT_EQ(r.run, s.run);
  EXPECT_EQ(r.text, s.text);
  EXPECT_EQ(std::memcmp(&r.dt_s, &s.dt_s, sizeof(double)), 0);
  std::filesystem::remove(path);
}

TEST(StateFile, ErrorsNameFileAndWhat) {
  try {
    graincal::formats::read_dem_state("/nonexistent/dir/state.h5");
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/state.h5"), std::string::npos);
  }
  DemState bad = random_state(4, 2);
  bad.radius_m.pop_back();
  try {
    graincal::formats::write_dem_state(temp_path("bad.h5"), bad);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("position_m"), std::string::npos) << e.what();
  }
}

// 2N steps straight vs N + checkpoint (through the HDF5 file) + restart + N: the same bits.
// The checkpoint must not perturb the writer (it is compared with a run that never wrote
// one), and the second half must contain neighbour rebuilds (their timing and the re-wrap
// are what a naive restore gets wrong).
TEST(StateFile, CheckpointRestartContinuesBitIdentically) {
  using namespace graincal::dem;
  const long N = 1500;
  System straight = overlapping_lattice(7, 3);
  straight.run(2 * N);

  System a = overlapping_lattice(7, 3);
  a.run(N);
  const DemState ck = checkpoint_state(a);
  ASSERT_GT(ck.contacts(), 100u);
  const std::string path = temp_path("checkpoint.h5");
  graincal::formats::write_dem_state(path, ck);
  const long rebuilds_at_checkpoint = a.neighbour_rebuilds();
  const double p_at_checkpoint = a.measures().mean_stress_Pa;
  a.run(N);  // the run that wrote the checkpoint goes on
  ASSERT_GT(a.neighbour_rebuilds(), rebuilds_at_checkpoint) << "no rebuild in the second half: weak test";

  System b = system_from_state(graincal::formats::read_dem_state(path), 1);
  // the restored System reports the writer's stress without having re-evaluated it into the dynamics
  EXPECT_NEAR(b.measures().mean_stress_Pa, p_at_checkpoint, 1e-9 * std::abs(p_at_checkpoint));
  b.run(N);
  const DemState s0 = to_state(straight), sa = to_state(a), sb = to_state(b, ck.step, ck.time_s);
  expect_same_state(s0, sa, false);  // writing a checkpoint leaves the run untouched
  expect_same_state(sa, sb, false);  // the restart continues bit for bit
  EXPECT_EQ(sa.step, sb.step);
  EXPECT_EQ(std::memcmp(&straight.measures().stress_Pa(0, 1), &b.measures().stress_Pa(0, 1), sizeof(double)), 0);
  // and the history is live: some springs are loaded
  double xi_max = 0;
  for (double x : sb.contact_tangential_m) xi_max = std::max(xi_max, std::abs(x));
  EXPECT_GT(xi_max, 0.0);
  std::filesystem::remove(path);
}

// A state without the exact-restart arrays (older file) still restarts, closely but not
// bit for bit: the forces are re-evaluated at the end-of-step velocities (the step itself
// evaluates the viscous part at mid-step velocities), a difference of order dt·a.
TEST(StateFile, CheckpointWithoutListArraysRestartsClosely) {
  using namespace graincal::dem;
  const long N = 150;
  System a = overlapping_lattice(7, 3);
  a.run(N);
  DemState ck = checkpoint_state(a);
  for (const char* k : {"force_N", "torque_N_m", "list_begin", "list_j", "list_image",
                        "list_displacement_m", "list_h_at_rebuild_m"})
    ASSERT_EQ(ck.extra_arrays.erase(k), 1u) << k;
  const std::string path = temp_path("checkpoint2.h5");
  graincal::formats::write_dem_state(path, ck);
  a.run(N);
  System b = system_from_state(graincal::formats::read_dem_state(path), 1);
  b.run(N);
  const DemState sa = to_state(a), sb = to_state(b, ck.step, ck.time_s);
  ASSERT_EQ(sa.particles(), sb.particles());
  const double L = sa.cell_m[0];
  for (std::size_t i = 0; i < sa.position_m.size(); ++i) ASSERT_NEAR(sa.position_m[i], sb.position_m[i], 1e-7 * L);
  double vmax = 0;
  for (double v : sa.velocity_m_s) vmax = std::max(vmax, std::abs(v));
  for (std::size_t i = 0; i < sa.velocity_m_s.size(); ++i) ASSERT_NEAR(sa.velocity_m_s[i], sb.velocity_m_s[i], 1e-2 * vmax);
  EXPECT_EQ(sa.contacts(), sb.contacts());
  EXPECT_EQ(sa.step, sb.step);
  std::filesystem::remove(path);
}
