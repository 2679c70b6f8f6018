// graincal pipeline end to end on a tiny config (3 logs, 300 spheres, 2 then 3 pressures):
// the JSON keys, the resume (unchanged stages skipped; a longer pressure list prepares
// only the new pressure), and a report that links only files inside DIR that exist.
#include <gtest/gtest.h>

#include "tests/tools/run_command.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

namespace fs = std::filesystem;

namespace {

const fs::path kLogs = fs::path(GRAINCAL_SOURCE_DIR) / "examples/pipeline/logs";

std::string run(const std::string& cmd, int* rc) {
  auto r = graincal::testing::run_shell(cmd);
  *rc = r.exit_code;
  return r.output;
}

fs::path write_config(const fs::path& dir, const std::string& pressures) {
  fs::create_directories(dir);
  const fs::path cfg = dir / "tiny.toml";
  std::ofstream(cfg) << "[logs]\nfiles = [\"" << (kLogs / "normal/PX-N01.csv").string() << "\", \""
                     << (kLogs / "normal/PX-N03.csv").string() << "\", \""
                     << (kLogs / "tangential/PX-T05.csv").string() << "\"]\n"
                     << "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n"
                     << "[dem]\npressures_kPa = " << pressures << "\nparticles = 300\nseed = 3\nthreads = 1\nmax_steps = 60000\ngas_strain_per_step = 6e-5\n"
                     << "[calibration]\nmax_evaluations = 15\n[uncertainty]\ndraws = 2\nmode = \"per_particle\"\n";
  return cfg;
}

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(PipelineCli, RunsResumesAndWritesASelfContainedReport) {
  const fs::path work = fs::temp_directory_path() / "graincal_pipeline_cli_test";
  fs::remove_all(work);
  const fs::path out = work / "out";
  const std::string exe = GRAINCAL_EXE;
  int rc = 0;
  const std::string first = run(exe + " pipeline " + write_config(work, "[100, 300]").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << first;
  const auto j = read_json(out / "pipeline.json");
  for (const char* k : {"stages", "logs", "params", "dem", "target", "gmax", "sample_scale_loop", "uncertainty"})
    EXPECT_TRUE(j.contains(k)) << k;
  const auto& loop = j["sample_scale_loop"];
  for (const char* k : {"error_before", "error_after", "n_before", "n_after", "n_target"})
    ASSERT_TRUE(loop.contains(k) && loop[k].is_number()) << k << "\n" << first;
  EXPECT_GT(loop["dem_evaluations"].get<int>(), 2);
  EXPECT_LE(loop["error_after"].get<double>(), loop["error_before"].get<double>());  // never worse: E, δ_r = 0 is in the bounds
  EXPECT_EQ(j["dem"]["samples"].size(), 2u);
  EXPECT_EQ(j["uncertainty"]["G_low_Pa"].size(), 2u);
  EXPECT_EQ(j["stages"]["dem"], "ran");

  // rerun: nothing changed, every stage that has a hash is skipped
  const std::string second = run(exe + " pipeline " + (work / "tiny.toml").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << second;
  const auto j2 = read_json(out / "pipeline.json");
  for (const char* s : {"import", "fit", "diagnose", "params", "dem"}) EXPECT_EQ(j2["stages"][s], "skipped") << s;
  EXPECT_EQ(j2["sample_scale_loop"]["error_after"], loop["error_after"]);  // same inputs, same numbers

  // one more pressure: the first two samples are reused, only the new one is prepared
  const std::string third =
      run(exe + " pipeline " + write_config(work, "[100, 300, 600]").string() + " --out " + out.string(), &rc);
  ASSERT_EQ(rc, 0) << third;
  EXPECT_NE(third.find("1 of 3 pressures prepared"), std::string::npos) << third;
  EXPECT_EQ(read_json(out / "pipeline.json")["dem"]["samples"].size(), 3u);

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
