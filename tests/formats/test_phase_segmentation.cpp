// Phase segmentation from arm motion, against logs whose phases are known: synthetic
// runs written here with bench-like noise and quantisation, the six bench logs (their
// protocol: approach, load, unload; shear legs, one reversal in LBS-T10) and the
// virtual apparatus' per-row true phases.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "data_formats/log/log_reader.hpp"
#include "data_formats/log/phase_segmentation.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "tests/formats/log_test_files.hpp"

using namespace graincal;

namespace {

// A synthetic run built step by step from a protocol, with its per-row truth.
class SyntheticRun {
 public:
  explicit SyntheticRun(std::uint64_t seed) : rng_(seed) {}

  // The normal arm moves `rows` samples at `step_m` per sample; force follows Hertz
  // beyond the contact point (10 N at 5 um of overlap).
  void normal_move(PhaseKind kind, int rows, double step_m) {
    for (int i = 0; i < rows; ++i) {
      arm_n_ += step_m;
      push(kind, 0);
    }
  }
  // Force-controlled hold: the arm is still (the force keeps its value).
  void hold(int rows) {
    for (int i = 0; i < rows; ++i) push(PhaseKind::hold, 0);
  }
  void shear(int rows, double step_m, int direction) {
    for (int i = 0; i < rows; ++i) {
      arm_t_ += step_m;
      push(PhaseKind::shear, direction);
    }
  }
  void set_normal_arm(double m) { arm_n_ = m; }

  ApparatusLog log;
  std::vector<PhaseKind> truth;
  std::vector<int> truth_direction;

 private:
  void push(PhaseKind kind, int direction) {
    std::normal_distribution<double> force_noise(0.0, 0.004), disp_noise(0.0, 3.5e-9);
    const double overlap = std::max(0.0, arm_n_ - 2e-6);  // contact after 2 um of approach
    const double fn = 10.0 * std::pow(overlap / 5e-6, 1.5);
    const double ft = 0.21 * fn * std::tanh((arm_t_ - t_turn_) / 4e-6);
    auto q = [](double x, double r) { return std::round(x / r) * r; };
    log.time_s.push_back(0.5 * static_cast<double>(truth.size()));
    log.normal_disp_m.push_back(q(arm_n_ + disp_noise(rng_), 0.01e-6));
    log.normal_force_N.push_back(q(fn + force_noise(rng_), 0.02));
    log.tangential_disp_m.push_back(q(arm_t_ + disp_noise(rng_), 0.01e-6));
    log.tangential_force_N.push_back(q(ft + force_noise(rng_), 0.02));
    truth.push_back(kind);
    truth_direction.push_back(direction);
  }
  std::mt19937_64 rng_;
  double arm_n_ = 0.0, arm_t_ = 0.0, t_turn_ = 0.0;
};

struct Agreement {
  double fraction_right;
  bool every_phase_found;
};

Agreement compare(const std::vector<Phase>& phases, const std::vector<PhaseKind>& truth,
                  const std::vector<int>& truth_direction) {
  std::vector<PhaseKind> kind(truth.size(), PhaseKind::unclassified);
  std::vector<int> direction(truth.size(), 0);
  for (const Phase& p : phases)
    for (std::size_t i = p.begin; i < p.end && i < truth.size(); ++i) {
      kind[i] = p.kind;
      direction[i] = p.direction;
    }
  std::size_t right = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) right += kind[i] == truth[i] && direction[i] == truth_direction[i];
  // Every true run (kind, direction) overlaps a found phase of that kind and direction by half its rows.
  bool every = true;
  for (std::size_t i = 0; i < truth.size();) {
    std::size_t j = i;
    while (j < truth.size() && truth[j] == truth[i] && truth_direction[j] == truth_direction[i]) ++j;
    std::size_t hit = 0;
    for (std::size_t k = i; k < j; ++k) hit += kind[k] == truth[i] && direction[k] == truth_direction[i];
    every &= 2 * hit >= j - i;
    i = j;
  }
  return {static_cast<double>(right) / static_cast<double>(truth.size()), every};
}

std::vector<PhaseKind> kinds(const std::vector<Phase>& phases) {
  std::vector<PhaseKind> out;
  for (const Phase& p : phases) out.push_back(p.kind);
  return out;
}

}  // namespace

TEST(PhaseSegmentationSynthetic, ApproachLoadHoldUnloadCyclesAndRetraction) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    SyntheticRun run(seed);
    const double step = 0.005e-6;  // 0.01 um/s at 2 Hz: half the sensor resolution per row
    run.normal_move(PhaseKind::approach, 400, step);
    run.normal_move(PhaseKind::load, 800, step);
    run.hold(60);
    run.normal_move(PhaseKind::unload, 500, -step);
    run.hold(40);  // hold at the bottom of the cycle, still in contact
    run.normal_move(PhaseKind::load, 500, step);
    run.normal_move(PhaseKind::unload, 1400, -step);  // past separation: still unloading
    const auto phases = segment_phases(run.log);
    const Agreement a = compare(phases, run.truth, run.truth_direction);
    EXPECT_GE(a.fraction_right, 0.95) << "seed " << seed;
    EXPECT_TRUE(a.every_phase_found) << "seed " << seed;
    const std::vector<PhaseKind> expected = {PhaseKind::approach, PhaseKind::load, PhaseKind::hold, PhaseKind::unload,
                                             PhaseKind::hold,     PhaseKind::load, PhaseKind::unload};
    EXPECT_EQ(kinds(phases), expected) << "seed " << seed;
  }
}

TEST(PhaseSegmentationSynthetic, ShearLegsAndReversalsAtConstantNormalForce) {
  SyntheticRun run(7);
  run.set_normal_arm(6.0e-6);  // in contact, about 6 N
  run.hold(40);
  run.shear(400, 0.05e-6, 1);
  run.shear(800, -0.05e-6, -1);
  run.shear(400, 0.05e-6, 1);
  const auto phases = segment_phases(run.log);
  const Agreement a = compare(phases, run.truth, run.truth_direction);
  EXPECT_GE(a.fraction_right, 0.95);
  EXPECT_TRUE(a.every_phase_found);
  ASSERT_EQ(phases.size(), 4u);
  EXPECT_EQ(phases[0].kind, PhaseKind::hold);
  EXPECT_EQ(phases[1].direction, 1);
  EXPECT_EQ(phases[2].direction, -1);
  EXPECT_EQ(phases[3].direction, 1);
  EXPECT_NEAR(static_cast<double>(phases[2].begin), 440.0, 5.0);  // the reversal row
}

TEST(PhaseSegmentationSynthetic, FirstLegNegativeIsStillForward) {
  SyntheticRun run(9);
  run.set_normal_arm(6.0e-6);
  run.shear(300, -0.05e-6, 1);
  run.shear(300, 0.05e-6, -1);
  const auto phases = segment_phases(run.log);
  ASSERT_EQ(phases.size(), 2u);
  EXPECT_EQ(phases[0].direction, 1);
  EXPECT_EQ(phases[1].direction, -1);
}

TEST(PhaseSegmentationBench, NormalTestsAreApproachLoadUnload) {
  for (const char* name : {"LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv"}) {
    const ApparatusLog log = read_apparatus_log(test::bench_dir() / name);
    const std::vector<PhaseKind> expected = {PhaseKind::approach, PhaseKind::load, PhaseKind::unload};
    ASSERT_EQ(kinds(log.phases), expected) << name;
    // Independent marks: the first sample clearly above the baseline, and the peak force.
    std::size_t touch = 0, peak = 0;
    while (touch < log.rows() && log.normal_force_N[touch] < 0.1) ++touch;
    for (std::size_t i = 0; i < log.rows(); ++i)
      if (log.normal_force_N[i] > log.normal_force_N[peak]) peak = i;
    EXPECT_LE(log.phases[0].end, touch) << name;
    EXPECT_GE(log.phases[0].end + 60, touch) << name;  // the asperity layer gives way gently
    EXPECT_NEAR(static_cast<double>(log.phases[1].end), static_cast<double>(peak), 8.0) << name;
    EXPECT_EQ(log.phases[2].end, log.rows()) << name;
  }
}

TEST(PhaseSegmentationBench, TangentialTestsAreShearLegsWithT10Reversal) {
  for (const char* name : {"LBS-T02.csv", "LBS-T05.csv"}) {
    const ApparatusLog log = read_apparatus_log(test::bench_dir() / name);
    ASSERT_EQ(log.phases.size(), 1u) << name;
    EXPECT_EQ(log.phases[0].kind, PhaseKind::shear);
    EXPECT_EQ(log.phases[0].direction, 1);
  }
  const ApparatusLog t10 = read_apparatus_log(test::bench_dir() / "LBS-T10.csv");
  ASSERT_EQ(t10.phases.size(), 2u);  // truth.json: "reversal": true
  EXPECT_EQ(t10.phases[0].kind, PhaseKind::shear);
  EXPECT_EQ(t10.phases[0].direction, 1);
  EXPECT_EQ(t10.phases[1].kind, PhaseKind::shear);
  EXPECT_EQ(t10.phases[1].direction, -1);
  std::size_t turn = 0;
  for (std::size_t i = 0; i < t10.rows(); ++i)
    if (t10.tangential_disp_m[i] > t10.tangential_disp_m[turn]) turn = i;
  EXPECT_NEAR(static_cast<double>(t10.phases[1].begin), static_cast<double>(turn), 8.0);
}

TEST(PhaseSegmentationVirtualApparatus, AgreesWithPerRowTruth) {
  using namespace graincal::apparatus;
  std::vector<Config> configs = {lbs_normal_test(1), lbs_tangential_test(2.0, 2), lbs_tangential_test(10.0, 3)};
  Config cycles = lbs_normal_test(4);
  cycles.normal.cycles = 2;
  cycles.normal.hold_top_s = 60.0;
  cycles.normal.hold_bottom_s = 40.0;
  configs.push_back(cycles);
  for (std::size_t k = 0; k < configs.size(); ++k) {
    const VirtualRun run = simulate_apparatus(configs[k]);
    ASSERT_EQ(run.true_phase.size(), run.log.rows());
    const auto phases = segment_phases(run.log);
    const Agreement a = compare(phases, run.true_phase, run.true_direction);
    EXPECT_GE(a.fraction_right, 0.95) << "config " << k;
    EXPECT_TRUE(a.every_phase_found) << "config " << k;
  }
}
