// `dem prepare` stopped by SIGINT and run again as it was resumes from its checkpoint and
// ends with the bits of a run that was never stopped. The reference is that uninterrupted
// run of the same command: an interrupted-and-resumed chain must give the same final state
// (positions, velocities, spins, cell, contact history, the exact-restart arrays) bit for
// bit, the same intermediate stage file, the same exit code and the same stage reports but
// for their wall times. The interruption points are drawn from a seeded RNG inside the
// stages of the uninterrupted run (from its reports): the loose gas, the servo, the hold's
// undamped end, the creep test, the pass at the test friction and the second pressure; the
// stop comes through the test hook GRAINCAL_STOP_AFTER_STEPS (the command raises SIGINT in
// itself after that many steps, the same handler and checkpoint as a Ctrl-C) and, once, as
// a real SIGINT sent from outside after a drawn delay.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "data_formats/state/dem_state.hpp"
#include "tests/tools/run_command.hpp"

namespace {

namespace fs = std::filesystem;
using graincal::formats::DemState;
using graincal::formats::read_dem_state;

// 250 spheres, two pressures, the first prepared at mu_prep 0.1 and switched to mu 0.3.
std::string prepare_args(const fs::path& out) {
  return "dem prepare --particles 250 --pressure 5e4 1e5 --E 5e9 --mu 0.3 --mu-prep 0.1 --seed 4 "
         "--threads 1 --inertial-number 9e-4 --out " + out.string();
}

graincal::testing::CommandResult run_with_stop(const std::string& args, long stop_after_steps) {
  return graincal::testing::run_shell("GRAINCAL_STOP_AFTER_STEPS=" + std::to_string(stop_after_steps) + " '" +
                                      GRAINCAL_EXE + "' " + args);
}

template <class V>
::testing::AssertionResult same_bits(const char* what, const V& a, const V& b) {
  if (a.size() != b.size())
    return ::testing::AssertionFailure() << what << ": " << a.size() << " vs " << b.size() << " values";
  for (std::size_t k = 0; k < a.size(); ++k)
    if (std::memcmp(&a[k], &b[k], sizeof a[k]) != 0)
      return ::testing::AssertionFailure() << what << " differs first at value " << k << " of " << a.size();
  return ::testing::AssertionSuccess();
}

void expect_same_state(const DemState& a, const DemState& b) {
  EXPECT_TRUE(same_bits("position", a.position_m, b.position_m));
  EXPECT_TRUE(same_bits("velocity", a.velocity_m_s, b.velocity_m_s));
  EXPECT_TRUE(same_bits("spin", a.spin_rad_s, b.spin_rad_s));
  EXPECT_TRUE(same_bits("cell", a.cell_m, b.cell_m));
  EXPECT_TRUE(same_bits("strain rate", a.strain_rate_1_s, b.strain_rate_1_s));
  EXPECT_TRUE(same_bits("contact i", a.contact_i, b.contact_i));
  EXPECT_TRUE(same_bits("contact j", a.contact_j, b.contact_j));
  EXPECT_TRUE(same_bits("contact tangential", a.contact_tangential_m, b.contact_tangential_m));
  ASSERT_EQ(a.extra_arrays.size(), b.extra_arrays.size());
  for (const auto& [name, values] : a.extra_arrays) {
    ASSERT_TRUE(b.extra_arrays.count(name)) << name;
    EXPECT_TRUE(same_bits(name.c_str(), values, b.extra_arrays.at(name)));
  }
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(std::memcmp(&a.time_s, &b.time_s, sizeof a.time_s), 0) << a.time_s << " vs " << b.time_s;
  EXPECT_EQ(a.run, b.run);
}

// The stage reports, wall times taken out.
nlohmann::json reports_without_wall(const DemState& st) {
  nlohmann::json j = nlohmann::json::parse(st.text.at("statistics_json"));
  for (auto& stage : j) stage.erase("seconds_wall");
  return j;
}

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class DemCliResume : public ::testing::Test {
 protected:
  static fs::path dir;
  static graincal::testing::CommandResult reference;
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("graincal_dem_resume_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    reference = graincal::testing::run_graincal(prepare_args(dir / "whole.h5"));
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
};
fs::path DemCliResume::dir;
graincal::testing::CommandResult DemCliResume::reference;

}  // namespace

TEST_F(DemCliResume, InterruptedAtDrawnStepsAndResumedGivesTheUninterruptedBits) {
  ASSERT_EQ(reference.exit_code, 0) << reference.output;
  const DemState whole = read_dem_state((dir / "whole.h5").string());
  EXPECT_EQ(whole.text.count("prepare_resume_json"), 0u) << "a finished state carries no resume record";
  const nlohmann::json stats = nlohmann::json::parse(whole.text.at("statistics_json"));
  ASSERT_EQ(stats.size(), 3u);  // p1 at mu_prep, p1 at mu, p2 at mu
  const long s0 = stats[0]["steps"], s1 = stats[1]["steps"], s2 = stats[2]["steps"];
  // the creep test is the last n steps of a pass; the hold's undamped end the n before it
  const long creep = std::lround(stats[0]["creep_interval_s"].get<double>() / whole.dt_s);
  ASSERT_GT(creep, 1000) << "the creep test must be long enough to be interrupted inside";
  ASSERT_GT(s0, 20 * creep) << "the first pass must have a long servo";

  std::mt19937_64 rng(20261218);
  const auto draw = [&](long lo, long hi) { return std::uniform_int_distribution<long>(lo, hi)(rng); };
  struct Point {
    const char* where;
    long step;
    const char* stage_said;  // what the resume line must name (nullptr: not checked)
  };
  // Stops are polled every ≤ 200 steps; each range keeps 300 steps from its ends.
  const std::vector<Point> points = {
      {"loose gas", draw(300, 1500), "compress"},
      {"servo", draw(s0 / 4, s0 / 2), nullptr},
      {"servo, later", draw(s0 / 2 + 300, s0 - 3 * creep), nullptr},
      {"hold, undamped end", draw(s0 - 2 * creep + 300, s0 - creep - 300), "hold (undamped end)"},
      {"creep test", draw(s0 - creep + 300, s0 - 300), "creep test"},
      {"pass at mu", draw(s0 + s1 / 4, s0 + s1 / 2), "mu,"},
      {"second pressure", draw(s0 + s1 + s2 / 4, s0 + s1 + 3 * s2 / 4), "stage 2 of 2"},
  };
  const fs::path out = dir / "chain.h5";
  const std::string args = prepare_args(out);
  std::uint64_t at = 0;  // where the last checkpoint stands
  for (std::size_t k = 0; k < points.size(); ++k) {
    SCOPED_TRACE(points[k].where);
    ASSERT_GT(std::uint64_t(points[k].step), at) << "points in order";
    const auto r = run_with_stop(args, long(std::uint64_t(points[k].step) - at));
    ASSERT_EQ(r.exit_code, 130) << r.output;
    EXPECT_NE(r.output.find("run the same command again to resume"), std::string::npos) << r.output;
    if (k > 0) {
      EXPECT_NE(r.output.find("resuming from " + out.string() + ": stage"), std::string::npos) << r.output;
    }
    const DemState ck = read_dem_state(out.string());
    ASSERT_EQ(ck.text.count("prepare_resume_json"), 1u);
    EXPECT_GE(ck.step, std::uint64_t(points[k].step));
    EXPECT_LT(ck.step, std::uint64_t(points[k].step) + 201) << "stopped at the next poll";
    at = ck.step;
    std::printf("  stopped in the %s at step %llu (drawn %ld)\n", points[k].where, static_cast<unsigned long long>(at), points[k].step);
    // the next run says where it resumes
    if (points[k].stage_said) {
      const auto peek = run_with_stop(args, 0);  // resumes, stops at its first poll, same place
      ASSERT_EQ(peek.exit_code, 130) << peek.output;
      const std::string line = peek.output.substr(peek.output.find("resuming from"));
      EXPECT_NE(line.substr(0, line.find('\n')).find(points[k].stage_said), std::string::npos) << line;
      EXPECT_NE(line.find("step " + std::to_string(at)), std::string::npos) << line;
      EXPECT_EQ(read_dem_state(out.string()).step, at) << "a stop at the first poll takes no step";
    }
  }
  const auto last = graincal::testing::run_graincal(args);
  ASSERT_EQ(last.exit_code, reference.exit_code) << last.output;
  const DemState resumed = read_dem_state(out.string());
  expect_same_state(whole, resumed);
  EXPECT_EQ(reports_without_wall(whole), reports_without_wall(resumed));
  EXPECT_EQ(resumed.text.count("prepare_resume_json"), 0u);
  // the first stage's file, written by a resumed run
  expect_same_state(read_dem_state((dir / "whole_p50000.h5").string()),
                    read_dem_state((dir / "chain_p50000.h5").string()));
}

// A real SIGINT from outside at a drawn time (whatever step that is), then the same command.
TEST_F(DemCliResume, ASigintFromOutsideAndTheSameCommandGiveTheUninterruptedBits) {
  ASSERT_EQ(reference.exit_code, 0) << reference.output;
  std::mt19937_64 rng(7);
  const double delay_s = std::uniform_real_distribution<double>(0.3, 1.2)(rng);
  const fs::path out = dir / "signal.h5";
  const std::string args = prepare_args(out);
  const std::string cmd = "sh -c '\"" + std::string(GRAINCAL_EXE) + "\" " + args + " >/dev/null 2>&1 & pid=$!; sleep " +
                          std::to_string(delay_s) + "; kill -INT $pid; wait $pid; exit $?'";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  const int rc = WEXITSTATUS(status);
  ASSERT_TRUE(rc == 130 || rc == 0) << rc;  // 0: it finished before the signal
  std::printf("  SIGINT after %.2f s: exit %d%s\n", delay_s, rc, rc == 130 ? ", resumed from the checkpoint" : " (finished first)");
  if (rc == 130) {
    EXPECT_EQ(read_dem_state(out.string()).text.count("prepare_resume_json"), 1u);
    const auto again = graincal::testing::run_graincal(args);
    ASSERT_EQ(again.exit_code, reference.exit_code) << again.output;
    EXPECT_NE(again.output.find("resuming from"), std::string::npos) << again.output;
  }
  const DemState whole = read_dem_state((dir / "whole.h5").string());
  const DemState resumed = read_dem_state(out.string());
  expect_same_state(whole, resumed);
  EXPECT_EQ(reports_without_wall(whole), reports_without_wall(resumed));
}

// Another command on the checkpoint refuses, says what differs and what to do, and leaves
// the checkpoint as it was; --restart starts that other command over.
TEST_F(DemCliResume, AnotherCommandRefusesToOverwriteTheCheckpoint) {
  const fs::path out = dir / "other.h5";
  const auto first = run_with_stop(prepare_args(out), 400);
  ASSERT_EQ(first.exit_code, 130) << first.output;
  const std::string before = file_bytes(out);
  std::string other = prepare_args(out);
  other.replace(other.find("--seed 4"), 8, "--seed 5");
  const auto refused = graincal::testing::run_graincal(other);
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.exit_code, 130);
  EXPECT_NE(refused.output.find("--seed 4 there, 5 here"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("--restart"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("another --out"), std::string::npos) << refused.output;
  EXPECT_EQ(file_bytes(out), before) << "the checkpoint must be left as it was";

  // the thread count is part of the command (the bits depend on it)
  std::string threads = prepare_args(out);
  threads.replace(threads.find("--threads 1"), 11, "--threads 2");
  const auto refused_threads = graincal::testing::run_graincal(threads);
  EXPECT_NE(refused_threads.output.find("--threads 1 there, 2 here"), std::string::npos) << refused_threads.output;

  // --from on the checkpoint says it starts over, and its state carries no resume record
  const fs::path from_out = dir / "from.h5";
  const auto from = graincal::testing::run_graincal("dem prepare --from " + out.string() +
                                                    " --pressure 5e4 --threads 1 --max-steps 200 --out " + from_out.string());
  EXPECT_EQ(from.exit_code, 3) << from.output;  // the tiny budget: not ready, state written
  EXPECT_NE(from.output.find("--from starts its compression over"), std::string::npos) << from.output;
  EXPECT_EQ(read_dem_state(from_out.string()).text.count("prepare_resume_json"), 0u);

  const auto restarted = run_with_stop(other + " --restart", 300);
  EXPECT_EQ(restarted.exit_code, 130) << restarted.output;
  EXPECT_EQ(restarted.output.find("resuming"), std::string::npos) << restarted.output;
  const DemState st = read_dem_state(out.string());
  EXPECT_EQ(st.seed, 5u);
  EXPECT_LT(st.step, 300u + 201u) << "started over";
}
