// Normal-test fits against an independent truth: the virtual apparatus (its own asperity
// layer model and sensor model, written separately) and the bench's truth.json.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "data_formats/log/log_reader.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/normal_fit.hpp"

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

}  // namespace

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
  const std::string dir = std::string(GRAINCAL_SHARED_DIR) + "/data/bench/";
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
