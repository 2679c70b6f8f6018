// graincal pipeline end to end on tiny configs (2–4 logs, 300 spheres): the JSON keys, the
// loop closed in the DEM, the calibrated parameter file, the E and μ band, a report that
// links only files inside DIR that exist; the resume (unchanged stages skipped; a longer
// pressure list prepares only the new pressure).
// And a real kill: SIGKILL during the DEM stage (after the first pressure's checkpoint),
// rerun, and the result equals an uninterrupted run's bit for bit.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/tools/run_command.hpp"
#include "data_formats/params/dem_params.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <chrono>
#include <cmath>
#include <regex>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;

namespace {

const fs::path kLogs = fs::path(GRAINCAL_SOURCE_DIR) / "examples/pipeline/logs";

std::string run(const std::string& cmd, int* rc) {
  auto r = graincal::testing::run_shell(cmd);
  *rc = r.exit_code;
  return r.output;
}

// Two tangential tests, so that μ has a between-test spread to draw the band from.
fs::path write_config(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path cfg = dir / "tiny.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "normal/PX-N03.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T02.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = [100, 300]\nparticles = 300\nseed = 5\nthreads = 1\nmax_steps = 100000\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 15\n[uncertainty]\ndraws = 2\nmode = \"per_particle\"\n";
  return cfg;
}

// The smooth DEM only (no rough rerun, no band): what the resume checks need.
fs::path write_smooth_config(const fs::path& dir, const std::string& pressures) {
  fs::create_directories(dir);
  const fs::path cfg = dir / "smooth.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = " << pressures
                     << "\nparticles = 300\nseed = 5\nthreads = 1\nmax_steps = 100000\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 8\nrough_dem = false\n[uncertainty]\ndraws = 0\n";
  return cfg;
}

fs::path write_resume_config(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path cfg = dir / "resume.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = [100, 250]\nparticles = 200\nseed = 5\nthreads = 1\n"
                     << "max_steps = 60000\nattempts = 2\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 8\nrough_dem = false\n[uncertainty]\ndraws = 2\nmode = \"per_particle\"\n";
  return cfg;
}

// What may differ between two runs of the same inputs: wall times, which stages ran, and
// the output folder's name inside strings.
void strip_run_specifics(nlohmann::json& j, const std::string& dir, const std::string& as) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end();) {
      if (it.key().find("seconds") != std::string::npos || it.key() == "stages") it = j.erase(it);
      else strip_run_specifics(*it++, dir, as);
    }
  } else if (j.is_array()) {
    for (auto& e : j) strip_run_specifics(e, dir, as);
  } else if (j.is_string()) {
    std::string v = j.get<std::string>();
    for (std::size_t at; (at = v.find(dir)) != std::string::npos;) v.replace(at, dir.size(), as);
    j = v;
  }
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(PipelineCli, ClosesTheLoopDrawsTheBandAndWritesASelfContainedReport) {
  const fs::path work = fs::temp_directory_path() / "graincal_pipeline_cli_test";
  fs::remove_all(work);
  const fs::path out = work / "out";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string first = run(exe + " pipeline " + write_config(work).string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << first;
  const auto j = read_json(out / "pipeline.json");
  for (const char* k : {"stages", "logs", "params", "dem", "target", "gmax", "sample_scale_loop", "uncertainty"})
    EXPECT_TRUE(j.contains(k)) << k;
  const auto& loop = j["sample_scale_loop"];
  for (const char* k : {"error_before", "error_after", "n_before", "n_after", "n_target"})
    ASSERT_TRUE(loop.contains(k) && loop[k].is_number()) << k << "\n" << first;
  EXPECT_GT(loop["dem_evaluations"].get<int>(), 2);
  // the calibration is never worse (E, δ_r = 0 is in the bounds)
  EXPECT_LE(loop["error_after_force_matched"].get<double>(), loop["error_before"].get<double>());
  // the DEM rerun: each smooth sample re-equilibrated under the engine's rough law, so the
  // fabric is the one the force-matched evaluation used and only the contact forces move:
  // the engine's G_max within 5 % of the force-matched value at every pressure
  ASSERT_TRUE(loop.contains("rough_dem")) << first;
  EXPECT_EQ(loop["rough_dem_start"], "prepared");
  const auto& fm = loop["rough_calibrated"]["G_sim_Pa"];
  const auto& dyn = loop["rough_dem"]["G_sim_Pa"];
  ASSERT_EQ(fm.size(), dyn.size());
  for (std::size_t k = 0; k < fm.size(); ++k)
    EXPECT_LT(std::abs(std::log(dyn[k].get<double>() / fm[k].get<double>())), 0.05) << k;
  EXPECT_EQ(j["dem"]["samples"].size(), 2u);
  EXPECT_EQ(j["stages"]["dem"], "ran");

  // the calibrated law as a parameter file the DEM reads back: the loop's E and δ_r
  const auto cal = graincal::formats::read_dem_params((out / "params_calibrated.toml").string());
  EXPECT_EQ(loop["law_after_file"], "params_calibrated.toml");
  EXPECT_EQ(cal.normal.law, "rough_hertz");
  EXPECT_DOUBLE_EQ(cal.normal.roughness_m, loop["law_after"]["roughness_m"].get<double>());
  EXPECT_NEAR(cal.E.mean_Pa / loop["law_after"]["E_Pa"].get<double>(), 1.0, 1e-12);

  // the band: two draws of E and of μ, μ inside the fitted mean ± 2 between-test σ
  const auto& u = j["uncertainty"];
  ASSERT_EQ(u["mu"]["mode"], "per_sample") << u.dump(1);
  const double mu0 = j["params"]["mu"], s_mu = u["mu"]["between_test_std"];
  EXPECT_GT(s_mu, 0.0);
  ASSERT_EQ(u["mu"]["draws"].size(), 2u);
  for (const auto& m : u["mu"]["draws"]) EXPECT_LE(std::abs(m.get<double>() - mu0), 2 * s_mu + 1e-15);
  ASSERT_EQ(u["G_low_Pa"].size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    ASSERT_EQ(u["G_draws_Pa"][k].size(), 2u);
    EXPECT_LE(u["G_low_Pa"][k].get<double>(), u["G_median_Pa"][k].get<double>());
    EXPECT_LE(u["G_median_Pa"][k].get<double>(), u["G_high_Pa"][k].get<double>());
  }
  EXPECT_TRUE(fs::exists(out / "band_d1/sample_p1.h5"));  // each draw's re-equilibrated state
  EXPECT_EQ(u["mu"]["samples_not_ready"], 0) << first;  // every re-equilibrated sample met the criteria

  // the report: only relative links to files inside DIR, all present
  std::ifstream in(out / "index.html");
  std::stringstream html;
  html << in.rdbuf();
  const std::string h = html.str();
  EXPECT_EQ(h.find("http:"), std::string::npos);
  EXPECT_EQ(h.find("https:"), std::string::npos);
  const std::regex ref(R"((?:src|href)=\"([^\"#][^\"]*)\")");
  int files = 0;
  for (auto it = std::sregex_iterator(h.begin(), h.end(), ref); it != std::sregex_iterator(); ++it) {
    const std::string f = (*it)[1].str();
    EXPECT_FALSE(fs::path(f).is_absolute()) << f;
    EXPECT_EQ(f.find(".."), std::string::npos) << f;
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
    ++files;
  }
  EXPECT_GE(files, 8);
  EXPECT_NE(h.find("plots/gmax_p.png"), std::string::npos);
}

TEST(PipelineCli, ARerunSkipsUnchangedStagesAndANewPressureIsPreparedAlone) {
  const fs::path work = fs::temp_directory_path() / "graincal_pipeline_cli_resume";
  fs::remove_all(work);
  const fs::path out = work / "out";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string first =
      run(exe + " pipeline " + write_smooth_config(work, "[100, 300]").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << first;
  const auto j = read_json(out / "pipeline.json");
  EXPECT_EQ(j["stages"]["dem"], "ran");

  // rerun: nothing changed, every stage that has a hash is skipped
  const std::string second = run(exe + " pipeline " + (work / "smooth.toml").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << second;
  const auto j2 = read_json(out / "pipeline.json");
  for (const char* s : {"import", "fit", "diagnose", "params", "dem"}) EXPECT_EQ(j2["stages"][s], "skipped") << s;
  EXPECT_EQ(j2["sample_scale_loop"]["error_after"], j["sample_scale_loop"]["error_after"]);  // same numbers

  // one more pressure: the first two samples are reused, only the new one is prepared
  const std::string third =
      run(exe + " pipeline " + write_smooth_config(work, "[100, 300, 600]").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << third;
  EXPECT_NE(third.find("1 of 3 pressures prepared"), std::string::npos) << third;
  EXPECT_EQ(read_json(out / "pipeline.json")["dem"]["samples"].size(), 3u);
}

TEST(PipelineCli, ABadConfigSaysWhereAndWhat) {
  const fs::path work = fs::temp_directory_path() / "graincal_pipeline_cli_bad";
  fs::create_directories(work);
  std::ofstream(work / "bad.toml") << "[logs]\nfiles = []\n[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                                   << "[dem]\npressures_kPa = [100]\n";
  int rc = 0;
  const std::string out = run(std::string(GRAINCAL_EXE) + " pipeline " + (work / "bad.toml").string() + " --out " +
                                  (work / "out").string(), &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("bad.toml:1:1: logs: no log named"), std::string::npos) << out;
}

TEST(PipelineCli, AKilledRunResumesFromTheCheckpointAndEqualsAnUninterruptedOne) {
  const fs::path work = fs::temp_directory_path() / "graincal_pipeline_cli_kill";
  fs::remove_all(work);
  const fs::path cfg = write_resume_config(work);
  const fs::path whole = work / "whole", killed = work / "killed";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string ref = run(exe + " pipeline " + cfg.string() + " --out " + whole.string(), &rc);
  ASSERT_EQ(rc, 0) << ref;

  // start it, wait for the first pressure's line (its checkpoint and store entry are
  // written before it is printed), then SIGKILL it while the second pressure runs
  const fs::path log = work / "killed.log";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stdout);
    if (!f || ::dup2(::fileno(stdout), 2) < 0) ::_exit(127);
    ::execl(exe.c_str(), exe.c_str(), "pipeline", cfg.c_str(), "--out", killed.c_str(), (char*)nullptr);
    ::_exit(127);
  }
  bool seen = false;
  for (int i = 0; i < 6000 && !seen; ++i) {  // ≤ 60 s
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    seen = ss.str().find("dem: sample at p' 100 kPa") != std::string::npos;
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(seen) << "no progress line for the first pressure";
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the run ended before it was killed";
  EXPECT_TRUE(fs::exists(killed / "dem/sample_p0.h5"));   // the checkpoint it resumes from
  EXPECT_FALSE(fs::exists(killed / "dem/sample_p1.h5"));  // killed inside the second pressure
  EXPECT_FALSE(fs::exists(killed / "pipeline.json"));

  const std::string resumed = run(exe + " pipeline " + cfg.string() + " --out " + killed.string(), &rc);
  ASSERT_EQ(rc, 0) << resumed;
  EXPECT_NE(resumed.find("2 logs (unchanged: skipped)"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("0 of 2 logs fitted"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("0 of 2 logs diagnosed"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("1 of 2 pressures prepared"), std::string::npos) << resumed;
  EXPECT_EQ(resumed.find("dem: sample at p' 100 kPa"), std::string::npos) << resumed;  // not prepared again
  EXPECT_NE(resumed.find("dem: sample at p' 250 kPa"), std::string::npos) << resumed;

  // bit for bit: one thread, and the uninterrupted run also continues from the re-read
  // checkpoint (tools/pipeline/dem_samples.hpp), so every number must be the same double
  auto a = read_json(whole / "pipeline.json"), b = read_json(killed / "pipeline.json");
  strip_run_specifics(a, whole.string(), "DIR");
  strip_run_specifics(b, killed.string(), "DIR");
  EXPECT_EQ(a["sample_scale_loop"], b["sample_scale_loop"]);
  EXPECT_EQ(a["dem"], b["dem"]);
  EXPECT_TRUE(a == b) << nlohmann::json::diff(a, b).dump(1).substr(0, 4000);
}
