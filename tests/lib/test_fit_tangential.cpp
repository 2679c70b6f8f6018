// Tangential fits against logs built here from Mindlin–Deresiewicz's closed form (written
// out in this file, not lib/laws, so a kernel error cannot cancel between generator and
// fitter), the virtual apparatus (its own Masing-memory implementation) and the bench's
// truth.json; slip scaling with N; honest failure on a leg with no plateau.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <fstream>
#include <nlohmann/json.hpp>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/slip_scaling.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "tests/lib/interval_coverage.hpp"
#include "tests/test_data.hpp"

using namespace graincal;

namespace {

void expect_accuracy(const fit::FitSummary& s, double mu, double delta_slip, const std::string& what) {
  ASSERT_TRUE(s.converged) << what << ": " << s.message;
  EXPECT_TRUE(s.usable) << what << ": " << s.message;
  EXPECT_NEAR(s.find("mu")->value, mu, 0.005) << what;
  EXPECT_NEAR(s.find("delta_slip_m")->value / delta_slip, 1.0, 0.10) << what;
}

// ---- An independent closed form (Mindlin & Deresiewicz 1953; Johnson, K.L. (1985) Contact
// Mechanics, §7.2–7.3): two spheres of one material pressed together by a constant N,
//   E* = E/(2(1 − ν²)), G = E/(2(1 + ν)), G* = G/(2(2 − ν)), 1/R* = 1/R1 + 1/R2,
//   a = (3 N R* / (4 E*))^{1/3}                        (Hertz, Johnson eq. 4.22)
//   δ_slip = 3 μ N / (16 G* a)                          (full sliding displacement)
//   virgin loading   T(δ) = μN [1 − (1 − δ/δ_slip)^{3/2}],  μN beyond δ_slip
//   unloading from (δ_r, T_r) (Masing: the virgin curve doubled in both axes)
//                    T(δ) = T_r − 2μN [1 − (1 − (δ_r − δ)/(2δ_slip))^{3/2}],  −μN beyond
//   initial stiffness dT/dδ at 0 = 3μN/(2δ_slip) = 8 G* a (Mindlin's no-slip stiffness).
struct MindlinTruth {
  double E = 62e9, nu = 0.12, R1 = 0.72e-3, R2 = 0.81e-3;
  double mu = 0.21, N = 5.0;
  double slip_factor = 1.0;  // real grains slip later (δ_slip × 5, lib/apparatus presets)
  double rate = 0.01e-6, dt = 0.5;
  double sigma_F = 0.004, sigma_d = 3.5e-9;
  double E_star() const { return E / (2.0 * (1.0 - nu * nu)); }
  double G_star() const { return E / (2.0 * (1.0 + nu)) / (2.0 * (2.0 - nu)); }
  double R_star() const { return 1.0 / (1.0 / R1 + 1.0 / R2); }
  double a() const { return std::cbrt(3.0 * N * R_star() / (4.0 * E_star())); }
  double delta_slip() const { return slip_factor * 3.0 * mu * N / (16.0 * G_star() * a()); }
  double kt0() const { return 8.0 * G_star() * a() / slip_factor; }
  double virgin(double d) const {  // d ≥ 0
    return d >= delta_slip() ? mu * N : mu * N * (1.0 - std::pow(1.0 - d / delta_slip(), 1.5));
  }
};

// `idle` rows at rest (a hold before the shear; 0: the sled moves from the first row, as on
// the bench), a virgin leg to `forward` and, when `back` is set, a reversed leg back to 0. The normal arm holds N; its reading scatters with the load cell's noise (the
// fitter takes σ_T from it). Readings = truth + seeded Gaussian noise, no quantisation.
ApparatusLog closed_form_tangential_log(const MindlinTruth& m, int idle, double forward, bool back, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  ApparatusLog log;
  log.source_path = "closed-form-mindlin-" + std::to_string(seed) + ".csv";
  log.test = TestKind::tangential;
  log.radius1_m = m.R1, log.radius2_m = m.R2, log.poisson = m.nu;
  log.normal_force_setpoint_N = m.N;
  log.metadata["force_resolution_N"] = "0.0001";
  log.metadata["disp_resolution_um"] = "0.0001";
  std::size_t i = 0;
  auto row = [&](double s, double T) {
    log.time_s.push_back(double(i++) * m.dt);
    log.normal_disp_m.push_back(10e-6 + m.sigma_d * g(rng));
    log.normal_force_N.push_back(m.N + m.sigma_F * g(rng));
    log.tangential_disp_m.push_back(s + m.sigma_d * g(rng));
    log.tangential_force_N.push_back(T + m.sigma_F * g(rng));
  };
  for (int k = 0; k < idle; ++k) row(0.0, 0.0);
  const std::size_t leg1 = i;
  const double step = m.rate * m.dt;
  double s = 0;
  for (std::size_t k = 1; (s = double(k) * step) <= forward + 1e-15; ++k) row(s, m.virgin(s));
  const std::size_t leg2 = i;
  const double s_r = s - step, T_r = m.virgin(s_r);
  if (back)
    for (std::size_t k = 1; (s = s_r - double(k) * step) >= -1e-15; ++k)
      row(s, std::max(-m.mu * m.N, T_r - 2.0 * m.virgin(0.5 * (s_r - s))));
  log.phases = {{PhaseKind::shear, leg1, leg2, 1}};
  if (idle > 0) log.phases.insert(log.phases.begin(), Phase{PhaseKind::hold, 0, leg1, 0});
  if (back) log.phases.push_back({PhaseKind::shear, leg2, i, -1});
  log.phases_from_column = true;
  return log;
}

using test::Coverage;
using test::expect_honest;

}  // namespace

// The generator against Mindlin's stiffness written differently: the secant over the first
// 1 % of δ_slip is 8 G* a (to 1 %), and the plateau is μN.
TEST(FitTangential, ClosedFormGeneratorHasMindlinsNoSlipStiffness) {
  MindlinTruth m;
  const double d = 0.01 * m.delta_slip();
  EXPECT_NEAR(m.virgin(d) / d / (8.0 * m.G_star() * m.a()), 1.0, 0.01);
  EXPECT_DOUBLE_EQ(m.virgin(2 * m.delta_slip()), m.mu * m.N);
  EXPECT_NEAR(m.kt0(), 3.0 * m.mu * m.N / (2.0 * m.delta_slip()), 1e-9 * m.kt0());
}

namespace {
struct Family {
  double N, slip_factor;
  int idle;  // rows at rest before the first leg
  double forward;
  bool back;  // a reversed leg back to 0 (Masing)
};

// 20 seeds of one family; each of the log's (combined) μ, δ_slip and k_t0 intervals against
// the closed form, and with a reversal the reversed leg's own fit too.
void expect_family_honest(const Family& f) {
  MindlinTruth m;
  m.N = f.N;
  m.slip_factor = f.slip_factor;
  if (f.slip_factor > 1) m.rate = 0.05e-6;  // 25 nm steps: δ_slip ≈ 6 µm at 10 N
  Coverage mu, ds, kt, mu_rev, ds_rev;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const auto r = fit::fit_tangential_test(closed_form_tangential_log(m, f.idle, f.forward, f.back, seed));
    ASSERT_EQ(r.legs.size(), f.back ? 2u : 1u) << r.message;
    EXPECT_TRUE(r.combined.usable) << "seed " << seed << ": " << r.combined.message;
    EXPECT_NEAR(r.normal_force_N, m.N, 0.01) << "seed " << seed;
    if (r.combined.usable) {
      mu.add(r.combined, "mu", m.mu);
      ds.add(r.combined, "delta_slip_m", m.delta_slip());
      kt.add(r.combined, "kt0_N_per_m", m.kt0());  // 8 G* a / slip_factor: from E, ν, R, N alone
    }
    if (f.back && r.legs[1].summary.usable) {
      mu_rev.add(r.legs[1].summary, "mu", m.mu);
      ds_rev.add(r.legs[1].summary, "delta_slip_m", m.delta_slip());
    }
  }
  const std::string at = " at N = " + std::to_string(int(f.N)) + " N" + (f.idle ? ", after a hold at rest" : "") +
                         (f.back ? ", with a reversal" : "");
  expect_honest(mu, "closed-form Mindlin, mu" + at);
  expect_honest(ds, "closed-form Mindlin, delta_slip_m" + at);
  expect_honest(kt, "closed-form Mindlin, kt0_N_per_m" + at);
  if (f.back) {
    expect_honest(mu_rev, "closed-form Mindlin, reversed (Masing) leg alone, mu" + at);
    expect_honest(ds_rev, "closed-form Mindlin, reversed (Masing) leg alone, delta_slip_m" + at);
  }
}
}  // namespace

// The sled moving from the first row (as on the bench): smooth Mindlin at 2 and 5 N
// (δ_slip ≈ 0.4 and 0.75 µm, 5 nm steps) and real-grain slip (× 5, δ_slip ≈ 6 µm) at 10 N.
TEST(FitTangential, ClosedFormVirginLegsIntervalsHoldTheTruth) {
  for (const Family& f : {Family{2.0, 1.0, 0, 3e-6, false}, Family{5.0, 1.0, 0, 4e-6, false},
                          Family{10.0, 5.0, 0, 14e-6, false}})
    expect_family_honest(f);
}

// A hold at rest before the shear (TangentialProtocol::hold_before_shear_s): the leg's origin
// force is the mean of the 10 idle rows before it, itself a noisy reading (σ_T/√10).
TEST(FitTangential, ClosedFormLegAfterAHoldAtRestIntervalsHoldTheTruth) {
  expect_family_honest(Family{5.0, 1.0, 20, 4e-6, false});
}

// 10 N, δ_slip ≈ 6 µm, +14 µm and back to 0: the reversed leg starts at the reversal point,
// read from the data (one displacement reading, the mean of 5 force readings).
TEST(FitTangential, ClosedFormReversalIntervalsHoldTheTruth) {
  expect_family_honest(Family{10.0, 5.0, 0, 14e-6, true});
}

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
  const std::string dir = graincal::test::bench_data_dir().string() + "/";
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
