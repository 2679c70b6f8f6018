// End to end: `graincal diagnose` on the bench fixtures writes the JSON the schema
// promises and a PNG, and the seed's case (plain Hertz on a log with an asperity layer)
// is traced to the layer with a smaller error after than before.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace fs = std::filesystem;

namespace {
fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal-diagnose-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
int run(const std::string& args, const fs::path& out) {
  const std::string cmd = std::string(GRAINCAL_EXE) + " diagnose " + args + " --out " + out.string() + " > " +
                          (out / "stdout.txt").string() + " 2>&1";
  return std::system(cmd.c_str());
}
nlohmann::json read(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}
const std::string kBench = std::string(GRAINCAL_SHARED_DIR) + "/data/bench/";
}  // namespace

TEST(DiagnoseCli, WritesTheSchemaForABenchLog) {
  const fs::path out = fresh_dir("schema");
  ASSERT_EQ(run(kBench + "LBS-N01.csv", out), 0) << std::ifstream(out / "stdout.txt").rdbuf();
  const auto j = read(out / "LBS-N01.diagnosis.json");
  for (const char* key : {"steps", "effects_found", "unexplained_structure", "error_before", "error_after", "parameters_before",
                          "parameters_after", "white_rule"})
    EXPECT_TRUE(j.contains(key)) << key;
  ASSERT_FALSE(j["steps"].empty());
  const auto& s0 = j["steps"][0];
  for (const char* key : {"effect_added", "parameters", "rmse_N", "bic", "verdict", "p_value", "tests"}) EXPECT_TRUE(s0.contains(key)) << key;
  const auto& E = j["parameters_after"]["E_Pa"];
  EXPECT_EQ(E["unit"], "Pa");
  EXPECT_EQ(E["ci95"].size(), 2u);
  EXPECT_LT(E["ci95"][0].get<double>(), E["value"].get<double>());
  // truth.json: 62 GPa; the bench log carries no apparatus effect the diagnosis should need
  EXPECT_NEAR(E["value"].get<double>() / 62e9, 1.0, 0.03);
  EXPECT_EQ(j["unexplained_structure"].get<bool>(), j.contains("unexplained_where"));
  EXPECT_LE(j["error_after"]["rmse_N"].get<double>(), j["error_before"]["rmse_N"].get<double>());
  EXPECT_TRUE(fs::exists(out / "LBS-N01.diagnosis.png"));
}

TEST(DiagnoseCli, PlainHertzOnTheBenchLogIsTracedToTheAsperityLayer) {
  const fs::path out = fresh_dir("seed");
  ASSERT_EQ(run(kBench + "LBS-N01.csv --base hertz --no-plot", out), 0) << std::ifstream(out / "stdout.txt").rdbuf();
  const auto j = read(out / "LBS-N01.diagnosis.json");
  EXPECT_EQ(j["steps"][0]["verdict"], "structured");
  ASSERT_FALSE(j["effects_found"].empty());
  EXPECT_EQ(j["effects_found"][0], "asperity_layer");
  EXPECT_LT(j["error_after"]["rmse_N"].get<double>(), 0.5 * j["error_before"]["rmse_N"].get<double>());
  // truth.json: plastic_offset_m = 0.45 um
  EXPECT_NEAR(j["parameters_after"]["plastic_offset_m"]["value"].get<double>() / 0.45e-6, 1.0, 0.15);
  std::ifstream table(out / "stdout.txt");
  const std::string text((std::istreambuf_iterator<char>(table)), {});
  EXPECT_NE(text.find("asperity_layer"), std::string::npos) << text;
}

TEST(DiagnoseCli, UnknownBaseLawIsRejectedWithTheKnownOnes) {
  const fs::path out = fresh_dir("bad");
  EXPECT_NE(run(kBench + "LBS-N01.csv --base kelvin", out), 0);
  std::ifstream f(out / "stdout.txt");
  const std::string text((std::istreambuf_iterator<char>(f)), {});
  EXPECT_NE(text.find("hertz_plastic_offset"), std::string::npos) << text;
}
