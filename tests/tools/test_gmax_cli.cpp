// End to end: `graincal gmax --params P.toml --pressures ...` prepares one sample, takes it
// through the pressures in turn, and reports G_max per stage with a Hardin fit; then the
// same tool on the states it wrote gives the same G_max (the state file carries everything
// the measurement needs). References, each computed here:
//  - the second method on every stage's state: the strain probe with sliding suppressed
//    (`gmax STATE --method both --stick`) gives the sticking G_max within the probe's 3%
//    (tests/dem/test_strain_probe.cpp). (The probe with the real μ is no reference for the
//    sticking value on these states: a quarter of their contacts are within 1% of the
//    Coulomb limit, and over a 1e-6 reversal some slide back — its unload slope came out
//    2–8% below the sticking G, its load slope 3–13% below the active set's.)
//  - Walton's (1987) effective medium in closed form from each state's p′, mechanical
//    coordination, rattler fraction and porosity (below): the reported Walton moduli are that
//    within 6% (the mean field takes equal spheres and equal forces; the grading is 2:1 —
//    measured 0.2–3.4%), and G_max is 0.35–0.65 of its no-slip value — the non-affine
//    relaxation of frictional Hertz packings at Z_mech ≈ 5 halves the affine modulus (0.43
//    on tests/dem's sample, 0.44 on the committed 2,000-sphere state) — and relaxes less at
//    higher p′ (Makse et al. 2004, Phys. Rev. E 70, 061302: the effective medium fails most
//    near isostaticity);
//  - Hardin's law: A and n are the least-squares line through (ln p′/p_a, ln G_max) of the
//    points in gmax.json, computed here, with Student-t intervals (t_{0.975, 3} = 3.182446305
//    from the tables); n lies between the affine exponent of the same states (Walton's
//    closed form: 1/3 plus the growth of Zφ) and 2/3, the exponent at the jamming point
//    (O'Hern et al. 2003, Phys. Rev. E 68, 011306: G ∝ p^{2/3} for Hertz spheres);
//  - the plot: a PNG of the figure's size, whose data files hold the points and the law;
//  - NOT READY states (a preparation criterion missed) stay out of the Hardin fit, or the fit
//    says it used them.
#include <gtest/gtest.h>

#include "data_formats/state/dem_state.hpp"
#include "tests/tools/run_command.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace {
namespace fs = std::filesystem;

struct Result {
  int exit_code;
  std::string out;
};
Result run(const std::string& args) {
  auto r = graincal::testing::run_graincal(args);
  return {r.exit_code, r.output};
}

// The sample's material (the parameter file below).
constexpr double kE = 5.0e9, kNu = 0.12;

// Walton (1987), equal spheres with an isotropic fabric, every contact at the mean force
// F = 4πR² p′ / (Zφ) (p′ = (1/3V) Σ f·l): a = R (3π p′ / (2E* Zφ))^{1/3}, k_n = 2E*a,
// k_t = 8G*a, so that R drops out:
//   G_no_slip = Zφ (2k_n + 3k_t)/(20πR) = (4E* + 24G*)/(20π) (Zφ)^{2/3} (3π p′/(2E*))^{1/3}
//   G_frictionless = 4E*/(20π) (…),  K = 4E*/(12π) (…)
// with Zφ over the mechanically stable spheres: Z_mech (1 − rattler fraction) φ.
struct Walton {
  double G_no_slip, G_frictionless, K;
};
Walton walton_closed_form(const nlohmann::json& point) {
  const double Es = kE / (2 * (1 - kNu * kNu)), Gs = kE / (2 * (1 + kNu)) / (2 * (2 - kNu));
  const double zphi = point["Z_mechanical"].get<double>() * (1 - point["rattler_fraction"].get<double>()) *
                      point["solid_fraction"].get<double>();
  const double scale = std::pow(zphi, 2.0 / 3.0) * std::cbrt(3 * std::numbers::pi * point["p_Pa"].get<double>() / (2 * Es));
  return {(4 * Es + 24 * Gs) / (20 * std::numbers::pi) * scale, 4 * Es / (20 * std::numbers::pi) * scale,
          4 * Es / (12 * std::numbers::pi) * scale};
}

// Least squares y = c0 + c1 x, with the standard errors of c0 and c1 (residual variance
// s² = SSR/(m − 2)).
struct Line {
  double c0, c1, se0, se1, s;
};
Line least_squares(const std::vector<double>& x, const std::vector<double>& y) {
  const double m = double(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) { mx += x[i] / m; my += y[i] / m; }
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) { sxx += (x[i] - mx) * (x[i] - mx); sxy += (x[i] - mx) * (y[i] - my); }
  Line l{};
  l.c1 = sxy / sxx;
  l.c0 = my - l.c1 * mx;
  double ssr = 0;
  for (std::size_t i = 0; i < x.size(); ++i) ssr += std::pow(y[i] - l.c0 - l.c1 * x[i], 2);
  if (x.size() > 2) {
    l.s = std::sqrt(ssr / (m - 2));
    l.se1 = l.s / std::sqrt(sxx);
    l.se0 = l.s * std::sqrt(1 / m + mx * mx / sxx);
  }
  return l;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::vector<std::array<double, 2>> read_xy(const fs::path& p) {
  std::vector<std::array<double, 2>> v;
  std::ifstream f(p);
  double x, y;
  while (f >> x >> y) v.push_back({x, y});
  return v;
}

std::uint32_t be32(const std::string& s, std::size_t at) {
  return (std::uint32_t(std::uint8_t(s[at])) << 24) | (std::uint32_t(std::uint8_t(s[at + 1])) << 16) |
         (std::uint32_t(std::uint8_t(s[at + 2])) << 8) | std::uint32_t(std::uint8_t(s[at + 3]));
}

// One pressure series, shared by the tests below (the preparation is the expensive part).
class GmaxCli : public ::testing::Test {
 protected:
  static fs::path dir;
  static Result series;
  static nlohmann::json j;
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("graincal_test_gmax_cli_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::ofstream(dir / "p.toml") << "format = \"graincal-dem-params\"\nversion = 1\n[material]\nE_Pa = 5.0e9\n"
                                     "poisson = 0.12\ndensity_kg_m3 = 2650.0\n[friction]\nmu = 0.23\n";
    series = run("gmax --params '" + (dir / "p.toml").string() +
                 "' --pressures 50,100,150,200,300 --particles 250 --method linear --out '" + (dir / "out").string() + "'");
    std::ifstream f(dir / "out" / "gmax.json");
    if (f.good()) j = nlohmann::json::parse(f);
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
};
fs::path GmaxCli::dir;
Result GmaxCli::series;
nlohmann::json GmaxCli::j;

}  // namespace

TEST_F(GmaxCli, EveryStageAgainstTheStrainProbeAndWaltonsEffectiveMedium) {
  ASSERT_EQ(series.exit_code, 0) << series.out;
  EXPECT_NE(series.out.find("Hardin: G_max = A (p'/100 kPa)^n"), std::string::npos) << series.out;
  EXPECT_NE(series.out.find("elastic response on reversal"), std::string::npos) << series.out;
  ASSERT_EQ(j["points"].size(), 5u) << series.out;
  // the second method on the five states the series wrote, sliding suppressed
  std::string states;
  for (const char* p : {"50", "100", "150", "200", "300"})
    states += " '" + (dir / "out" / ("state_p" + std::string(p) + "kPa.h5")).string() + "'";
  const Result probed = run("gmax" + states + " --method both --stick --out '" + (dir / "stick").string() + "'");
  ASSERT_EQ(probed.exit_code, 0) << probed.out;
  std::ifstream f(dir / "stick" / "gmax.json");
  ASSERT_TRUE(f.good()) << probed.out;
  const nlohmann::json k = nlohmann::json::parse(f);
  ASSERT_EQ(k["points"].size(), 5u);

  double prev = 0;
  std::vector<double> relaxation;  // G_max / Walton no-slip, stage by stage
  for (std::size_t i = 0; i < 5; ++i) {
    const nlohmann::json& p = j["points"][i];
    const std::string at = p["state"].get<std::string>();
    ASSERT_TRUE(p["preparation"]["converged"].get<bool>()) << at << ": " << p["preparation"].dump();
    ASSERT_TRUE(p["G_max_Pa"].is_number()) << at;
    const double G = p["G_max_Pa"].get<double>();
    EXPECT_GT(G, prev) << at;
    prev = G;
    EXPECT_EQ(p["linear"]["stick"]["G_triaxial_Pa"].get<double>(), G) << at;  // the definition printed
    EXPECT_EQ(p["contacts"]["kn_counts"].size(), 20u);
    // first loading: the active set, valid, softer than reversal
    const auto& active = p["linear"]["active_set"];
    ASSERT_TRUE(active.is_object()) << at;
    ASSERT_TRUE(active["valid"].get<bool>()) << at << ": " << active["note"];
    const double G_active = active["G_triaxial_Pa"].get<double>();
    EXPECT_LE(G_active, G * (1 + 1e-9)) << at;
    EXPECT_GT(G_active, 0.0) << at;

    // the second method, on the state the series wrote
    const nlohmann::json& q = k["points"][i];
    ASSERT_EQ(q["state"].get<std::string>(), "state_" + at);
    ASSERT_TRUE(q["G_max_Pa"].is_number()) << at;
    EXPECT_NEAR(q["G_max_Pa"].get<double>(), G, 1e-9 * G) << at;  // the state carries the measurement
    const auto& probe = q["probe"];
    ASSERT_TRUE(probe["valid"].get<bool>()) << at << ": " << probe["note"];
    EXPECT_EQ(probe["max_sliding_contacts"].get<std::size_t>(), 0u) << at;
    EXPECT_NEAR(probe["G_Pa"].get<double>() / G, 1.0, 0.03) << at;
    EXPECT_NEAR(probe["G_load_Pa"].get<double>() / probe["G_unload_Pa"].get<double>(), 1.0, 0.01) << at;

    // Walton's effective medium, in closed form from the state's own p′, Z, φ
    const Walton w = walton_closed_form(p);
    EXPECT_NEAR(p["walton"]["G_no_slip_Pa"].get<double>() / w.G_no_slip, 1.0, 0.06) << at;
    EXPECT_NEAR(p["walton"]["G_frictionless_Pa"].get<double>() / w.G_frictionless, 1.0, 0.06) << at;
    EXPECT_NEAR(p["walton"]["K_Pa"].get<double>() / w.K, 1.0, 0.06) << at;
    relaxation.push_back(G / w.G_no_slip);
    EXPECT_GT(G / w.G_no_slip, 0.35) << at;
    EXPECT_LT(G / w.G_no_slip, 0.65) << at;
    EXPECT_LT(G, p["linear"]["affine"]["G_triaxial_Pa"].get<double>()) << at;  // relaxation only softens
    std::printf("  %s: p' %.4g kPa  Z_mech %.3f  G_max %.4g MPa = %.3f x Walton no-slip (closed form %.4g, reported %.4g MPa); "
                "probe --stick / G_max %.4f; G_active / G_max %.4f\n",
                at.c_str(), p["p_Pa"].get<double>() / 1e3, p["Z_mechanical"].get<double>(), G / 1e6, G / w.G_no_slip,
                w.G_no_slip / 1e6, p["walton"]["G_no_slip_Pa"].get<double>() / 1e6, probe["G_Pa"].get<double>() / G,
                G_active / G);
  }
  EXPECT_GT(relaxation.back(), relaxation.front()) << "the relaxation should weaken as Z grows with p'";
}

TEST_F(GmaxCli, HardinFitIsTheLeastSquaresLineThroughItsPointsAndItsExponentIsPhysical) {
  ASSERT_EQ(series.exit_code, 0) << series.out;
  ASSERT_EQ(j["points"].size(), 5u);
  const auto& h = j["hardin"];
  EXPECT_EQ(h["reference_pressure_Pa"].get<double>(), 1e5);
  std::vector<double> x, y, yw;
  for (const auto& p : j["points"]) {
    x.push_back(std::log(p["p_Pa"].get<double>() / 1e5));
    y.push_back(std::log(p["G_max_Pa"].get<double>()));
    yw.push_back(std::log(walton_closed_form(p).G_no_slip));
  }
  const Line l = least_squares(x, y);
  const double t = 3.182446305284263;  // Student t, 0.975, 3 degrees of freedom
  ASSERT_EQ(h["points"].get<std::size_t>(), 5u);
  ASSERT_TRUE(h["has_intervals"].get<bool>());
  EXPECT_NEAR(h["n"].get<double>(), l.c1, 1e-9);
  EXPECT_NEAR(h["A_Pa"].get<double>(), std::exp(l.c0), 1e-9 * std::exp(l.c0));
  EXPECT_NEAR(h["n_interval"][0].get<double>(), l.c1 - t * l.se1, 1e-9);
  EXPECT_NEAR(h["n_interval"][1].get<double>(), l.c1 + t * l.se1, 1e-9);
  EXPECT_NEAR(h["A_interval_Pa"][0].get<double>(), std::exp(l.c0 - t * l.se0), 1e-9 * std::exp(l.c0));
  EXPECT_NEAR(h["A_interval_Pa"][1].get<double>(), std::exp(l.c0 + t * l.se0), 1e-9 * std::exp(l.c0));
  EXPECT_NEAR(h["relative_scatter"].get<double>(), l.s, 1e-9);
  // the exponent: above the affine one of the same states (1/3 plus the growth of Zφ),
  // below the jamming point's 2/3, and resolved (its interval narrower than that range)
  const double n = l.c1, n_affine = least_squares(x, yw).c1;
  EXPECT_GT(n_affine, 1.0 / 3.0);
  EXPECT_GT(h["n_interval"][0].get<double>(), n_affine);
  EXPECT_LT(h["n_interval"][1].get<double>(), 2.0 / 3.0);
  std::printf("  Hardin n %.4f [%.4f, %.4f], affine (Walton at the states' Z, phi) %.4f, A %.4g MPa\n", n,
              h["n_interval"][0].get<double>(), h["n_interval"][1].get<double>(), n_affine, h["A_Pa"].get<double>() / 1e6);

  // the plot: a PNG of the figure's size (900 × 700, tools/plot/gnuplot.hpp), drawn from
  // the points and the fitted law
  const std::string png = slurp(dir / "out" / "gmax_p.png");
  ASSERT_GT(png.size(), 5000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(be32(png, 16), 900u);
  EXPECT_EQ(be32(png, 20), 700u);
  EXPECT_EQ(png.substr(png.size() - 8, 4), "IEND");
  const auto pts = read_xy(dir / "out" / "gmax_p.png.0.0.dat");
  ASSERT_EQ(pts.size(), 5u);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(pts[i][0], x[i] / std::log(10.0), 1e-9);
    EXPECT_NEAR(pts[i][1], std::exp(y[i]), 1e-8 * std::exp(y[i]));
  }
  const auto law = read_xy(dir / "out" / "gmax_p.png.0.1.dat");
  ASSERT_GT(law.size(), 10u);
  EXPECT_LT(law.front()[0], pts.front()[0]);
  EXPECT_GT(law.back()[0], pts.back()[0]);
  for (const auto& [lx, ly] : law) {
    const double G = std::exp(l.c0 + l.c1 * lx * std::log(10.0));
    EXPECT_NEAR(ly, G, 1e-8 * G) << lx;
  }
}

TEST_F(GmaxCli, AStateItWroteMeasuresTheSameAgainAndFillsTheTable) {
  ASSERT_EQ(series.exit_code, 0) << series.out;
  ASSERT_EQ(j["points"].size(), 5u);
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
}

// A state that missed a preparation criterion is measured (its G_max is reported, its
// readiness recorded) but its point must not enter the Hardin fit unannounced: either the
// fit leaves it out, or the fit names it. Three READY states (one sample prepared at 50, 100
// and 200 kPa) and one NOT READY (the 100 kPa state taken towards 150 kPa on a step budget
// too small for the creep test: exit 3, "step budget exhausted").
TEST(GmaxCliReadiness, NotReadyStatesStayOutOfTheHardinFitOrTheFitSaysSo) {
  const fs::path dir = fs::temp_directory_path() / ("graincal_test_gmax_ready_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string s = (dir / "s.h5").string();
  const Result prep = run("dem prepare --particles 250 --pressure 5e4 1e5 2e5 --E 5e9 --seed 3 --threads 1 --out " + s);
  ASSERT_EQ(prep.exit_code, 0) << prep.out;
  const std::string nr = (dir / "state_not_ready.h5").string();
  const Result short_run = run("dem prepare --from " + (dir / "s_p100000.h5").string() +
                               " --pressure 1.5e5 --max-steps 1500 --threads 1 --out " + nr);
  ASSERT_EQ(short_run.exit_code, 3) << short_run.out;
  ASSERT_NE(short_run.out.find("NOT READY"), std::string::npos) << short_run.out;

  const Result g = run("gmax " + (dir / "s_p50000.h5").string() + " " + (dir / "s_p100000.h5").string() + " " + nr +
                       " " + s + " --method linear --out " + (dir / "g").string());
  ASSERT_TRUE(g.exit_code == 0 || g.exit_code == 3) << g.out;
  std::ifstream f(dir / "g" / "gmax.json");
  ASSERT_TRUE(f.good()) << g.out;
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["points"].size(), 4u);
  std::vector<double> x, y;
  for (const auto& p : j["points"]) {
    const std::string name = p["state"].get<std::string>(), ready = p["readiness"].get<std::string>();
    ASSERT_TRUE(p["G_max_Pa"].is_number()) << name;  // jammed: it has a modulus
    if (name == "state_not_ready") {
      EXPECT_EQ(ready.rfind("NOT READY", 0), 0u) << ready;
      continue;
    }
    EXPECT_EQ(ready, "ready") << name;
    x.push_back(std::log(p["p_Pa"].get<double>() / 1e5));
    y.push_back(std::log(p["G_max_Pa"].get<double>()));
  }
  ASSERT_EQ(x.size(), 3u);
  ASSERT_TRUE(j.contains("hardin")) << g.out;
  const nlohmann::json& h = j["hardin"];
  const std::string said = h.dump();
  const bool flagged = said.find("state_not_ready") != std::string::npos || said.find("NOT READY") != std::string::npos;
  if (!flagged) {
    // left out: the fit is the least-squares line through the three READY points alone
    EXPECT_EQ(h["points"].get<std::size_t>(), 3u) << "a NOT READY state entered the Hardin fit unannounced: " << said;
    EXPECT_NEAR(h["n"].get<double>(), least_squares(x, y).c1, 1e-9) << said;
  }
  fs::remove_all(dir);
}

TEST(GmaxCliOptions, BadOptionsSayWhatIsWrong) {
  const Result m = run("gmax --params /dev/null --pressures 100 --out /tmp/x --method fast");
  EXPECT_EQ(m.exit_code, 2);
  EXPECT_NE(m.out.find("--method must be probe, linear or both"), std::string::npos) << m.out;
  const Result none = run("gmax");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.out.find("either state files or --params"), std::string::npos) << none.out;
}

// `gmax --params` makes the sample the parameter file describes, as `dem prepare --params`
// does (one recipe: dem_core/prepare/sample_recipe.hpp) — before, it ran smooth Hertz at the
// mean E with the default damping whatever the file said. References: the file itself (law,
// roughness, restitution, μ_prep then μ) and the lognormal the file declares (the drawn
// moduli's mean and spread within their sampling error: 4 standard errors), and the other
// command (same file, seed and pressure: the same state, so the same G_max to round-off).
TEST(GmaxCliParams, TheSampleIsTheOneTheParameterFileDescribes) {
  const fs::path dir = fs::temp_directory_path() / ("graincal_test_gmax_recipe_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  constexpr double mean = 5.0e9, sd = 1.0e9;
  std::ofstream(dir / "p.toml") << "format = \"graincal-dem-params\"\nversion = 1\n[material]\npoisson = 0.12\n"
                                   "density_kg_m3 = 2650.0\n[material.E_Pa]\ndistribution = \"lognormal\"\n"
                                   "mean = 5.0e9\nstd = 1.0e9\nseed = 7\n[friction]\nmu = 0.2\nmu_prep = 0.4\n"
                                   "[normal]\nlaw = \"rough_hertz\"\nroughness_m = 2.0e-7\nroughness_force_N = 0.05\n"
                                   "[damping]\nrestitution = 0.3\n";
  const std::string P = "'" + (dir / "p.toml").string() + "'";
  const Result g = run("gmax --params " + P + " --pressures 50 --particles 250 --seed 5 --threads 1 --out '" +
                       (dir / "g").string() + "'");
  ASSERT_EQ(g.exit_code, 0) << g.out;
  const graincal::formats::DemState st = graincal::formats::read_dem_state((dir / "g" / "state_p50kPa.h5").string());
  EXPECT_EQ(st.text.at("normal_law"), "rough_hertz");
  EXPECT_EQ(st.run.at("roughness_m"), 2.0e-7);
  EXPECT_EQ(st.run.at("roughness_force_N"), 0.05);
  EXPECT_EQ(st.run.at("restitution"), 0.3);
  EXPECT_EQ(st.run.at("mu_prep"), 0.4);
  ASSERT_EQ(st.E_Pa.size(), 250u) << "one modulus per sphere";
  for (double m : st.mu) EXPECT_EQ(m, 0.2);
  double s1 = 0, s2 = 0;
  for (double e : st.E_Pa) s1 += e, s2 += e * e;
  const double n = double(st.E_Pa.size()), m = s1 / n, s = std::sqrt((s2 - n * m * m) / (n - 1));
  EXPECT_NEAR(m, mean, 4 * sd / std::sqrt(n));
  EXPECT_NEAR(s, sd, 4 * sd / std::sqrt(2 * (n - 1)));  // the standard error of a standard deviation

  const std::string s_path = (dir / "d.h5").string();
  const Result d = run("dem prepare --params " + P + " --pressure 5e4 --particles 250 --seed 5 --threads 1 --out '" +
                       s_path + "'");
  ASSERT_EQ(d.exit_code, 0) << d.out;
  const Result again = run("gmax '" + s_path + "' --method linear --threads 1 --out '" + (dir / "again").string() + "'");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  std::ifstream a(dir / "g" / "gmax.json"), b(dir / "again" / "gmax.json");
  const nlohmann::json ja = nlohmann::json::parse(a), jb = nlohmann::json::parse(b);
  const double Ga = ja["points"][0]["G_max_Pa"].get<double>(), Gb = jb["points"][0]["G_max_Pa"].get<double>();
  EXPECT_NEAR(Ga, Gb, 1e-9 * Ga) << "the same file, seed and pressure made different samples";
  EXPECT_EQ(jb["points"][0]["readiness"], "ready");
  // A state gmax --params wrote carries its preparation record.
  const Result own = run("gmax '" + (dir / "g" / "state_p50kPa.h5").string() + "' --method linear --threads 1");
  EXPECT_EQ(own.exit_code, 0) << own.out;
  fs::remove_all(dir);
}
