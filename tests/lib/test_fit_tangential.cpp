// Tangential fits against the virtual apparatus (its own Masing-memory implementation)
// and the bench's truth.json; slip scaling with N; honest failure on a leg with no plateau.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <fstream>
#include <nlohmann/json.hpp>

#include "data_formats/log/log_reader.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/slip_scaling.hpp"
#include "lib/fit/tangential_fit.hpp"

using namespace graincal;

namespace {

void expect_accuracy(const fit::FitSummary& s, double mu, double delta_slip, const std::string& what) {
  ASSERT_TRUE(s.converged) << what << ": " << s.message;
  EXPECT_TRUE(s.usable) << what << ": " << s.message;
  EXPECT_NEAR(s.find("mu")->value, mu, 0.005) << what;
  EXPECT_NEAR(s.find("delta_slip_m")->value / delta_slip, 1.0, 0.10) << what;
}

}  // namespace

TEST(FitTangential, VirtualApparatusLegsRecoverMuAndSlip) {
  for (double N : {2.0, 5.0, 10.0}) {
    auto run = apparatus::simulate_apparatus(apparatus::lbs_tangential_test(N, 7));
    const auto r = fit::fit_tangential_test(run.log);
    ASSERT_FALSE(r.legs.empty()) << r.message;
    const double mu = run.truth["mu"], ds = run.truth["delta_slip_m"], kt0 = run.truth["kt0_N_per_m"];
    expect_accuracy(r.combined, mu, ds, "N=" + std::to_string(N) + " combined");
    for (const auto& leg : r.legs) expect_accuracy(leg.summary, mu, ds, "N=" + std::to_string(N) + " leg");
    const auto* k = r.combined.find("kt0_N_per_m");
    ASSERT_NE(k, nullptr);
    EXPECT_TRUE(k->derived);
    EXPECT_NEAR(k->value / kt0, 1.0, 0.10);
    // delta method: kt0 = 3μN/(2δ) ⇒ relative error about that of δ_slip (μ is much better known)
    const auto* ds_fit = r.combined.find("delta_slip_m");
    EXPECT_NEAR(k->std_error / k->value, ds_fit->std_error / ds_fit->value, 0.5 * ds_fit->std_error / ds_fit->value);
    if (N >= 10.0) {
      ASSERT_EQ(r.legs.size(), 2u);
      EXPECT_FALSE(r.legs[1].leg.virgin);
      EXPECT_EQ(r.legs[1].leg.direction, -1);
    }
  }
}

TEST(FitTangential, BenchLogsMatchTruth) {
  const std::string dir = std::string(GRAINCAL_SHARED_DIR) + "/data/bench/";
  std::ifstream in(dir + "truth.json");
  const auto truth = nlohmann::json::parse(in);
  std::vector<fit::ShearLeg> legs;
  for (const char* name : {"LBS-T02.csv", "LBS-T05.csv", "LBS-T10.csv"}) {
    const auto log = read_apparatus_log(dir + name);
    const auto r = fit::fit_tangential_test(log);
    expect_accuracy(r.combined, truth[name]["mu"], truth[name]["delta_slip_m"], name);
    for (const auto& leg : r.legs) expect_accuracy(leg.summary, truth[name]["mu"], truth[name]["delta_slip_m"], name);
    EXPECT_NEAR(r.combined.find("kt0_N_per_m")->value / double(truth[name]["kt0_N_per_m"]), 1.0, 0.10) << name;
    for (const auto& leg : fit::extract_shear_legs(log, {})) legs.push_back(leg);
  }
  // One grain pair at 2, 5, 10 N: the data support Mindlin's δ_slip ∝ N^{2/3}.
  const auto scaling = fit::fit_slip_scaling(legs);
  EXPECT_TRUE(scaling.message.empty()) << scaling.message;
  EXPECT_EQ(scaling.preferred, "mindlin_2/3") << "LR " << scaling.likelihood_ratio << " p " << scaling.p_value;
  const auto* beta = scaling.free.find("slip_exponent");
  EXPECT_NEAR(beta->value, 2.0 / 3.0, 3 * beta->std_error + 0.02);
}

TEST(FitTangential, SlipScalingDetectsAWrongExponent) {
  // Legs built from the law with δ_slip ∝ N (exponent 1) must reject 2/3.
  std::vector<fit::ShearLeg> legs;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.005);
  int group = 0;
  for (double N : {2.0, 5.0, 10.0}) {
    fit::ShearLeg leg;
    leg.normal_force_N = N;
    leg.index = group;
    const double ds = 1e-6 * N;
    for (int i = 0; i < 400; ++i) {
      fit::Sample s;
      s.x = 0.1e-6 * i;
      s.y = laws::mindlin_virgin_force(s.x, 0.3, N, ds) + noise(rng);
      s.sigma = 0.005;
      s.group = group;
      leg.samples.push_back(s);
    }
    legs.push_back(leg);
    ++group;
  }
  const auto scaling = fit::fit_slip_scaling(legs);
  EXPECT_EQ(scaling.preferred, "free_exponent");
  EXPECT_LT(scaling.p_value, 1e-3);
  EXPECT_NEAR(scaling.free.find("slip_exponent")->value, 1.0, 0.05);
}

TEST(FitTangential, LegWithoutPlateauIsNotReported) {
  auto c = apparatus::lbs_tangential_test(10.0, 3);
  c.tangential.legs_m = {3e-6};  // δ_slip ≈ 6 µm: the leg stops well before sliding
  auto run = apparatus::simulate_apparatus(c);
  const auto r = fit::fit_tangential_test(run.log);
  ASSERT_EQ(r.legs.size(), 1u);
  EXPECT_FALSE(r.legs[0].reached_plateau);
  EXPECT_FALSE(r.legs[0].summary.usable);
  EXPECT_NE(r.legs[0].summary.message.find("never reached a plateau"), std::string::npos) << r.legs[0].summary.message;
  EXPECT_FALSE(r.combined.usable);
  EXPECT_TRUE(r.combined.parameters.empty());
}

TEST(FitTangential, NoShearLegs) {
  auto run = apparatus::simulate_apparatus(apparatus::lbs_normal_test(1));
  const auto r = fit::fit_tangential_test(run.log);
  EXPECT_TRUE(r.legs.empty());
  EXPECT_NE(r.message.find("no shear legs"), std::string::npos);
}
