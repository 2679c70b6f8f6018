// Phase segmentation on families of virtual-apparatus logs with what real logs carry and
// the bench's do not: a slow force ripple, force-held holds with creep, a record that
// starts in contact, an indentation column that is zero before contact, stepped loading
// with short holds, pop-ins, a displacement column whose sign runs the other way and a
// clock that restarts in each phase. The truth is the simulator's own per-row phase (and
// its pop-in rows); every family has 50 seeds with its sizes drawn per seed, and the
// number of logs whose phases disagree with the truth is counted and asserted.
//
// A boundary agrees when it lies within two sample intervals of the true one, widened by
// how well the force can place a corner there: the reading's scatter (sensor noise, the
// servo's own error in a force-held phase, resolution, ripple) over the change of the
// true force's rate at the boundary, in rows. The approach→load boundary is judged
// against what the force can show: from the true touch to the row where the true
// contact force first clears twice the out-of-contact band (noise, resolution, ripple),
// since a contact softer than the band is invisible.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include <fstream>

#include "data_formats/log/log_reader.hpp"
#include "data_formats/log/phase_segmentation.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "tests/test_data.hpp"

using namespace graincal;
using namespace graincal::apparatus;

namespace {

constexpr int kSeeds = 50;
constexpr std::size_t kBoundaryRows = 2;  // two sample intervals

double uniform(std::mt19937_64& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

bool has_warning(const SegmentationReport& r, const std::string& words) {
  return std::any_of(r.warnings.begin(), r.warnings.end(),
                     [&](const std::string& w) { return w.find(words) != std::string::npos; });
}

// The row where the true contact force first reaches `force_N` at or after `from`.
std::size_t first_row_at_force(const VirtualRun& run, std::size_t from, double force_N) {
  std::size_t i = from;
  while (i < run.signals.normal_force_N.size() && run.signals.normal_force_N[i] < force_N) ++i;
  return i;
}

// How many rows the force's scatter blurs a corner at row t: the scatter of a reading over
// the change of the true force's rate (per row) across t, rounded up.
std::size_t corner_rows(const VirtualRun& run, const Config& c, std::size_t t) {
  const auto& f = run.signals.normal_force_N;
  const std::size_t span = 8;
  if (t < span + 1 || t + span >= f.size()) return 0;
  const double before = (f[t - 1] - f[t - 1 - span]) / span, after = (f[t + span] - f[t]) / span;
  const double r = c.noise.force_resolution_N, a = c.disturbances.ripple_amplitude_N;
  const double scatter = std::sqrt(c.noise.force_sigma_N * c.noise.force_sigma_N +
                                   c.noise.held_force_sigma_N * c.noise.held_force_sigma_N + r * r / 12.0 + a * a / 2.0);
  const double change = std::abs(after - before);
  return change > 0 ? static_cast<std::size_t>(std::ceil(scatter / change)) : 0;
}

// Why the found phases disagree with the truth ("" when they agree).
std::string disagreement(const VirtualRun& run, const Config& c, const SegmentationReport& report) {
  const std::vector<Phase> truth = phase_ranges(run.true_phase, run.true_direction);
  const std::vector<Phase>& found = report.phases;
  auto describe = [](const std::vector<Phase>& phases) {
    std::string s;
    for (const Phase& p : phases) s += std::string(to_string(p.kind)) + "[" + std::to_string(p.begin) + "," + std::to_string(p.end) + ") ";
    return s;
  };
  if (found.size() != truth.size()) return "phases " + describe(found) + "vs truth " + describe(truth);
  const double band = 2.0 * (c.disturbances.ripple_amplitude_N + 3.0 * c.noise.force_sigma_N + 1.5 * c.noise.force_resolution_N);
  for (std::size_t k = 0; k < truth.size(); ++k) {
    if (found[k].kind != truth[k].kind || found[k].direction != truth[k].direction)
      return "phases " + describe(found) + "vs truth " + describe(truth);
    if (k == 0) continue;
    const std::size_t t = truth[k].begin, f = found[k].begin;
    const std::size_t tol = kBoundaryRows + corner_rows(run, c, t);
    std::size_t lo = t > tol ? t - tol : 0, hi = t + tol;
    if (truth[k - 1].kind == PhaseKind::approach) {
      lo = t > kBoundaryRows ? t - kBoundaryRows : 0;
      hi = first_row_at_force(run, t, band) + kBoundaryRows;
    }
    if (f < lo || f > hi)
      return std::string(to_string(truth[k].kind)) + " begins at row " + std::to_string(f) + ", truth " +
             std::to_string(t) + " (allowed " + std::to_string(lo) + "-" + std::to_string(hi) + "); found " +
             describe(found);
  }
  return "";
}

struct Family {
  int logs = 0, wrong = 0;
  std::string failures;
  void count(const std::string& why, std::uint64_t seed) {
    ++logs;
    if (why.empty()) return;
    ++wrong;
    if (wrong <= 3) failures += "\n  seed " + std::to_string(seed) + ": " + why;
  }
};

template <class MakeConfig, class Extra>
Family run_family(const char* name, MakeConfig make, Extra extra) {
  Family family;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    std::mt19937_64 rng(1000003 * seed + 17);
    const Config c = make(seed, rng);
    const VirtualRun run = simulate_apparatus(c);
    const SegmentationReport report = segment_phases_with_report(run.log);
    std::string why = disagreement(run, c, report);
    if (why.empty()) why = extra(run, c, report);
    family.count(why, seed);
  }
  std::printf("%s: %d of %d logs disagree with the truth%s\n", name, family.wrong, family.logs, family.failures.c_str());
  return family;
}


// A log without the family's feature must not carry its warning (false alarms).
std::string no_false_alarms(const SegmentationReport& r) {
  if (r.normal_disp_reversed) return "sign reversed on a log whose sign is right";
  if (r.time_restarts) return "time restarts found on a monotone clock";
  if (!r.pop_ins.empty()) return "pop-in found at row " + std::to_string(r.pop_ins[0].begin) + " where there is none";
  return "";
}

Config with_hold(Config c, std::mt19937_64& rng) {
  c.normal.hold_top_s = std::round(uniform(rng, 30.0, 150.0));
  return c;
}

}  // namespace

TEST(PhaseSegmentationFamilies, SlowForceRippleOfAboutOnePercentOfPeak) {
  const Family f = run_family(
      "ripple",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = lbs_normal_test(seed);
        if (seed % 2) c = with_hold(c, rng);
        c.disturbances.ripple_amplitude_N = uniform(rng, 0.005, 0.015) * c.normal.max_force_N;
        c.disturbances.ripple_period_s = uniform(rng, 20.0, 120.0);
        return c;
      },
      [](const VirtualRun&, const Config&, const SegmentationReport& r) -> std::string {
        if (!has_warning(r, "ripple or servo oscillation")) return "the ripple is not reported";
        return no_false_alarms(r);
      });
  EXPECT_LE(f.wrong, 1) << f.failures;
}

TEST(PhaseSegmentationFamilies, ForceHeldHoldsWithCreepStartWhereTheForceStopsRising) {
  const Family f = run_family(
      "creep holds",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = with_hold(lbs_normal_test(seed), rng);
        c.effects.creep_law = seed % 3 ? CreepLaw::logarithmic : CreepLaw::kelvin;
        c.effects.creep_amplitude_m = uniform(rng, 5e-9, 40e-9);
        c.effects.creep_time_s = uniform(rng, 5.0, 20.0);
        if (seed % 4 == 0) {
          c.normal.cycles = 2;
          c.normal.hold_bottom_s = std::round(uniform(rng, 20.0, 60.0));
        }
        return c;
      },
      [](const VirtualRun&, const Config&, const SegmentationReport& r) { return no_false_alarms(r); });
  EXPECT_EQ(f.wrong, 0) << f.failures;
}

TEST(PhaseSegmentationFamilies, LogThatStartsInContactSaysWhereItsBaselineCameFrom) {
  const Family f = run_family(
      "starts in contact",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = lbs_normal_test(seed);
        if (seed % 2) c = with_hold(c, rng);
        c.recording.start_at_force_N = uniform(rng, 0.5, 3.0);
        return c;
      },
      [](const VirtualRun&, const Config&, const SegmentationReport& r) -> std::string {
        if (!r.starts_in_contact) return "not reported as starting in contact";
        if (!has_warning(r, "starts in contact") || !has_warning(r, "extrapolated"))
          return "the warning does not say where the baseline came from and that the contact point is extrapolated";
        if (r.baseline_source.find("not measured") == std::string::npos) return "baseline source: " + r.baseline_source;
        return no_false_alarms(r);
      });
  EXPECT_EQ(f.wrong, 0) << f.failures;
}

TEST(PhaseSegmentationFamilies, IndentationColumnThatIsZeroBeforeContact) {
  const Family f = run_family(
      "indentation column",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = lbs_normal_test(seed);
        if (seed % 2) c = with_hold(c, rng);
        c.normal.approach_m = uniform(rng, 0.5e-6, 3e-6);
        c.recording.disp_zero_before_contact = true;
        return c;
      },
      [](const VirtualRun&, const Config&, const SegmentationReport& r) -> std::string {
        if (r.starts_in_contact) return "taken as starting in contact";
        return no_false_alarms(r);
      });
  EXPECT_EQ(f.wrong, 0) << f.failures;
}

TEST(PhaseSegmentationFamilies, SteppedLoadingWithShortHolds) {
  const Family f = run_family(
      "stepped loading",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = lbs_normal_test(seed);
        const int steps = 2 + static_cast<int>(seed % 3);
        for (int k = 1; k <= steps; ++k)
          c.normal.step_forces_N.push_back(c.normal.max_force_N * (k + uniform(rng, -0.2, 0.2)) / (steps + 1));
        c.normal.step_hold_s = std::round(uniform(rng, 15.0, 40.0));  // 30-80 rows at 2 Hz
        if (seed % 2) c = with_hold(c, rng);
        return c;
      },
      [](const VirtualRun&, const Config&, const SegmentationReport& r) { return no_false_alarms(r); });
  EXPECT_LE(f.wrong, 1) << f.failures;
}

TEST(PhaseSegmentationFamilies, PopInsStayInsideLoadingAndAreReported) {
  const Family f = run_family(
      "pop-ins",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = lbs_normal_test(seed);
        c.disturbances.popin_m = uniform(rng, 0.05e-6, 0.2e-6);
        c.disturbances.popin_at_force_N = {uniform(rng, 1.5, 4.5)};
        if (seed % 2) c.disturbances.popin_at_force_N.push_back(uniform(rng, 5.5, 9.0));
        return c;
      },
      [](const VirtualRun& run, const Config& c, const SegmentationReport& r) -> std::string {
        const std::vector<long> rows = run.truth["popin_rows"].get<std::vector<long>>();
        if (r.pop_ins.size() != rows.size())
          return std::to_string(r.pop_ins.size()) + " pop-ins found, truth " + std::to_string(rows.size());
        for (std::size_t k = 0; k < rows.size(); ++k) {
          const auto& p = r.pop_ins[k];
          if (static_cast<long>(p.begin) < rows[k] - 1 || static_cast<long>(p.begin) > rows[k] + 1)
            return "pop-in at row " + std::to_string(p.begin) + ", truth " + std::to_string(rows[k]);
          // its size within the sensor's reach: two resolution steps and three noise sigmas
          const double reach = 2.0 * c.noise.disp_resolution_m + 3.0 * c.noise.disp_sigma_m;
          if (std::abs(p.size_m - c.disturbances.popin_m) > reach)
            return "pop-in of " + std::to_string(p.size_m * 1e9) + " nm, truth " + std::to_string(c.disturbances.popin_m * 1e9);
        }
        if (!has_warning(r, "pop-in")) return "pop-ins not in the warnings";
        return "";
      });
  EXPECT_LE(f.wrong, 1) << f.failures;
}

TEST(PhaseSegmentationFamilies, DisplacementThatFallsAsTheLoadRises) {
  const Family f = run_family(
      "reversed sign",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = lbs_normal_test(seed);
        if (seed % 2) c = with_hold(c, rng);
        if (seed % 5 == 0) c.normal.cycles = 2;
        c.recording.normal_disp_sign = -1.0;
        return c;
      },
      [](const VirtualRun&, const Config&, const SegmentationReport& r) -> std::string {
        if (!r.normal_disp_reversed || !has_warning(r, "sign reversed")) return "the reversed sign is not reported";
        return "";
      });
  EXPECT_EQ(f.wrong, 0) << f.failures;
}

TEST(PhaseSegmentationFamilies, TimeThatRestartsInEachPhase) {
  const Family f = run_family(
      "time restarts",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = with_hold(lbs_normal_test(seed), rng);
        if (seed % 3 == 0) c.recording.disp_zero_before_contact = true;
        c.recording.time_restarts_each_phase = true;
        return c;
      },
      [](const VirtualRun& run, const Config& c, const SegmentationReport& r) -> std::string {
        const std::size_t restarts = phase_ranges(run.true_phase, run.true_direction).size() - 1;
        if (r.time_restarts != restarts)
          return std::to_string(r.time_restarts) + " restarts found, truth " + std::to_string(restarts);
        if (!has_warning(r, "time goes back")) return "the restarts are not in the warnings";
        // the monotone time is the simulator's clock: every step one sample interval
        const double dt = 1.0 / c.sample_rate_Hz;
        for (std::size_t i = 1; i < r.monotone_time_s.size(); ++i)
          if (std::abs(r.monotone_time_s[i] - r.monotone_time_s[i - 1] - dt) > 1e-9)
            return "monotone time steps by " + std::to_string(r.monotone_time_s[i] - r.monotone_time_s[i - 1]) +
                   " s at row " + std::to_string(i);
        return "";
      });
  EXPECT_EQ(f.wrong, 0) << f.failures;
}

TEST(PhaseSegmentationFamilies, PlainLogsCarryNoneOfTheseWarnings) {
  const Family f = run_family(
      "plain",
      [](std::uint64_t seed, std::mt19937_64& rng) {
        Config c = lbs_normal_test(seed);
        if (seed % 2) c = with_hold(c, rng);
        if (seed % 3 == 0) c.effects.normal_force_baseline_N = uniform(rng, -0.1, 0.1);
        return c;
      },
      [](const VirtualRun&, const Config&, const SegmentationReport& r) -> std::string {
        if (!r.warnings.empty()) return "warning on a plain log: " + r.warnings[0];
        if (r.starts_in_contact) return "taken as starting in contact";
        return "";
      });
  EXPECT_EQ(f.wrong, 0) << f.failures;
}

// A real load-controlled indenter (MTS XP, three tests of the shared record): the export's
// own segment markers (Load, Hold, Unload_From_Peak, Thermal_Drift_Hold) are the truth,
// read here from the file's first column; the segmentation never sees them. The hold at
// the peak lasts 5 rows, shorter than the slope window, so it may merge into its
// neighbours: the load's end and the unload's start must lie within it (3 rows either side).
TEST(CorpusPhaseSegmentation, MtsIndenterPhasesAgreeWithItsOwnSegmentMarkers) {
  for (const char* name : {"Test_001.csv", "Test_010.csv", "Test_040.csv"}) {
    const auto path = graincal::test::foreign_data_dir() / "mts-xp-alumina-popin" / "csv" / name;
    GRAINCAL_REQUIRE_FOREIGN(path);
    ReadOptions options;
    options.columns = ColumnMapping{};
    options.columns->add("normal_disp=displacement_into_surface_nm:nm");
    options.columns->add("normal_force=load_on_sample_mN:mN");
    options.columns->add("time=time_on_sample_s:s");
    options.metadata["test"] = "normal";
    const ApparatusLog log = read_apparatus_log(path, options);
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);  // header
    std::size_t row = 0, hold = 0, unload = 0, drift = 0;
    std::string previous;
    while (std::getline(in, line)) {
      const std::string segment = line.substr(0, line.find(','));
      if (segment != previous && segment == "Hold") hold = row;
      if (segment != previous && segment == "Unload_From_Peak") unload = row;
      if (segment != previous && segment == "Thermal_Drift_Hold") drift = row;
      previous = segment;
      ++row;
    }
    ASSERT_EQ(row, log.rows()) << name;
    ASSERT_TRUE(hold > 0 && unload > hold && drift > unload) << name;
    const SegmentationReport r = segment_phases_with_report(log);
    const Phase* load = nullptr;
    const Phase* unloading = nullptr;
    const Phase* drift_hold = nullptr;
    for (const Phase& p : r.phases) {
      if (p.kind == PhaseKind::load && (!load || p.end - p.begin > load->end - load->begin)) load = &p;
      if (p.kind == PhaseKind::unload && !unloading && p.begin + 3 >= hold) unloading = &p;
      if (p.kind == PhaseKind::hold && !drift_hold && p.begin + 3 >= unload) drift_hold = &p;
    }
    ASSERT_TRUE(load && unloading && drift_hold) << name;
    EXPECT_LE(load->begin, hold / 10) << name << ": the loading starts at the first rows";  // no approach to speak of
    EXPECT_GE(load->end + 3, hold) << name;
    EXPECT_LE(load->end, unload + 3) << name;
    EXPECT_GE(unloading->begin + 3, hold) << name;
    EXPECT_LE(unloading->begin, unload + 3) << name;
    EXPECT_NEAR(static_cast<double>(drift_hold->begin), static_cast<double>(drift), 3.0) << name;
  }
}
