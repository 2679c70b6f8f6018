// graincal dem: prepare prints its criteria and writes a state that bench, export-lammps
// and a restart read; bench prints one JSON line; SIGTERM writes a checkpoint, exit 143.
// References computed here from the state files themselves, not by the engine:
//  - the time step: 0.17 × the Rayleigh time of the smallest sphere in closed form,
//    T_R = π R_min √(ρ/G)/(0.1631 ν + 0.8766), G = E/(2(1 + ν)) (Li, Xu & Thornton 2005);
//  - `prepare --from STATE --mu M`: p′ of the written state from Hertz at every overlap
//    (p′ = (1/3V) Σ f_n |l|, f_n = 4/3 E* √R* δ^{3/2}, Johnson 1985), and Coulomb at every
//    stored contact (k_t |ξ| ≤ M f_n with Mindlin's k_t = 8G*a).
#include <gtest/gtest.h>

#include "tests/tools/run_command.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <numbers>

#include "data_formats/state/dem_state.hpp"

namespace {

double run_value(const graincal::formats::DemState& st, const char* key) {
  const auto it = st.run.find(key);
  if (it == st.run.end()) throw std::runtime_error(std::string("state has no run parameter ") + key);
  return it->second;
}

// 0.17 × the Rayleigh time of the state's smallest sphere (one material, true density).
double rayleigh_step(const graincal::formats::DemState& st) {
  const double E = run_value(st, "E_Pa"), nu = run_value(st, "poisson"), G = E / (2 * (1 + nu));
  const double r = *std::min_element(st.radius_m.begin(), st.radius_m.end());
  return 0.17 * std::numbers::pi * r * std::sqrt(st.density_kg_m3.at(0) / G) / (0.1631 * nu + 0.8766);
}

// What the positions, radii and tangential springs of a state say, by Hertz–Mindlin between
// spheres of one material (E, ν from the state's run parameters).
struct HertzReading {
  double p_Pa = 0;                 // (1/3V) Σ f_n |l| over every overlapping pair
  double void_ratio = 0;
  std::size_t stored_touching = 0; // stored contacts that overlap
  std::vector<double> ft_over_fn;  // k_t |ξ| / f_n at each of them
};

HertzReading hertz_reading(const graincal::formats::DemState& st) {
  const std::size_t n = st.particles();
  Eigen::Matrix3d h;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h(r, c) = st.cell_m[3 * r + c];
  const Eigen::Matrix3d hinv = h.inverse();
  const double V = std::abs(h.determinant());
  const double E = run_value(st, "E_Pa"), nu = run_value(st, "poisson");
  const double Es = E / (2 * (1 - nu * nu)), Gs = E / (2 * (1 + nu)) / (2 * (2 - nu));
  const auto branch = [&](std::size_t i, std::size_t j) {
    Eigen::Vector3d d(st.position_m[3 * j] - st.position_m[3 * i], st.position_m[3 * j + 1] - st.position_m[3 * i + 1],
                      st.position_m[3 * j + 2] - st.position_m[3 * i + 2]);
    Eigen::Vector3d f = hinv * d;
    for (int k = 0; k < 3; ++k) f[k] -= std::round(f[k]);
    return Eigen::Vector3d(h * f);
  };
  HertzReading out;
  double vs = 0;
  for (std::size_t i = 0; i < n; ++i) {
    vs += 4.0 / 3.0 * std::numbers::pi * std::pow(st.radius_m[i], 3);
    for (std::size_t j = i + 1; j < n; ++j) {
      const double l = branch(i, j).norm(), delta = st.radius_m[i] + st.radius_m[j] - l;
      if (delta <= 0) continue;
      const double Rs = st.radius_m[i] * st.radius_m[j] / (st.radius_m[i] + st.radius_m[j]);
      out.p_Pa += 4.0 / 3.0 * Es * std::sqrt(Rs) * std::pow(delta, 1.5) * l;
    }
  }
  out.p_Pa /= 3 * V;
  out.void_ratio = V / vs - 1;
  for (std::size_t c = 0; c < st.contacts(); ++c) {
    const std::size_t i = st.contact_i[c], j = st.contact_j[c];
    const double delta = st.radius_m[i] + st.radius_m[j] - branch(i, j).norm();
    if (delta <= 0) continue;
    const double Rs = st.radius_m[i] * st.radius_m[j] / (st.radius_m[i] + st.radius_m[j]), a = std::sqrt(Rs * delta);
    const double fn = 4.0 / 3.0 * Es * std::sqrt(Rs) * std::pow(delta, 1.5), kt = 8 * Gs * a;
    const Eigen::Vector3d xi(st.contact_tangential_m[3 * c], st.contact_tangential_m[3 * c + 1],
                             st.contact_tangential_m[3 * c + 2]);
    out.ft_over_fn.push_back(kt * xi.norm() / fn);
    ++out.stored_touching;
  }
  return out;
}

struct CliRun {
  int rc;
  std::string out;
};

CliRun run(const std::string& args) {
  auto r = graincal::testing::run_graincal(args);
  return {r.exit_code, r.output};
}

class DemCli : public ::testing::Test {
 protected:
  static std::filesystem::path dir;
  static CliRun prepared;
  static void SetUpTestSuite() {
    dir = std::filesystem::temp_directory_path() / ("graincal_dem_cli_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    prepared = run("dem prepare --particles 300 --pressure 1e5 --E 5e9 --mu 0.3 --mu-prep 0.1 --seed 4 "
                   "--threads 1 --inertial-number 9e-4 --out " + (dir / "s.h5").string());
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir); }
};
std::filesystem::path DemCli::dir;
CliRun DemCli::prepared;

}  // namespace

TEST_F(DemCli, PrepareReportsCriteriaAndWritesState) {
  ASSERT_EQ(prepared.rc, 0) << prepared.out;
  for (const char* key : {"READY", "void ratio", "Z_mech", "unbalanced force ratio", "Coulomb limit",
                          "creep test", "inertial number", "[stage with mu_prep]"})
    EXPECT_NE(prepared.out.find(key), std::string::npos) << key << "\n" << prepared.out;
  const auto st = graincal::formats::read_dem_state((dir / "s.h5").string());
  EXPECT_EQ(st.particles(), 300u);
  EXPECT_DOUBLE_EQ(st.run.at("mu"), 0.3);  // test friction after the preparation stage
  EXPECT_DOUBLE_EQ(st.run.at("mu_prep"), 0.1);
  const auto stats = nlohmann::json::parse(st.text.at("statistics_json"));
  ASSERT_EQ(stats.size(), 2u);
  EXPECT_NEAR(stats[1]["p_Pa"].get<double>(), 1e5, 0.005 * 1e5);
  EXPECT_TRUE(stats[1]["creep_ok"].get<bool>());
  // the absolute time step: 0.17 × the Rayleigh time of the smallest sphere (E 5 GPa, ν 0.12,
  // ρ 2650), in the state and as printed
  const double dt = rayleigh_step(st);
  EXPECT_NEAR(st.dt_s, dt, 1e-12 * dt);
  char printed[64];
  std::snprintf(printed, sizeof printed, "dt %.4g s", dt);
  EXPECT_NE(prepared.out.find(printed), std::string::npos) << printed << "\n" << prepared.out;
  // the state's own p′ by Hertz at its overlaps: the READY target
  EXPECT_NEAR(hertz_reading(st).p_Pa, 1e5, 0.005 * 1e5);
}

TEST_F(DemCli, BenchPrintsOneJsonLine) {
  const CliRun r = run("dem bench " + (dir / "s.h5").string() + " --steps 200 --threads 1");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["particles"].get<int>(), 300);
  EXPECT_EQ(j["steps"].get<int>(), 200);
  EXPECT_EQ(j["threads"].get<int>(), 1);
  EXPECT_GT(j["seconds"].get<double>(), 0);
  EXPECT_NEAR(j["particle_steps_per_s"].get<double>(), 300.0 * 200 / j["seconds"].get<double>(), 1e-6 * j["particle_steps_per_s"].get<double>());
  // a prepared sample at rest: p′ does not move over 200 steps
  EXPECT_NEAR(j["p_end_Pa"].get<double>(), j["p_start_Pa"].get<double>(), 1e-3 * j["p_start_Pa"].get<double>());
}

TEST_F(DemCli, ExportLammpsWritesDataAndDeck) {
  const CliRun r = run("dem export-lammps " + (dir / "s.h5").string() + " --out " + (dir / "lmp").string() + " --steps 50");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "lmp" / "state.data"));
  std::ifstream in(dir / "lmp" / "in.graincal");
  std::stringstream s;
  s << in.rdbuf();
  EXPECT_NE(s.str().find("tangential mindlin NULL 1.0 0.29999999999999999 damping tsuji"),
            std::string::npos) << s.str();
  EXPECT_NE(s.str().find("run             50"), std::string::npos);
}

TEST_F(DemCli, SigtermWritesCheckpointAndExits143) {
  const std::string ck = (dir / "ck.h5").string();
  const std::string cmd = "sh -c '" + std::string(GRAINCAL_EXE) + " dem bench " + (dir / "s.h5").string() +
                          " --steps 100000000 --threads 1 --checkpoint " + ck +
                          " >/dev/null 2>&1 & pid=$!; sleep 2; kill -TERM $pid; wait $pid; exit $?'";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 143);
  const auto st = graincal::formats::read_dem_state(ck);
  EXPECT_EQ(st.particles(), 300u);
  EXPECT_GT(st.step, 0u);
}

TEST_F(DemCli, BadOptionsFailWithMessage) {
  const CliRun r = run("dem prepare --particles 300 --out /tmp/x.h5");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("--pressure"), std::string::npos) << r.out;
}

// --params goes through the one parameter-file reader (data_formats/params/dem_params.hpp):
// a distribution of E gives one modulus per sphere (stored per particle in the state), and
// the reader's errors (file:line:column, key) reach the user.
TEST_F(DemCli, PrepareReadsDemParamsWithModulusDistribution) {
  const std::string toml = (dir / "p.toml").string();
  std::ofstream(toml) << "format = \"graincal-dem-params\"\nversion = 1\n[material]\npoisson = 0.2\n"
                         "density_kg_m3 = 2500.0\n[material.E_Pa]\ndistribution = \"normal\"\nmean = 6.0e9\n"
                         "std = 1.0e9\nmin = 3.0e9\nmax = 9.0e9\nseed = 5\n[friction]\nmu = 0.4\nmu_prep = 0.2\n"
                         "[damping]\nrestitution = 0.6\nlocal = 0.05\n";
  // A tiny step budget: the run stops early (exit 3) but still writes its state.
  const CliRun r = run("dem prepare --particles 200 --pressure 1e5 --params " + toml +
                       " --threads 1 --max-steps 200 --out " + (dir / "pp.h5").string());
  EXPECT_EQ(r.rc, 3) << r.out;
  const auto st = graincal::formats::read_dem_state((dir / "pp.h5").string());
  ASSERT_EQ(st.E_Pa.size(), 200u) << r.out;
  double mean = 0, lo = 1e99, hi = 0;
  for (double e : st.E_Pa) { mean += e / 200; lo = std::min(lo, e); hi = std::max(hi, e); }
  EXPECT_NEAR(mean, 6.0e9, 4 * 1.0e9 / std::sqrt(200.0));  // 4 standard errors of the mean
  EXPECT_GE(lo, 3.0e9);
  EXPECT_LE(hi, 9.0e9);
  EXPECT_GT(hi - lo, 1.0e9);  // drawn, not one value
  for (double v : st.poisson) EXPECT_DOUBLE_EQ(v, 0.2);
  for (double d : st.density_kg_m3) EXPECT_DOUBLE_EQ(d, 2500.0);
  EXPECT_DOUBLE_EQ(st.run.at("restitution"), 0.6);
  EXPECT_DOUBLE_EQ(st.run.at("local_damping"), 0.05);
  EXPECT_DOUBLE_EQ(st.run.at("mu_prep"), 0.2);

  std::ofstream(toml) << "format = \"graincal-dem-params\"\nversion = 1\n[material]\nE = 5e10\n";
  const CliRun bad = run("dem prepare --particles 200 --pressure 1e5 --params " + toml + " --out " +
                         (dir / "bad.h5").string());
  EXPECT_NE(bad.rc, 0);
  EXPECT_NE(bad.out.find(toml + ":4"), std::string::npos) << bad.out;  // line of `E = …`
}

TEST_F(DemCli, PrepareTakesTheNormalLawOfTheParameterFileIntoTheState) {
  const std::string toml = (dir / "rough.toml").string();
  std::ofstream(toml) << "format = \"graincal-dem-params\"\nversion = 1\n[material]\npoisson = 0.12\n"
                         "density_kg_m3 = 2650.0\nE_Pa = 5e9\n[friction]\nmu = 0.3\n"
                         "[normal]\nlaw = \"rough_hertz\"\nroughness_m = 2e-7\nroughness_force_N = 0.05\n";
  const CliRun r = run("dem prepare --particles 200 --pressure 1e5 --params " + toml +
                       " --threads 1 --max-steps 200 --out " + (dir / "rough.h5").string());
  EXPECT_EQ(r.rc, 3) << r.out;  // tiny step budget: not ready, but the state is written
  EXPECT_NE(r.out.find("normal law rough_hertz"), std::string::npos) << r.out;
  const auto st = graincal::formats::read_dem_state((dir / "rough.h5").string());
  EXPECT_EQ(st.text.at("normal_law"), "rough_hertz");
  EXPECT_DOUBLE_EQ(st.run.at("roughness_m"), 2e-7);
  EXPECT_DOUBLE_EQ(st.run.at("roughness_force_N"), 0.05);
}

// `dem prepare --from STATE --mu M`: the committed 500-sphere state (μ 0.23, E 50 GPa,
// READY at 100 kPa) re-equilibrated at μ 0.15, as the seed study does before measuring at a
// new friction. The written state must keep the particles, carry μ = 0.15, be READY at the
// state's p′ (100 kPa) — read here from the overlaps by Hertz, not from the engine — obey
// Coulomb at the new μ at every stored contact (the input has many springs beyond that
// cone, so it had to slide them), and, with less friction, be denser at the same p′.
TEST(DemCliFrom, PrepareFromAStateAtANewFrictionIsReadyAtItsPressureWithTheNewMu) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("graincal_dem_cli_from_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string in_path = std::string(GRAINCAL_SOURCE_DIR) + "/tests/data/dem/p500_100kPa.h5";
  const auto in = graincal::formats::read_dem_state(in_path);
  const HertzReading before = hertz_reading(in);
  ASSERT_NEAR(run_value(in, "mu"), 0.23, 1e-12);
  ASSERT_NEAR(before.p_Pa, 1e5, 0.005 * 1e5);  // the state's p′: its READY target
  const double mu = 0.15;
  std::size_t beyond = 0;
  for (double r : before.ft_over_fn) beyond += r > 1.05 * mu;
  ASSERT_GT(beyond, before.stored_touching / 10) << "the new friction must matter to this state";

  const std::string out_path = (dir / "mu015.h5").string();
  const CliRun r = run("dem prepare --from " + in_path + " --mu 0.15 --pressure 1e5 --threads 1 --out " + out_path);
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("mu 0.23 -> 0.15"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("p'_target 100000 Pa: READY"), std::string::npos) << r.out;
  const auto out = graincal::formats::read_dem_state(out_path);

  // the particles kept, one by one; the material kept but for μ
  ASSERT_EQ(out.particles(), in.particles());
  for (std::size_t i = 0; i < in.particles(); ++i) {
    ASSERT_EQ(out.radius_m[i], in.radius_m[i]) << i;
    ASSERT_EQ(out.density_kg_m3[i], in.density_kg_m3[i]) << i;
  }
  EXPECT_EQ(run_value(out, "mu"), mu);
  for (double m : out.mu) EXPECT_EQ(m, mu);
  EXPECT_EQ(run_value(out, "E_Pa"), run_value(in, "E_Pa"));
  EXPECT_EQ(run_value(out, "poisson"), run_value(in, "poisson"));
  EXPECT_EQ(out.seed, in.seed);
  // E unchanged: the same absolute step, 0.17 × the Rayleigh time of the smallest sphere
  EXPECT_NEAR(out.dt_s, rayleigh_step(out), 1e-12 * out.dt_s);

  // READY at the state's p′, by the record and by Hertz at the written overlaps
  const auto stats = nlohmann::json::parse(out.text.at("statistics_json"));
  const auto stats_in = nlohmann::json::parse(in.text.at("statistics_json"));
  ASSERT_EQ(stats.size(), stats_in.size() + 1);
  const auto& last = stats.back();
  EXPECT_TRUE(last["converged"].get<bool>()) << last.dump();
  EXPECT_TRUE(last["creep_ok"].get<bool>()) << last.dump();
  EXPECT_EQ(last["mu"].get<double>(), mu);
  EXPECT_EQ(last["continued_from"].get<std::string>(), in_path);
  EXPECT_EQ(last["target_pressure_Pa"].get<double>(), 1e5);
  for (const auto& sk : last["sigma_Pa"]) EXPECT_NEAR(sk.get<double>(), 1e5, 0.005 * 1e5);
  const HertzReading after = hertz_reading(out);
  EXPECT_NEAR(after.p_Pa, 1e5, 0.005 * 1e5);
  EXPECT_NEAR(after.p_Pa, last["p_Pa"].get<double>(), 1e-3 * after.p_Pa);
  // Coulomb at the new μ at every stored contact that touches
  ASSERT_GT(after.stored_touching, out.particles() * 2);  // still jammed (Z > 4)
  const double worst = *std::max_element(after.ft_over_fn.begin(), after.ft_over_fn.end());
  EXPECT_LE(worst, mu * 1.01) << "a tangential spring beyond the new Coulomb cone";
  EXPECT_GT(worst, mu * 0.99);  // and the cone is reached: contacts slid to it
  // less friction, denser packing at the same p′
  EXPECT_LT(after.void_ratio, before.void_ratio - 0.01) << before.void_ratio << " -> " << after.void_ratio;
  std::printf("  --from at mu %.2f: p' %.6g Pa (Hertz at the overlaps; record %.6g), e %.4f -> %.4f, "
              "%zu of %zu input springs beyond the new cone, max k_t|xi|/f_n now %.4f\n",
              mu, after.p_Pa, last["p_Pa"].get<double>(), before.void_ratio, after.void_ratio, beyond,
              before.stored_touching, worst);
  std::filesystem::remove_all(dir);
}
