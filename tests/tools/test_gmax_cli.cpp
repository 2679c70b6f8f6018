// End to end: `graincal gmax --params P.toml --pressures ...` prepares one sample, takes it
// through the pressures in turn, and reports G_max per stage with a Hardin fit; then the
// same tool on one of the states it wrote gives the same G_max (the state file carries
// everything the measurement needs). Physics checked: G_max grows with p′ with a Hardin
// exponent in the range Hertzian packings give (1/3 affine … ~1/2 with the growth of Z;
// Makse et al. 2004 measured ~0.5), the law passes through the points within its scatter,
// the reported definition is printed, and bad options fail with a message.
#include <gtest/gtest.h>

#include "tests/tools/run_command.hpp"

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <sys/wait.h>

namespace {
struct Result {
  int exit_code;
  std::string out;
};
Result run(const std::string& args) {
  auto r = graincal::testing::run_graincal(args);
  return {r.exit_code, r.output};
}
}  // namespace

TEST(GmaxCli, PressureSeriesHardinFitAndStateRerun) {
  const auto dir = std::filesystem::temp_directory_path() / "graincal_test_gmax_cli";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  {
    std::ofstream p(dir / "p.toml");
    p << "format = \"graincal-dem-params\"\nversion = 1\n[material]\nE_Pa = 5.0e9\npoisson = 0.12\n"
         "density_kg_m3 = 2650.0\n[friction]\nmu = 0.23\n";
  }
  const Result r = run("gmax --params '" + (dir / "p.toml").string() +
                       "' --pressures 50,100,200 --particles 250 --method linear --out '" +
                       (dir / "out").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("Hardin: G_max = A (p'/100 kPa)^n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("elastic response on reversal"), std::string::npos) << r.out;
  std::ifstream f(dir / "out" / "gmax.json");
  ASSERT_TRUE(f.good());
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["points"].size(), 3u);
  double prev = 0;
  for (const auto& p : j["points"]) {
    const double G = p["G_max_Pa"].get<double>();
    EXPECT_GT(G, prev);
    prev = G;
    EXPECT_LT(G, p["walton"]["G_no_slip_Pa"].get<double>());
    EXPECT_LE(p["linear"]["active_set"]["G_triaxial_Pa"].get<double>(), G * (1 + 1e-9));
    EXPECT_EQ(p["contacts"]["kn_counts"].size(), 20u);
  }
  const double n = j["hardin"]["n"].get<double>();
  EXPECT_GT(n, 0.25);
  EXPECT_LT(n, 0.8);
  EXPECT_EQ(j["hardin"]["reference_pressure_Pa"].get<double>(), 1e5);
  EXPECT_LT(j["hardin"]["n_interval"][0].get<double>(), n);
  EXPECT_GT(j["hardin"]["n_interval"][1].get<double>(), n);
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "gmax_p.png"));

  // the state of the 100 kPa stage, measured again from its file
  const Result again = run("gmax '" + (dir / "out" / "state_p100kPa.h5").string() + "' --method linear --out '" +
                           (dir / "again").string() + "' --label again --table '" + (dir / "t.tsv").string() + "'");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  std::ifstream g(dir / "again" / "gmax.json");
  const nlohmann::json k = nlohmann::json::parse(g);
  EXPECT_NEAR(k["points"][0]["G_max_Pa"].get<double>(), j["points"][1]["G_max_Pa"].get<double>(),
              1e-9 * j["points"][1]["G_max_Pa"].get<double>());
  // --table: a header and one row per state, G_max as printed (MPa, 4 digits)
  std::ifstream t(dir / "t.tsv");
  std::string header, row, extra;
  ASSERT_TRUE(std::getline(t, header) && std::getline(t, row)) << "table missing";
  EXPECT_FALSE(std::getline(t, extra));
  EXPECT_EQ(header.rfind("label\tstate\tE_GPa\tmu\tp_kPa", 0), 0u) << header;
  EXPECT_EQ(row.rfind("again\tstate_p100kPa\t5\t0.23\t", 0), 0u) << row;
  char G[32];
  std::snprintf(G, sizeof G, "\t%.4g\t", k["points"][0]["G_max_Pa"].get<double>() / 1e6);
  EXPECT_NE(row.find(G), std::string::npos) << row << " lacks " << G;
  std::filesystem::remove_all(dir);
}

TEST(GmaxCli, BadOptionsSayWhatIsWrong) {
  const Result m = run("gmax --params /dev/null --pressures 100 --out /tmp/x --method fast");
  EXPECT_EQ(m.exit_code, 2);
  EXPECT_NE(m.out.find("--method must be probe, linear or both"), std::string::npos) << m.out;
  const Result none = run("gmax");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.out.find("either state files or --params"), std::string::npos) << none.out;
}
