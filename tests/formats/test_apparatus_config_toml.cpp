// Reading a simulate-apparatus CONFIG.toml: every key lands in its field, runs override
// the top level, and every mistake is named by file, line, column and key.
#include <gtest/gtest.h>

#include <string>

#include "data_formats/apparatus_config/apparatus_config_toml.hpp"

using namespace graincal;
using namespace graincal::apparatus;

namespace {

ConfigReadError error_of(const std::string& text) {
  try {
    parse_apparatus_config(text, "cfg.toml");
  } catch (const ConfigReadError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return ConfigReadError("", 0, 0, "", "");
}

}  // namespace

TEST(ApparatusConfigToml, KeysLandInTheirFieldsAndRunsOverride) {
  const std::string text = R"(test = "tangential"
seed = 7
[pair]
E_Pa = 84e9
radius1_m = 0.95e-3
radius2_m = 0.88e-3
specimen = "P1"
[tangential]
legs_m = [40e-6, 0]
[effects]
sled_friction_N = 0.03
creep_law = "kelvin"
[disturbances]
step_m = 1e-7
step_at_time_s = 100
[[run]]
name = "A"
tangential.normal_force_N = 5
[[run]]
name = "B"
variant = "semicolon"
seed = 99
grain.mu = 0.3
)";
  const auto runs = parse_apparatus_config(text, "cfg.toml");
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].name, "A");
  EXPECT_EQ(runs[0].config.test, TestKind::tangential);
  EXPECT_DOUBLE_EQ(runs[0].config.pair.E_Pa, 84e9);
  EXPECT_DOUBLE_EQ(runs[0].config.tangential.normal_force_N, 5.0);
  EXPECT_EQ(runs[0].config.tangential.legs_m, (std::vector<double>{40e-6, 0.0}));
  EXPECT_DOUBLE_EQ(runs[0].config.effects.sled_friction_N, 0.03);
  EXPECT_EQ(runs[0].config.effects.creep_law, CreepLaw::kelvin);
  EXPECT_EQ(runs[0].config.disturbances.step_at_time_s, 100.0);
  EXPECT_FALSE(runs[0].config.disturbances.step_at_force_N);
  EXPECT_EQ(runs[0].config.seed, 7u);
  EXPECT_FALSE(runs[0].variant);
  EXPECT_EQ(runs[1].config.seed, 99u);
  EXPECT_DOUBLE_EQ(runs[1].config.grain.mu, 0.3);
  EXPECT_DOUBLE_EQ(runs[0].config.grain.mu, 0.21);  // the default where nobody sets it
  EXPECT_EQ(runs[1].variant, LogVariant::semicolon);
  EXPECT_EQ(runs[1].line, 19u);

  const auto overridden = parse_apparatus_config(text, "cfg.toml", 1000);
  EXPECT_EQ(overridden[0].config.seed, 1000u);
  EXPECT_EQ(overridden[1].config.seed, 1001u);
}

TEST(ApparatusConfigToml, WithoutRunsTheTopLevelIsTheRunNamedBySpecimen) {
  const auto runs = parse_apparatus_config("[pair]\nspecimen = \"S9\"\n", "cfg.toml");
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0].name, "S9");
  EXPECT_EQ(runs[0].config.test, TestKind::normal);
}

TEST(ApparatusConfigToml, UnknownKeyIsNamedWithItsLine) {
  const auto e = error_of("[grain]\nmu = 0.2\nmuu = 0.3\n");
  EXPECT_EQ(e.line, 3u);
  EXPECT_EQ(e.column, 1u);
  EXPECT_EQ(e.key, "grain.muu");
  EXPECT_NE(std::string(e.what()).find("cfg.toml:3:1: grain.muu: unknown key"), std::string::npos) << e.what();
}

TEST(ApparatusConfigToml, WrongTypeSaysWhatWasExpected) {
  const auto e = error_of("[pair]\nE_Pa = \"62 GPa\"\n");
  EXPECT_EQ(e.line, 2u);
  EXPECT_EQ(e.key, "pair.E_Pa");
  EXPECT_NE(std::string(e.what()).find("expected a number"), std::string::npos) << e.what();
  const auto t = error_of("test = \"shear\"\n");
  EXPECT_NE(std::string(t.what()).find("expected \"normal\", \"tangential\" or \"combined\""), std::string::npos);
}

TEST(ApparatusConfigToml, ValidationErrorPointsAtTheRunsValue) {
  const auto e = error_of("[grain]\nmu = 0.2\n[[run]]\nname = \"a\"\n[[run]]\nname = \"b\"\ngrain.mu = -1\n");
  EXPECT_EQ(e.line, 7u);
  EXPECT_EQ(e.key, "run[2].grain.mu");
  EXPECT_NE(std::string(e.what()).find("must be > 0"), std::string::npos) << e.what();
  const auto top = error_of("[normal]\nmax_force_N = -1\n[[run]]\nname = \"a\"\n");
  EXPECT_EQ(top.line, 2u);
  EXPECT_EQ(top.key, "normal.max_force_N");
}

TEST(ApparatusConfigToml, SyntaxErrorAndDuplicateNames) {
  const auto e = error_of("seed = = 3\n");
  EXPECT_EQ(e.line, 1u);
  const auto d = error_of("[[run]]\nname = \"x\"\n[[run]]\nname = \"x\"\n");
  EXPECT_EQ(d.line, 3u);
  EXPECT_NE(std::string(d.what()).find("x.csv"), std::string::npos);
}
