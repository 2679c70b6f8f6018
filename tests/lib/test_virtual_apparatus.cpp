// The virtual apparatus against closed forms written out here, independently of the
// kernels it calls: Hertz inverted for E, Mindlin's slip displacement and plateau,
// Masing's doubled branch, series compliance, drift, creep, quantisation, seeds, phases.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>

#include "data_formats/apparatus_config/apparatus_config_toml.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "tests/test_data.hpp"

using namespace graincal;
using namespace graincal::apparatus;

namespace {

// Independent closed forms (Johnson 1985): identical grains.
struct Closed {
  double E, nu, R1, R2;
  double E_star() const { return E / (2.0 * (1.0 - nu * nu)); }
  double G_star() const { return E / (2.0 * (1.0 + nu)) / (2.0 * (2.0 - nu)); }
  double R_star() const { return R1 * R2 / (R1 + R2); }
  double hertz(double d) const { return d > 0 ? 4.0 / 3.0 * E_star() * std::sqrt(R_star()) * std::pow(d, 1.5) : 0.0; }
  double a(double N) const { return std::cbrt(3.0 * N * R_star() / (4.0 * E_star())); }
  double delta_slip(double mu, double N, double factor) const { return factor * 3.0 * mu * N / (16.0 * G_star() * a(N)); }
};
Closed closed(const Config& c) { return {c.pair.E_Pa, c.pair.poisson, c.pair.radius1_m, c.pair.radius2_m}; }

Config noiseless(Config c) {
  c.noise = Noise{0.0, 0.0, 0.0, 0.0, 0.0};
  return c;
}

}  // namespace

TEST(VirtualApparatus, CleanHertzLogGivesBackEByDirectInversion) {
  const Config c = clean_hertz_test(3);
  const VirtualRun run = simulate_apparatus(c);
  const Closed k = closed(c);
  int checked = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    const double F = run.log.normal_force_N[i];
    if (run.true_phase[i] != PhaseKind::load || F < 1e-3) continue;
    const double delta = run.log.normal_disp_m[i] - c.normal.approach_m;
    const double E_star = 3.0 * F / (4.0 * std::sqrt(k.R_star()) * std::pow(delta, 1.5));
    const double E = E_star * 2.0 * (1.0 - c.pair.poisson * c.pair.poisson);
    EXPECT_NEAR(E / c.pair.E_Pa, 1.0, 1e-9) << "row " << i;
    ++checked;
  }
  EXPECT_GT(checked, 400);
  EXPECT_DOUBLE_EQ(run.truth.at("E_Pa").get<double>(), c.pair.E_Pa);
}

TEST(VirtualApparatus, AsperityLayerOffsetsHertzAndIsNotRecoveredOnUnloading) {
  const Config c = noiseless(lbs_normal_test(1));
  const VirtualRun run = simulate_apparatus(c);
  const Closed k = closed(c);
  const double x0 = c.normal.approach_m, d0 = c.grain.plastic_offset_m, Fc = c.grain.asperity_crush_force_N;
  double Fmax = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    const double x = run.log.normal_disp_m[i], F = run.log.normal_force_N[i];
    Fmax = std::max(Fmax, F);
    if (run.true_phase[i] == PhaseKind::unload && F > 0) {
      // Unloading follows Hertz from the offset contact: the layer stays crushed.
      EXPECT_NEAR(F, k.hertz(x - x0 - d0 * (1 - std::exp(-Fmax / Fc))), 1e-9 * Fmax) << "row " << i;
    }
    if (run.true_phase[i] == PhaseKind::load && F > 5.0) {  // layer crushed: Hertz(x − x0 − δ0)
      EXPECT_NEAR(F, k.hertz(x - x0 - d0), 1e-6 * F);
    }
    if (run.true_phase[i] == PhaseKind::load && F > 0 && F < 0.2) {  // the soft start: below Hertz
      EXPECT_LT(F, 0.9 * k.hertz(x - x0));
    }
  }
  EXPECT_GE(Fmax, c.normal.max_force_N);
  EXPECT_NEAR(run.truth.at("final_plastic_offset_m").get<double>(), d0, 1e-12 * d0);
}

TEST(VirtualApparatus, PresetTruthMatchesBenchTruthJson) {
  std::ifstream in(graincal::test::bench_log("truth.json"));
  ASSERT_TRUE(in) << "needs tests/data/bench/truth.json";
  const auto bench = nlohmann::json::parse(in);
  for (const auto& [file, N] : {std::pair{"LBS-T02.csv", 2.0}, {"LBS-T05.csv", 5.0}, {"LBS-T10.csv", 10.0}}) {
    const VirtualRun run = simulate_apparatus(lbs_tangential_test(N, 1));
    const auto& b = bench.at(file);
    EXPECT_NEAR(run.truth.at("delta_slip_m").get<double>() / b.at("delta_slip_m").get<double>(), 1.0, 1e-12) << file;
    EXPECT_NEAR(run.truth.at("kt0_N_per_m").get<double>() / b.at("kt0_N_per_m").get<double>(), 1.0, 1e-12) << file;
    EXPECT_EQ(run.truth.at("reversal").get<bool>(), b.at("reversal").get<bool>()) << file;
  }
}

TEST(VirtualApparatus, PresetNormalRunResemblesBenchLog) {
  std::ifstream in(graincal::test::bench_log("LBS-N01.csv"));
  ASSERT_TRUE(in);
  std::string line;
  std::size_t rows = 0;
  double peak_disp = 0, last_disp = 0;
  while (std::getline(in, line)) {
    if (line.empty() || !std::isdigit(static_cast<unsigned char>(line[0]))) continue;
    std::stringstream ss(line);
    std::string t, x;
    std::getline(ss, t, ',');
    std::getline(ss, x, ',');
    ++rows;
    last_disp = std::stod(x) * 1e-6;
    peak_disp = std::max(peak_disp, last_disp);
  }
  const VirtualRun run = simulate_apparatus(lbs_normal_test(1));
  EXPECT_NEAR(static_cast<double>(run.log.rows()) / rows, 1.0, 0.03);
  double sim_peak = 0;
  for (double x : run.log.normal_disp_m) sim_peak = std::max(sim_peak, x);
  EXPECT_NEAR(sim_peak, peak_disp, 0.1e-6);
  EXPECT_NEAR(run.log.normal_disp_m.back(), last_disp, 0.1e-6);
  EXPECT_DOUBLE_EQ(run.log.time_s[1] - run.log.time_s[0], 0.5);
}

TEST(VirtualApparatus, SlipDisplacementAndPlateauFollowMindlin) {
  const Config c = noiseless(lbs_tangential_test(5.0, 2));
  const VirtualRun run = simulate_apparatus(c);
  const Closed k = closed(c);
  const double N = 5.0, mu = c.grain.mu;
  const double ds = k.delta_slip(mu, N, c.grain.slip_factor);
  EXPECT_NEAR(run.truth.at("delta_slip_m").get<double>() / ds, 1.0, 1e-12);
  EXPECT_NEAR(run.truth.at("kt0_N_per_m").get<double>(), 3 * mu * N / (2 * ds), 1e-6);
  int plateau = 0, partial = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    const double s = run.log.tangential_disp_m[i], T = run.log.tangential_force_N[i];
    if (s >= ds) {
      EXPECT_NEAR(T, mu * N, 1e-12);
      ++plateau;
    } else {
      EXPECT_NEAR(T, mu * N * (1 - std::pow(1 - s / ds, 1.5)), 1e-12);
      EXPECT_LT(T, mu * N);
      ++partial;
    }
  }
  EXPECT_GT(plateau, 100);
  EXPECT_GT(partial, 20);
}

TEST(VirtualApparatus, MasingBranchAfterReversalReachesMinusMuNAfterTwiceSlip) {
  const Config c = noiseless(lbs_tangential_test(10.0, 2));
  const VirtualRun run = simulate_apparatus(c);
  const double N = 10.0, mu = c.grain.mu;
  const double ds = closed(c).delta_slip(mu, N, c.grain.slip_factor);
  const double s_r = c.tangential.legs_m[0];
  int on_branch = 0, beyond = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    if (run.true_direction[i] != -1) continue;
    const double back = s_r - run.log.tangential_disp_m[i], T = run.log.tangential_force_N[i];
    if (back < 2 * ds) {
      EXPECT_NEAR(T, mu * N * (1 - 2 * (1 - std::pow(1 - back / (2 * ds), 1.5))), 1e-12);
      ++on_branch;
    } else {
      EXPECT_NEAR(T, -mu * N, 1e-12);
      ++beyond;
    }
  }
  EXPECT_GT(on_branch, 100);
  EXPECT_GT(beyond, 100);
  EXPECT_EQ(run.truth.at("reversals").get<int>(), 1);
}

TEST(VirtualApparatus, MasingMemoryClosesSmallLoopAndReturnsToVirginCurve) {
  // +leg to 0.5 δs, back to −0.2 δs, then on to 2 δs: after passing 0.5 δs the curve is
  // the virgin one again (Masing's memory rule).
  Config c = noiseless(lbs_tangential_test(5.0, 2));
  const double ds = closed(c).delta_slip(c.grain.mu, 5.0, c.grain.slip_factor);
  c.tangential.legs_m = {0.5 * ds, -0.2 * ds, 2 * ds};
  c.tangential.shear_rate_m_per_s = ds / 200;  // fine steps
  const VirtualRun run = simulate_apparatus(c);
  const double muN = c.grain.mu * 5.0;
  int checked = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    const double s = run.log.tangential_disp_m[i], T = run.log.tangential_force_N[i];
    const bool last_leg = i > 0 && run.true_direction[i] == 1 && run.log.tangential_disp_m[i - 1] < s &&
                          s > 0.5 * ds + 1e-15 && run.signals.tangential_arm_m[i] > 0.5 * ds;
    if (last_leg) {
      EXPECT_NEAR(T, s >= ds ? muN : muN * (1 - std::pow(1 - s / ds, 1.5)), 1e-12);
      ++checked;
    }
  }
  EXPECT_GT(checked, 250);
}

TEST(VirtualApparatus, SeriesComplianceSeparatesMeasuredFromContactDisplacement) {
  Config c = noiseless(lbs_normal_test(1));
  c.grain.plastic_offset_m = 0;
  c.effects.normal_compliance_m_per_N = 2e-8;
  const VirtualRun run = simulate_apparatus(c);
  const Closed k = closed(c);
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    const double F = run.log.normal_force_N[i], x = run.log.normal_disp_m[i];
    EXPECT_NEAR(x - run.signals.normal_contact_disp_m[i], 2e-8 * F, 1e-15);
    EXPECT_NEAR(F, k.hertz(x - 2e-8 * F - c.normal.approach_m), 1e-9 * std::max(F, 1.0));
  }
}

TEST(VirtualApparatus, DriftShowsInHoldsAsDisplacementProportionalToTime) {
  Config c = noiseless(lbs_normal_test(1));
  c.normal.hold_top_s = 100;
  c.effects.normal_drift_m_per_s = 1e-9;
  const VirtualRun run = simulate_apparatus(c);
  std::size_t first = run.log.rows();
  int n = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    if (run.true_phase[i] != PhaseKind::hold) continue;
    if (first == run.log.rows()) first = i;
    EXPECT_DOUBLE_EQ(run.log.normal_force_N[i], c.normal.max_force_N);
    EXPECT_NEAR(run.log.normal_disp_m[i] - run.log.normal_disp_m[first],
                1e-9 * (run.log.time_s[i] - run.log.time_s[first]), 1e-16);
    ++n;
  }
  EXPECT_EQ(n, 200);
}

TEST(VirtualApparatus, LogarithmicCreepDuringHold) {
  Config c = noiseless(lbs_normal_test(1));
  c.normal.hold_top_s = 60;
  c.effects.creep_law = CreepLaw::logarithmic;
  c.effects.creep_amplitude_m = 0.05e-6;
  c.effects.creep_time_s = 5;
  const VirtualRun run = simulate_apparatus(c);
  std::size_t first = run.log.rows();
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    if (run.true_phase[i] != PhaseKind::hold) continue;
    if (first == run.log.rows()) first = i;
    const double t = run.log.time_s[i] - run.log.time_s[first];
    EXPECT_NEAR(run.log.normal_disp_m[i] - run.log.normal_disp_m[first], 0.05e-6 * std::log1p(t / 5), 1e-15);
  }
  EXPECT_NEAR(run.truth.at("creep_total_m").get<double>(), 0.05e-6 * std::log1p(59.5 / 5), 1e-15);
}

TEST(VirtualApparatus, SledFrictionFlipsWithShearDirection) {
  Config c = noiseless(lbs_tangential_test(10.0, 1));
  c.effects.sled_friction_N = 0.05;
  const VirtualRun run = simulate_apparatus(c);
  for (std::size_t i = 0; i < run.log.rows(); ++i)
    EXPECT_NEAR(run.log.tangential_force_N[i] - run.signals.tangential_force_N[i], 0.05 * run.true_direction[i], 1e-12);
  EXPECT_NEAR(run.log.tangential_force_N[700], 0.21 * 10 + 0.05, 1e-12);
  EXPECT_NEAR(run.log.tangential_force_N.back(), -0.21 * 10 - 0.05, 1e-12);
}

TEST(VirtualApparatus, ServoWobbleModulatesTheCoulombLimit) {
  Config c = noiseless(lbs_tangential_test(5.0, 1));
  c.effects.servo_wobble_amplitude_N = 0.2;
  c.effects.servo_wobble_frequency_Hz = 0.05;
  const VirtualRun run = simulate_apparatus(c);
  for (std::size_t i = 400; i < run.log.rows(); ++i) {
    const double N = 5.0 + 0.2 * std::sin(2 * std::numbers::pi * 0.05 * run.log.time_s[i]);
    EXPECT_NEAR(run.log.normal_force_N[i], N, 1e-12);
    EXPECT_NEAR(run.log.tangential_force_N[i], 0.21 * N, 1e-12);
  }
}

TEST(VirtualApparatus, SlipHardeningRaisesThePlateauWithSlipDistance) {
  Config c = noiseless(lbs_tangential_test(5.0, 1));
  c.effects.slip_hardening_per_m = 1000;  // +0.001 per µm of sliding
  const VirtualRun run = simulate_apparatus(c);
  const double ds = closed(c).delta_slip(0.21, 5.0, 5.0);
  const double mu_end = run.truth.at("final_mu").get<double>();
  EXPECT_NEAR(run.log.tangential_force_N.back(), mu_end * 5.0, 1e-12);
  // Sliding starts near δ_slip (a little later, as μ and δ_slip grow together) and lasts to 40 µm.
  EXPECT_NEAR(mu_end, 0.21 + 1000 * (40e-6 - ds), 1000 * 0.2e-6);
  EXPECT_GT(run.log.tangential_force_N.back(), run.log.tangential_force_N[400]);
}

TEST(VirtualApparatus, AsperityBreakAtForceDropsForceUnderDisplacementControl) {
  Config c = noiseless(lbs_normal_test(1));
  c.disturbances.step_m = 0.1e-6;
  c.disturbances.step_at_force_N = 5.0;
  const VirtualRun run = simulate_apparatus(c);
  const long row = run.truth.at("step_row").get<long>();
  ASSERT_GT(row, 0);
  EXPECT_LT(run.log.normal_force_N[row], run.log.normal_force_N[row - 1] - 0.15);
  EXPECT_NEAR(run.log.normal_force_N[row], closed(c).hertz(run.log.normal_disp_m[row] - 2.0e-6 - 0.55e-6), 1e-6);
  EXPECT_NEAR(run.truth.at("final_plastic_offset_m").get<double>(), 0.55e-6, 1e-12);
  // Separation on unloading at x0 + δ0 + step.
  for (std::size_t i = 1; i < run.log.rows(); ++i)
    if (run.true_phase[i] == PhaseKind::unload && run.log.normal_force_N[i] == 0 && run.log.normal_force_N[i - 1] > 0) {
      EXPECT_NEAR(run.log.normal_disp_m[i], 2.0e-6 + 0.55e-6, 0.006e-6);
      break;
    }
}

TEST(VirtualApparatus, RippleIsAddedToTheActiveArmsForce) {
  Config c = noiseless(lbs_normal_test(1));
  c.disturbances.ripple_amplitude_N = 0.03;
  c.disturbances.ripple_period_s = 20;
  const VirtualRun run = simulate_apparatus(c);
  for (std::size_t i = 0; i < run.log.rows(); ++i)
    EXPECT_NEAR(run.log.normal_force_N[i] - run.signals.normal_force_N[i],
                0.03 * std::sin(2 * std::numbers::pi * run.log.time_s[i] / 20), 1e-12);
}

TEST(VirtualApparatus, ReadingsAreMultiplesOfTheResolution) {
  for (const Config& c : {lbs_normal_test(4), lbs_tangential_test(10.0, 4)}) {
    const VirtualRun run = simulate_apparatus(c);
    auto multiple = [](double v, double res) { return std::abs(v / res - std::round(v / res)) < 1e-6; };
    for (std::size_t i = 0; i < run.log.rows(); ++i) {
      ASSERT_TRUE(multiple(run.log.normal_force_N[i], 0.02)) << i;
      ASSERT_TRUE(multiple(run.log.tangential_force_N[i], 0.02)) << i;
      ASSERT_TRUE(multiple(run.log.normal_disp_m[i], 0.01e-6)) << i;
      ASSERT_TRUE(multiple(run.log.tangential_disp_m[i], 0.01e-6)) << i;
    }
  }
}

TEST(VirtualApparatus, SameSeedSameRunDifferentSeedDifferentNoise) {
  const VirtualRun a = simulate_apparatus(lbs_tangential_test(2.0, 11));
  const VirtualRun b = simulate_apparatus(lbs_tangential_test(2.0, 11));
  const VirtualRun d = simulate_apparatus(lbs_tangential_test(2.0, 12));
  EXPECT_EQ(a.log.normal_force_N, b.log.normal_force_N);
  EXPECT_EQ(a.log.tangential_disp_m, b.log.tangential_disp_m);
  EXPECT_EQ(a.truth.dump(), b.truth.dump());
  EXPECT_NE(a.log.normal_force_N, d.log.normal_force_N);
  EXPECT_NE(a.log.tangential_disp_m, d.log.tangential_disp_m);
  EXPECT_EQ(a.log.rows(), d.log.rows());
}

TEST(VirtualApparatus, TruePhasesAreContiguousAndInProtocolOrder) {
  Config c = lbs_normal_test(1);
  c.normal.cycles = 2;
  c.normal.hold_top_s = 10;
  c.normal.hold_bottom_s = 5;
  const VirtualRun run = simulate_apparatus(c);
  const auto phases = phase_ranges(run.true_phase, run.true_direction);
  using P = PhaseKind;
  const std::vector<P> expected = {P::approach, P::load, P::hold, P::unload, P::hold, P::load, P::hold, P::unload};
  ASSERT_EQ(phases.size(), expected.size());
  for (std::size_t i = 0; i < phases.size(); ++i) {
    EXPECT_EQ(phases[i].kind, expected[i]) << i;
    EXPECT_EQ(phases[i].begin, i == 0 ? 0 : phases[i - 1].end);
  }
  EXPECT_EQ(phases.back().end, run.log.rows());
  EXPECT_EQ(phases[2].end - phases[2].begin, 20u);
  EXPECT_EQ(run.truth.at("phases").size(), expected.size());

  const VirtualRun t = simulate_apparatus(lbs_tangential_test(10.0, 1));
  const auto legs = phase_ranges(t.true_phase, t.true_direction);
  ASSERT_EQ(legs.size(), 2u);
  EXPECT_EQ(legs[0].direction, 1);
  EXPECT_EQ(legs[1].direction, -1);
  EXPECT_EQ(legs[1].end, t.log.rows());
}

TEST(VirtualApparatus, CombinedTestLoadsShearsAndUnloads) {
  Config c = noiseless(lbs_tangential_test(5.0, 1));
  c.test = TestKind::combined;
  const VirtualRun run = simulate_apparatus(c);
  const auto phases = phase_ranges(run.true_phase, run.true_direction);
  ASSERT_EQ(phases.size(), 4u);
  EXPECT_EQ(phases[0].kind, PhaseKind::approach);
  EXPECT_EQ(phases[1].kind, PhaseKind::load);
  EXPECT_EQ(phases[2].kind, PhaseKind::shear);
  EXPECT_EQ(phases[3].kind, PhaseKind::unload);
  EXPECT_NEAR(run.log.tangential_force_N[phases[2].end - 1], 0.21 * 5.0, 1e-12);
  EXPECT_EQ(run.log.normal_force_N.back(), 0.0);
  EXPECT_EQ(run.log.tangential_force_N.back(), 0.0);
}

TEST(VirtualApparatus, ValidationNamesTheKey) {
  Config c = lbs_normal_test(1);
  c.grain.mu = -0.2;
  try {
    simulate_apparatus(c);
    FAIL() << "negative mu accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key, "grain.mu");
  }
  c = lbs_tangential_test(2.0, 1);
  c.tangential.legs_m = {-5e-6};
  EXPECT_THROW(simulate_apparatus(c), ConfigError);
}

// ---- what real logs carry (issue 16): stepped loading, pop-ins, how a record is written ----

TEST(VirtualApparatusRealLogs, SteppedLoadingHoldsAtEachStepForce) {
  Config c = lbs_normal_test(5);
  c.normal.step_forces_N = {2.5, 5.0, 7.5};
  c.normal.step_hold_s = 20.0;  // 40 rows at 2 Hz
  const VirtualRun run = simulate_apparatus(c);
  const auto phases = phase_ranges(run.true_phase, run.true_direction);
  std::vector<PhaseKind> kinds;
  for (const Phase& p : phases) kinds.push_back(p.kind);
  using K = PhaseKind;
  const std::vector<PhaseKind> expected = {K::approach, K::load, K::hold, K::load, K::hold,
                                           K::load,     K::hold, K::load, K::unload};
  ASSERT_EQ(kinds, expected);
  for (int k = 0; k < 3; ++k) {
    const Phase& hold = phases[2 + 2 * k];
    EXPECT_EQ(hold.end - hold.begin, 40u);
    // force control: the true force is the step's setpoint within the servo's error (5 sigma)
    for (std::size_t i = hold.begin; i < hold.end; ++i)
      EXPECT_NEAR(run.signals.normal_force_N[i], c.normal.step_forces_N[k], 5 * c.noise.held_force_sigma_N);
  }
}

TEST(VirtualApparatusRealLogs, PopInIsADisplacementStepAtConstantLoad) {
  Config c = lbs_normal_test(6);
  c.noise = Noise{0, 0, 0, 0, 0};  // the step itself, unblurred
  c.disturbances.popin_m = 0.1e-6;
  c.disturbances.popin_at_force_N = {3.0, 6.0};
  const VirtualRun run = simulate_apparatus(c);
  const auto rows = run.truth["popin_rows"].get<std::vector<long>>();
  ASSERT_EQ(rows.size(), 2u);
  const double step = c.normal.rate_m_per_s / c.sample_rate_Hz;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const auto r = static_cast<std::size_t>(rows[k]);
    EXPECT_EQ(run.true_phase[r], PhaseKind::load);
    EXPECT_GE(run.signals.normal_force_N[r], c.disturbances.popin_at_force_N[k]);
    // the arm jumps by the pop-in plus one ordinary step; the force does not follow it
    EXPECT_NEAR(run.log.normal_disp_m[r] - run.log.normal_disp_m[r - 1], c.disturbances.popin_m + step, 1e-12);
    const double before = run.signals.normal_force_N[r - 1] - run.signals.normal_force_N[r - 2];
    EXPECT_LT(run.signals.normal_force_N[r] - run.signals.normal_force_N[r - 1], 1.5 * before);
  }
  // the contact carries the pop-ins as permanent offset: the contact point moves by 2 x 0.1 um
  Config none = c;
  none.disturbances.popin_m = 0;
  none.disturbances.popin_at_force_N = {};
  EXPECT_NEAR(run.truth["final_plastic_offset_m"].get<double>() -
                  simulate_apparatus(none).truth["final_plastic_offset_m"].get<double>(),
              2 * c.disturbances.popin_m, 1e-12);
}

TEST(VirtualApparatusRealLogs, RecordingOptionsRewriteTheLogNotTheContact) {
  const Config plain = lbs_normal_test(7);
  const VirtualRun base = simulate_apparatus(plain);
  Config c = plain;
  c.recording.start_at_force_N = 1.0;
  c.recording.normal_disp_sign = -1.0;
  c.recording.time_restarts_each_phase = true;
  const VirtualRun run = simulate_apparatus(c);
  // the rows before the first at 1 N are not written; the rest are the plain run's rows
  std::size_t first = 0;
  while (base.signals.normal_force_N[first] < 1.0) ++first;
  ASSERT_EQ(run.log.rows(), base.log.rows() - first);
  EXPECT_EQ(run.truth["rows_not_recorded"].get<std::size_t>(), first);
  EXPECT_EQ(run.true_phase.front(), PhaseKind::load);
  for (std::size_t i = 0; i < run.log.rows(); i += 97) {
    EXPECT_EQ(run.log.normal_disp_m[i], -base.log.normal_disp_m[i + first]);
    EXPECT_EQ(run.log.normal_force_N[i], base.log.normal_force_N[i + first]);
    EXPECT_EQ(run.true_phase[i], base.true_phase[i + first]);
  }
  // time restarts at 0 on the first row of each phase and runs at the sample rate inside it
  for (const Phase& p : phase_ranges(run.true_phase, run.true_direction)) {
    EXPECT_EQ(run.log.time_s[p.begin], 0.0);
    EXPECT_NEAR(run.log.time_s[p.end - 1], static_cast<double>(p.end - 1 - p.begin) / c.sample_rate_Hz, 1e-9);
  }
}

TEST(VirtualApparatusRealLogs, IndentationColumnIsZeroBeforeContactAndFromTheContactPointAfter) {
  Config c = lbs_normal_test(8);
  c.recording.disp_zero_before_contact = true;
  const VirtualRun run = simulate_apparatus(c);
  const VirtualRun base = simulate_apparatus(lbs_normal_test(8));
  std::size_t touch = 0;
  while (!(run.signals.normal_force_N[touch] > 0)) ++touch;
  for (std::size_t i = 0; i < touch; ++i) ASSERT_EQ(run.log.normal_disp_m[i], 0.0) << i;
  for (std::size_t i = touch; i < run.log.rows(); i += 101)
    EXPECT_NEAR(run.log.normal_disp_m[i], base.log.normal_disp_m[i] - c.normal.approach_m,
                c.noise.disp_resolution_m * 0.51);
}

TEST(VirtualApparatusRealLogs, NewOptionsAreValidated) {
  Config c = lbs_normal_test(1);
  c.normal.step_forces_N = {5.0, 3.0};
  c.normal.step_hold_s = 10;
  EXPECT_THROW(simulate_apparatus(c), ConfigError);
  c = lbs_normal_test(1);
  c.normal.step_forces_N = {5.0};  // no hold time
  EXPECT_THROW(simulate_apparatus(c), ConfigError);
  c = lbs_normal_test(1);
  c.disturbances.popin_m = 1e-7;  // no force
  EXPECT_THROW(simulate_apparatus(c), ConfigError);
  c = lbs_normal_test(1);
  c.recording.normal_disp_sign = 0.5;
  EXPECT_THROW(simulate_apparatus(c), ConfigError);
  c = lbs_normal_test(1);
  c.recording.start_at_force_N = 20.0;  // above max_force_N
  EXPECT_THROW(simulate_apparatus(c), ConfigError);
}

TEST(VirtualApparatusRealLogs, NewOptionsReadFromToml) {
  const auto runs = parse_apparatus_config(
      "[normal]\nstep_forces_N = [2.0, 4.0]\nstep_hold_s = 15.0\n"
      "[disturbances]\npopin_m = 1e-7\npopin_at_force_N = [3.0]\n"
      "[recording]\nstart_at_force_N = 0.5\nnormal_disp_sign = -1\ntime_restarts_each_phase = true\n"
      "disp_zero_before_contact = true\n",
      "inline.toml");
  ASSERT_EQ(runs.size(), 1u);
  const Config& c = runs[0].config;
  EXPECT_EQ(c.normal.step_forces_N, (std::vector<double>{2.0, 4.0}));
  EXPECT_EQ(c.normal.step_hold_s, 15.0);
  EXPECT_EQ(c.disturbances.popin_m, 1e-7);
  EXPECT_EQ(c.disturbances.popin_at_force_N, (std::vector<double>{3.0}));
  ASSERT_TRUE(c.recording.start_at_force_N.has_value());
  EXPECT_EQ(*c.recording.start_at_force_N, 0.5);
  EXPECT_EQ(c.recording.normal_disp_sign, -1.0);
  EXPECT_TRUE(c.recording.time_restarts_each_phase);
  EXPECT_TRUE(c.recording.disp_zero_before_contact);
  EXPECT_THROW(parse_apparatus_config("[recording]\ntime_restarts_each_phase = 1\n", "bad.toml"), ConfigReadError);
}
