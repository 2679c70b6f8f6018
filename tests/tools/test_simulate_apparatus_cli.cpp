// graincal simulate-apparatus end to end: the example configs give logs the reader
// reads and a truth.json whose declared values are the config's.
#include <gtest/gtest.h>

#include "tests/tools/run_command.hpp"
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <toml++/toml.h>

#include "data_formats/log/log_reader.hpp"

namespace fs = std::filesystem;

namespace {

struct Result {
  int status;
  std::string output;
};

Result run(const std::string& args) {
  auto r = graincal::testing::run_graincal(args);
  return {r.exit_code, r.output};
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("graincal_simcli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

std::string example(const std::string& file) {
  return std::string(GRAINCAL_SOURCE_DIR) + "/examples/virtual-apparatus/" + file;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

nlohmann::json truth_of(const fs::path& dir) {
  std::ifstream in(dir / "truth.json");
  return nlohmann::json::parse(in);
}

}  // namespace

TEST(SimulateApparatusCli, TangentialSeriesWritesLogsAndTruthOfTheConfig) {
  const fs::path dir = fresh_dir("tangential");
  const auto r = run("simulate-apparatus " + example("lbs-tangential-series.toml") + " --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const toml::table config = toml::parse_file(example("lbs-tangential-series.toml"));
  const double E = config["pair"]["E_Pa"].value<double>().value();
  const nlohmann::json truth = truth_of(dir);
  ASSERT_EQ(truth.size(), 3u);
  for (const auto& [file, N, reversal] :
       {std::tuple{"VA-T02.csv", 2.0, false}, {"VA-T05.csv", 5.0, false}, {"VA-T10.csv", 10.0, true}}) {
    SCOPED_TRACE(file);
    ASSERT_TRUE(fs::exists(dir / file));
    const auto& t = truth.at(file);
    EXPECT_DOUBLE_EQ(t.at("E_Pa").get<double>(), E);
    EXPECT_DOUBLE_EQ(t.at("normal_force_N").get<double>(), N);
    EXPECT_EQ(t.at("reversal").get<bool>(), reversal);
    const graincal::ApparatusLog log = graincal::read_apparatus_log(dir / file);
    EXPECT_EQ(log.rows(), t.at("rows").get<std::size_t>());
    EXPECT_EQ(log.test, graincal::TestKind::tangential);
    EXPECT_DOUBLE_EQ(*log.normal_force_setpoint_N, N);
  }
  fs::remove_all(dir);
}

TEST(SimulateApparatusCli, NormalExampleWritesTheThreeVariants) {
  const fs::path dir = fresh_dir("normal");
  const auto r = run("simulate-apparatus " + example("lbs-normal.toml") + " --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "VA-N03.meta.toml"));
  EXPECT_NE(bytes_of(dir / "VA-N02.csv").find(";Vertical Load (mN);"), std::string::npos);
  EXPECT_NE(bytes_of(dir / "VA-N02.csv").find("\r\n"), std::string::npos);
  const nlohmann::json truth = truth_of(dir);
  for (const char* file : {"VA-N01.csv", "VA-N02.csv", "VA-N03.csv"}) {
    const graincal::ApparatusLog log = graincal::read_apparatus_log(dir / file);
    EXPECT_EQ(log.rows(), truth.at(file).at("rows").get<std::size_t>()) << file;
    ASSERT_TRUE(log.radius1_m) << file;
    EXPECT_NEAR(*log.radius1_m, 0.72e-3, 1e-15) << file;
    EXPECT_DOUBLE_EQ(truth.at(file).at("plastic_offset_m").get<double>(), 0.45e-6);
  }
  EXPECT_EQ(truth.at("VA-N03.csv").at("variant"), "tab-sidecar");
  fs::remove_all(dir);
}

TEST(SimulateApparatusCli, SameSeedSameBytesOtherSeedOtherBytes) {
  const fs::path a = fresh_dir("seed_a"), b = fresh_dir("seed_b"), c = fresh_dir("seed_c");
  const std::string cfg = example("lbs-normal-with-effects.toml");
  ASSERT_EQ(run("simulate-apparatus " + cfg + " --out " + a.string()).status, 0);
  ASSERT_EQ(run("simulate-apparatus " + cfg + " --out " + b.string()).status, 0);
  ASSERT_EQ(run("simulate-apparatus " + cfg + " --out " + c.string() + " --seed 42 --phase-column").status, 0);
  EXPECT_EQ(bytes_of(a / "VA-N-EFFECTS.csv"), bytes_of(b / "VA-N-EFFECTS.csv"));
  EXPECT_EQ(bytes_of(a / "truth.json"), bytes_of(b / "truth.json"));
  EXPECT_NE(bytes_of(a / "VA-N-EFFECTS.csv"), bytes_of(c / "VA-N-EFFECTS.csv"));
  const nlohmann::json truth = truth_of(c);
  EXPECT_EQ(truth.at("VA-N-EFFECTS.csv").at("seed").get<int>(), 42);
  EXPECT_DOUBLE_EQ(truth.at("VA-N-EFFECTS.csv").at("effects").at("normal_compliance_m_per_N").get<double>(), 2e-8);
  const graincal::ApparatusLog log = graincal::read_apparatus_log(c / "VA-N-EFFECTS.csv");
  EXPECT_TRUE(log.phases_from_column);
  // The log itself does not declare the effects.
  EXPECT_EQ(bytes_of(c / "VA-N-EFFECTS.csv").find("compliance"), std::string::npos);
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

TEST(SimulateApparatusCli, BadConfigIsRejectedWithFileLineAndKey) {
  const fs::path dir = fresh_dir("bad");
  fs::create_directories(dir);
  const fs::path cfg = dir / "bad.toml";
  std::ofstream(cfg) << "test = \"normal\"\n[grain]\nmu = 0.2\nslip_facter = 5\n";
  const auto r = run("simulate-apparatus " + cfg.string() + " --out " + (dir / "out").string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.output.find(cfg.string() + ":4:1: grain.slip_facter: unknown key"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "truth.json"));
  fs::remove_all(dir);
}
