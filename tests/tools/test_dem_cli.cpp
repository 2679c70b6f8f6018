// graincal dem: prepare prints its criteria and writes a state that bench, export-lammps
// and a restart read; bench prints one JSON line; SIGTERM writes a checkpoint, exit 143.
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

#include "data_formats/state/dem_state.hpp"

namespace {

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
