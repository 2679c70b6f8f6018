// CONFIG.toml of `graincal pipeline`: the bundled example reads; bad input names
// file:line:column and the key.
#include <gtest/gtest.h>

#include <filesystem>

#include "data_formats/pipeline_config/pipeline_config.hpp"

using namespace graincal::formats;

namespace {
const std::filesystem::path kExample = std::filesystem::path(GRAINCAL_SOURCE_DIR) / "examples/pipeline/config.toml";

std::string error_of(const std::string& text) {
  try {
    parse_pipeline_config(text, kExample);  // relative paths resolve beside the example
  } catch (const PipelineConfigError& e) {
    return e.what();
  }
  return "";
}

const std::string kLogs = "[logs]\ndirs = [\"logs/normal\"]\n";
const std::string kTarget = "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\nn = 0.5\n";
const std::string kDem = "[dem]\npressures_kPa = [100, 200]\n";
}  // namespace

TEST(PipelineConfig, TheBundledExampleReads) {
  const auto c = read_pipeline_config(kExample);
  EXPECT_GE(c.log_files.size(), 5u);
  EXPECT_EQ(c.target.kind, "hardin");
  EXPECT_DOUBLE_EQ(c.target.A, 6908.0);
  EXPECT_EQ(c.dem.particles_full, 13000u);
  EXPECT_LT(c.dem.particles, 13000u);
  EXPECT_EQ(c.dem.pressures_kPa.size(), 4u);
}

TEST(PipelineConfig, DefaultsAndPoints) {
  const auto c = parse_pipeline_config(
      kLogs + "[target]\nkind = \"points\"\np_kPa = [50, 100]\nG_MPa = [60, 85]\n" + kDem, kExample);
  EXPECT_EQ(c.dem.particles, 1000u);
  EXPECT_EQ(c.dem.seed, 1u);
  EXPECT_EQ(c.uncertainty_mode, "per_sample");
  EXPECT_EQ(c.target.G_MPa.size(), 2u);
  EXPECT_TRUE(c.rough_dem);
  EXPECT_FALSE(parse_pipeline_config(kLogs + kTarget + kDem + "[calibration]\nrough_dem = false\n", kExample).rough_dem);
  EXPECT_EQ(c.rough_dem_start, "prepared");
  EXPECT_TRUE(c.uncertainty_friction);
  const auto g = parse_pipeline_config(
      kLogs + kTarget + kDem + "[calibration]\nrough_dem_start = \"gas\"\n[uncertainty]\nfriction = false\n", kExample);
  EXPECT_EQ(g.rough_dem_start, "gas");
  EXPECT_FALSE(g.uncertainty_friction);
}

TEST(PipelineConfig, ErrorsNameLineColumnAndKey) {
  EXPECT_NE(error_of(kLogs + kTarget + "[dem]\npressures_kPa = [200, 100]\n").find(":9:"), std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + "[dem]\npressures_kPa = [200, 100]\n").find("dem.pressures_kPa: values must increase"),
            std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "particle = 3\n").find("dem.particle: unknown key"), std::string::npos);
  EXPECT_NE(error_of(kLogs + "[target]\nkind = \"hardin\"\nA = 6908\nB = 2.17\n" + kDem).find("target.n: missing"),
            std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget).find("dem: missing table [dem]"), std::string::npos);
  EXPECT_NE(error_of("[logs]\ndirs = [\"nowhere\"]\n" + kTarget + kDem).find("logs.dirs: no such folder"),
            std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + "[dem]\npressures_kPa = [100, 200]\nparticles = \"many\"\n")
                .find("dem.particles: expected an integer"),
            std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "[uncertainty]\nmode = \"sometimes\"\n").find("uncertainty.mode"),
            std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "[calibration]\nrough_dem = 1\n").find("calibration.rough_dem: expected true or false"),
            std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "[calibration]\nrough_dem_start = \"lab\"\n")
                .find("calibration.rough_dem_start: expected \"prepared\" or \"gas\""),
            std::string::npos);
  // absurd sizes are refused at the first read, naming the key and the range
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "particles = 1000000000\n").find("dem.particles: must be between 20 and"),
            std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "threads = -3\n").find("dem.threads: must be between 0"), std::string::npos);
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "threads = 100000\n").find("dem.threads: must be between 0"),
            std::string::npos);
  EXPECT_EQ(error_of(kLogs + kTarget + kDem + "threads = 0\nparticles = 13000\n"), "");
  EXPECT_NE(error_of(kLogs + kTarget + kDem + "[uncertainty]\nfriction = \"yes\"\n")
                .find("uncertainty.friction: expected true or false"),
            std::string::npos);
}
