// Normal-test fits against an independent truth: logs built here from Hertz's closed form
// (written out in this file, not lib/laws: a kernel error in lib/laws cannot cancel between
// the generator and the fitter), the virtual apparatus (its own asperity layer model and
// sensor model, written separately) and the bench's truth.json.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/normal_fit.hpp"
#include "tests/lib/interval_coverage.hpp"
#include "tests/test_data.hpp"

using namespace graincal;

namespace {

fit::NormalFitResult fit_virtual(const apparatus::Config& config, nlohmann::json* truth = nullptr) {
  auto run = apparatus::simulate_apparatus(config);
  if (truth) *truth = run.truth;
  return fit::fit_normal_test(run.log);
}

double value(const fit::FitSummary& s, const char* name) {
  const auto* p = s.find(name);
  EXPECT_NE(p, nullptr) << name;
  return p ? p->value : std::nan("");
}

void expect_normal_accuracy(const fit::FitSummary& s, double E, double delta0, const std::string& what) {
  EXPECT_TRUE(s.converged) << what << ": " << s.message;
  EXPECT_TRUE(s.usable) << what << ": " << s.message;
  EXPECT_NEAR(value(s, "E_Pa") / E, 1.0, 0.02) << what;
  EXPECT_NEAR(value(s, "plastic_offset_m"), delta0, std::max(0.1 * delta0, 0.1e-6)) << what;
}

// ---- An independent closed form (Johnson, K.L. (1985) Contact Mechanics, §4.2, eqs. 4.22–4.23):
// two spheres of one material, E* = E / (2(1 − ν²)), 1/R* = 1/R1 + 1/R2,
//   F = (4/3) E* √R* u^{3/2}   (u: elastic overlap).
// With an initial plastic (asperity) layer δ0 that gives way over a force scale F_y on first
// loading, the overlap that carries F is u(F) = δ0 (1 − e^{−F/F_y}) + (3F / (4E*√R*))^{2/3};
// the generator inverts it by bisection (here, not lib/laws).
struct HertzTruth {
  double E = 62e9, nu = 0.12, R1 = 0.72e-3, R2 = 0.81e-3;
  double delta0 = 0.0, Fy = 0.25;    // asperity layer (0: pure Hertz)
  double x0 = 2.0e-6;                // arm position at first touch (the contact point)
  double rate = 0.01e-6, dt = 0.5;   // arm speed (m/s), sampling interval (s)
  double Fmax = 10.0;
  double sigma_F = 0.004, sigma_d = 3.5e-9;  // Gaussian sensor noise
  double E_star() const { return E / (2.0 * (1.0 - nu * nu)); }
  double R_star() const { return 1.0 / (1.0 / R1 + 1.0 / R2); }
  double hertz(double u) const { return u > 0 ? 4.0 / 3.0 * E_star() * std::sqrt(R_star()) * std::pow(u, 1.5) : 0.0; }
  double overlap(double F, double Fcrushed) const {  // Fcrushed: largest force carried so far
    const double layer = delta0 * (1.0 - std::exp(-std::max(F, Fcrushed) / Fy));
    return layer + std::pow(3.0 * F / (4.0 * E_star() * std::sqrt(R_star())), 2.0 / 3.0);
  }
  double force(double u, double Fcrushed) const {
    if (!(u > 0)) return 0.0;
    if (delta0 == 0.0) return hertz(u);
    double lo = 0, hi = hertz(u);  // the layer only takes overlap away
    if (overlap(hi, Fcrushed) < u) return hi;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (overlap(mid, std::max(mid, Fcrushed)) < u ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  }
};

// Approach (400 rows at F = 0), loading at constant arm speed up to Fmax, unloading back past
// separation; readings = truth + seeded Gaussian noise, no quantisation (the resolutions the
// log declares are well below the noise, so the fit's noise floor is the noise).
ApparatusLog closed_form_normal_log(const HertzTruth& h, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  ApparatusLog log;
  log.source_path = "closed-form-hertz-" + std::to_string(seed) + ".csv";
  log.test = TestKind::normal;
  log.radius1_m = h.R1, log.radius2_m = h.R2, log.poisson = h.nu;
  log.metadata["force_resolution_N"] = "0.0001";
  log.metadata["disp_resolution_um"] = "0.0001";
  auto row = [&](double t, double arm, double F) {
    log.time_s.push_back(t);
    log.normal_disp_m.push_back(arm + h.sigma_d * g(rng));
    log.normal_force_N.push_back(F + h.sigma_F * g(rng));
    log.tangential_disp_m.push_back(0.0);
    log.tangential_force_N.push_back(0.0);
  };
  std::size_t i = 0;
  double arm = 0, F = 0, Fcrushed = 0;
  for (; arm < h.x0; ++i) row(i * h.dt, arm = i * h.dt * h.rate, 0.0);
  const std::size_t load_begin = i;
  while (F < h.Fmax) {
    arm = i * h.dt * h.rate;
    F = h.force(arm - h.x0, Fcrushed);
    Fcrushed = std::max(Fcrushed, F);
    row(i * h.dt, arm, F);
    ++i;
  }
  const std::size_t unload_begin = i;
  const double top = arm;
  for (std::size_t k = 1; top - k * h.dt * h.rate > h.x0 - 0.5e-6; ++k, ++i) {
    arm = top - k * h.dt * h.rate;
    row(i * h.dt, arm, h.force(arm - h.x0, Fcrushed));
  }
  log.phases = {{PhaseKind::approach, 0, load_begin, 0},
                {PhaseKind::load, load_begin, unload_begin, 0},
                {PhaseKind::unload, unload_begin, i, 0}};
  log.phases_from_column = true;
  return log;
}

using test::Coverage;
using test::expect_honest;

}  // namespace

// The generator itself against the closed form written differently: at the top of the
// loading branch the force it returns is Hertz about the shifted origin x0 + δ0.
TEST(FitNormal, ClosedFormGeneratorIsHertzAboutTheShiftedOrigin) {
  HertzTruth h;
  h.delta0 = 0.45e-6;
  const double u = 5.0e-6;
  const double F = h.force(u, 0.0);
  // Johnson eq. 4.23 inverted: a = (3FR*/(4E*))^{1/3}, elastic overlap a²/R*
  const double a = std::cbrt(3.0 * F * h.R_star() / (4.0 * h.E_star()));
  EXPECT_NEAR(a * a / h.R_star() + h.delta0 * (1 - std::exp(-F / h.Fy)), u, 1e-15);
  EXPECT_NEAR(F, 4.0 / 3.0 * h.E_star() * std::sqrt(h.R_star()) * std::pow(u - h.delta0, 1.5), 1e-9 * F);
}

// Pure Hertz (δ0 = 0, as for polished or glass spheres): the fit must be usable (the offset
// it cannot find held at 0, lib/fit/normal_fit.hpp) and its intervals honest.
TEST(FitNormal, ClosedFormHertzLogsAreUsableAndIntervalsHoldTheTruth) {
  HertzTruth h;  // pure Hertz: δ0 = 0
  Coverage E, contact;
  std::string unusable;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto r = fit::fit_normal_test(closed_form_normal_log(h, seed));
    // the fitter's E* and R* against Johnson's definitions, computed here
    EXPECT_NEAR(r.E_star_Pa / (value(r.summary, "E_Pa") / (2 * (1 - h.nu * h.nu))), 1.0, 1e-12);
    EXPECT_NEAR(r.R_star_m / h.R_star(), 1.0, 1e-12);
    EXPECT_NEAR(value(r.summary, "E_Pa") / h.E, 1.0, 0.01) << "seed " << seed;
    EXPECT_LT(value(r.summary, "plastic_offset_m"), 0.05e-6) << "seed " << seed;
    if (!r.summary.usable) {
      unusable += "\n  seed " + std::to_string(seed) + ": " + r.summary.message;
      continue;
    }
    E.add(r.summary, "E_Pa", h.E);
    contact.add(r.summary, "contact_disp_m", h.x0);
  }
  EXPECT_GE(E.n, 19) << "pure-Hertz logs fitted usable in " << E.n << " of 20:" << unusable;
  expect_honest(E, "closed-form Hertz, E_Pa");
  expect_honest(contact, "closed-form Hertz, contact_disp_m");
}

TEST(FitNormal, ClosedFormHertzWithPlasticOffsetIntervalsHoldTheTruth) {
  for (const auto& [E, delta0] : {std::pair{62e9, 0.45e-6}, std::pair{85e9, 0.25e-6}}) {
    HertzTruth h;
    h.E = E;
    h.delta0 = delta0;
    Coverage cE, cd0, cFy;
    for (std::uint64_t seed = 101; seed <= 120; ++seed) {
      const auto r = fit::fit_normal_test(closed_form_normal_log(h, seed));
      EXPECT_TRUE(r.summary.usable) << "seed " << seed << ": " << r.summary.message;
      if (!r.summary.usable) continue;
      cE.add(r.summary, "E_Pa", h.E);
      cd0.add(r.summary, "plastic_offset_m", h.delta0);
      cFy.add(r.summary, "soft_start_force_N", h.Fy);
    }
    const std::string at = " (E " + std::to_string(E / 1e9).substr(0, 4) + " GPa, delta0 " +
                           std::to_string(delta0 * 1e6).substr(0, 4) + " um)";
    expect_honest(cE, "closed-form Hertz + offset, E_Pa" + at);
    expect_honest(cd0, "closed-form Hertz + offset, plastic_offset_m" + at);
    expect_honest(cFy, "closed-form Hertz + offset, soft_start_force_N" + at);
  }
}

TEST(FitNormal, VirtualApparatusSeedsRecoverDeclaredPhysics) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    nlohmann::json truth;
    const auto r = fit_virtual(apparatus::lbs_normal_test(seed), &truth);
    expect_normal_accuracy(r.summary, truth["E_Pa"], truth["plastic_offset_m"], "seed " + std::to_string(seed));
    EXPECT_NEAR(value(r.summary, "contact_disp_m"), double(truth["contact_point_m"]), 0.1e-6);
    EXPECT_GT(r.summary.goodness.reduced_chi2, 0.3);
    EXPECT_LT(r.summary.goodness.reduced_chi2, 3.0);
  }
}

TEST(FitNormal, OtherGrainsAndOffsets) {
  auto c = apparatus::lbs_normal_test(11);
  c.pair.E_Pa = 85e9;
  c.pair.radius1_m = 0.95e-3;
  c.pair.radius2_m = 0.88e-3;
  c.grain.plastic_offset_m = 0.25e-6;
  c.normal.max_force_N = 7.0;
  nlohmann::json truth;
  const auto r = fit_virtual(c, &truth);
  expect_normal_accuracy(r.summary, 85e9, 0.25e-6, "E=85 GPa, δ0=0.25 µm");
}

TEST(FitNormal, CleanHertzHasNoOffsetAndExactModulus) {
  const auto r = fit_virtual(apparatus::clean_hertz_test(1));
  EXPECT_TRUE(r.summary.converged) << r.summary.message;
  EXPECT_NEAR(value(r.summary, "E_Pa") / 62e9, 1.0, 1e-3);
  EXPECT_LT(value(r.summary, "plastic_offset_m"), 0.01e-6);
}

TEST(FitNormal, TangentStiffnessOfLawIsTwoEStarA) {
  const auto r = fit_virtual(apparatus::lbs_normal_test(3));
  const auto& k = r.stiffness;
  ASSERT_FALSE(k.disp_m.empty());
  // at the top of the loading branch the asperity layer has given way: law → 2E*a
  const std::size_t last = k.disp_m.size() - 1;
  EXPECT_NEAR(k.law_N_per_m[last] / k.hertz_2Ea_N_per_m[last], 1.0, 1e-3);
  // and the data's smoothed derivative agrees with the law in the upper half
  std::size_t n = 0;
  double rel = 0;
  for (std::size_t i = k.disp_m.size() / 2; i + 20 < k.disp_m.size(); ++i)
    if (std::isfinite(k.data_N_per_m[i])) rel += std::abs(k.data_N_per_m[i] / k.law_N_per_m[i] - 1.0), ++n;
  ASSERT_GT(n, 10u);
  EXPECT_LT(rel / double(n), 0.05);
}

TEST(FitNormal, BenchLogsMatchTruth) {
  const std::string dir = graincal::test::bench_data_dir().string() + "/";
  std::ifstream in(dir + "truth.json");
  ASSERT_TRUE(in) << "missing " << dir << "truth.json";
  const auto truth = nlohmann::json::parse(in);
  for (const char* name : {"LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv"}) {
    const auto log = read_apparatus_log(dir + name);
    const auto r = fit::fit_normal_test(log);
    expect_normal_accuracy(r.summary, truth[name]["E_Pa"], truth[name]["plastic_offset_m"], name);
    // intervals are honest: the truth lies within a few standard errors
    const auto* E = r.summary.find("E_Pa");
    EXPECT_LT(std::abs(E->value - double(truth[name]["E_Pa"])), 5 * E->std_error) << name;
  }
}

TEST(FitNormal, NoContactGivesAMessageNotNumbers) {
  auto c = apparatus::lbs_normal_test(2);
  c.normal.max_force_N = 0.01;  // stops before the force reads anything
  auto run = apparatus::simulate_apparatus(c);
  const auto r = fit::fit_normal_test(run.log);
  EXPECT_FALSE(r.summary.usable);
  EXPECT_FALSE(r.summary.message.empty());
  EXPECT_TRUE(r.summary.parameters.empty()) << "no real-looking numbers for a failed fit";
}

TEST(FitNormal, TooFewPointsInContact) {
  auto c = apparatus::lbs_normal_test(4);
  c.normal.max_force_N = 0.15;  // a handful of rows above the window's lower bound
  c.normal.rate_m_per_s = 0.05e-6;
  auto run = apparatus::simulate_apparatus(c);
  const auto r = fit::fit_normal_test(run.log);
  EXPECT_FALSE(r.summary.usable);
  EXPECT_NE(r.summary.message.find("too few points"), std::string::npos) << r.summary.message;
  EXPECT_TRUE(r.summary.parameters.empty());
}

TEST(FitNormal, ForceNeverAboveNoiseFloor) {
  ApparatusLog log;
  log.source_path = "flat.csv";
  log.radius1_m = log.radius2_m = 0.7e-3;
  log.poisson = 0.12;
  for (int i = 0; i < 400; ++i) {
    log.time_s.push_back(0.5 * i);
    log.normal_disp_m.push_back(1e-8 * i);
    log.normal_force_N.push_back(i % 7 == 0 ? 0.02 : 0.0);
    log.tangential_disp_m.push_back(0);
    log.tangential_force_N.push_back(0);
  }
  log.phases = {{PhaseKind::approach, 0, 200, 0}, {PhaseKind::load, 200, 400, 0}};
  const auto r = fit::fit_normal_test(log);
  EXPECT_FALSE(r.summary.usable);
  EXPECT_NE(r.summary.message.find("noise floor"), std::string::npos) << r.summary.message;
}

TEST(FitNormal, MissingRadiusIsAnError) {
  ApparatusLog log;
  log.source_path = "noradius.csv";
  log.poisson = 0.12;
  log.radius1_m = 0.7e-3;
  try {
    fit::fit_normal_test(log);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("radius2_mm"), std::string::npos) << e.what();
  }
}
