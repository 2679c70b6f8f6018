// The DEM parameter file: schema round trip (bit-exact), defaults, and every class of bad
// file rejected with the file, the line of the offending key and what was expected.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "data_formats/params/dem_params.hpp"

namespace graincal::formats {
namespace {

// A valid minimal file; line numbers below refer to it (1-based).
const std::vector<std::string> kBase = {
    "format = \"graincal-dem-params\"",  // 1
    "version = 1",                       // 2
    "[material]",                        // 3
    "E_Pa = 6.2e10",                     // 4
    "poisson = 0.12",                    // 5
    "density_kg_m3 = 2650.0",            // 6
    "[friction]",                        // 7
    "mu = 0.21",                         // 8
    "[tangential]",                      // 9
    "law = \"mindlin\"",                 // 10
    "kt_ratio = 0.2",                    // 11
    "[damping]",                         // 12
    "restitution = 0.5",                 // 13
};

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

// The base with line `line` (1-based) replaced.
std::string with_line(int line, const std::string& text) {
  auto lines = kBase;
  lines[static_cast<std::size_t>(line - 1)] = text;
  return join(lines);
}

struct Rejection {
  int line;
  std::string key, message;
};

Rejection reject(const std::string& text) {
  try {
    parse_dem_params(text, "bad.toml");
  } catch (const DemParamsError& e) {
    return {e.line(), e.key(), e.what()};
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return {};
}

TEST(ParamsFile, MinimalFileReadsWithDefaults) {
  const DemParams p = parse_dem_params(join(kBase), "ok.toml");
  EXPECT_EQ(p.E.kind, ModulusDistribution::Kind::fixed);
  EXPECT_DOUBLE_EQ(p.E.mean_Pa, 6.2e10);
  EXPECT_DOUBLE_EQ(p.poisson, 0.12);
  EXPECT_DOUBLE_EQ(p.density_kg_m3, 2650.0);
  EXPECT_DOUBLE_EQ(p.mu, 0.21);
  EXPECT_FALSE(p.mu_prep.has_value());
  EXPECT_DOUBLE_EQ(p.tangential.kt_ratio, 0.2);
  EXPECT_DOUBLE_EQ(p.damping.restitution, 0.5);
  EXPECT_DOUBLE_EQ(p.damping.local, 0.0);
  EXPECT_FALSE(p.roughness.has_value());
}

TEST(ParamsFile, RoundTripIsBitExact) {
  DemParams p;
  p.E.kind = ModulusDistribution::Kind::lognormal;
  p.E.mean_Pa = 6.5666666666666671e10;
  p.E.std_Pa = 1.3e10 / 3.0;
  p.E.min_Pa = 0.1 * p.E.mean_Pa;
  p.E.max_Pa = 1.1e11 + 1.0 / 3.0;
  p.E.seed = 42;
  p.poisson = 0.12;
  p.density_kg_m3 = 2650.0;
  p.mu = 0.21000000000000002;
  p.mu_prep = 0.0;
  p.tangential.kt_ratio = 0.19999999999999998;
  p.roughness = RoughnessParams{"asperity_layer", 4.1666666666666665e-07, 0.1};
  p.damping = {0.7, 0.05, 0.9};
  RangeSummary r;
  r.n = 3;
  r.mean = 1.0 / 3.0;
  r.std = 0.1;
  r.ci95 = std::array<double, 2>{0.1, 0.5};
  p.ranges["kt_ratio"] = r;
  p.provenance.tool_version = "1.2.3";
  p.provenance.command = "graincal params \"a b\".json --out p.toml";
  p.provenance.notes = {"a note with \"quotes\" and a \\ backslash"};
  ProvenanceInput in;
  in.file = "fits/LBS-N01.fit.json";
  in.sha256 = "ab";
  in.kind = "fit";
  in.test = "normal";
  in.log_file = "LBS-N01.csv";
  in.log_sha256 = "cd";
  in.parameters["E_Pa"] = FitValue{6.2e10, 1.1e9, {6.0e10, 6.4e10}, "Pa"};
  p.provenance.inputs.push_back(in);

  const std::string text = format_dem_params(p);
  const DemParams q = parse_dem_params(text, "roundtrip.toml");
  EXPECT_EQ(q.E.kind, p.E.kind);
  EXPECT_EQ(q.E.mean_Pa, p.E.mean_Pa);
  EXPECT_EQ(q.E.std_Pa, p.E.std_Pa);
  EXPECT_EQ(q.E.min_Pa, p.E.min_Pa);
  EXPECT_EQ(q.E.max_Pa, p.E.max_Pa);
  EXPECT_EQ(q.E.seed, 42u);
  EXPECT_EQ(q.mu, p.mu);
  ASSERT_TRUE(q.mu_prep.has_value());
  EXPECT_EQ(*q.mu_prep, 0.0);
  EXPECT_EQ(q.tangential.kt_ratio, p.tangential.kt_ratio);
  ASSERT_TRUE(q.roughness.has_value());
  EXPECT_EQ(q.roughness->plastic_offset_m, p.roughness->plastic_offset_m);
  EXPECT_EQ(*q.roughness->soft_start_force_N, 0.1);
  EXPECT_EQ(q.damping.local, 0.05);
  EXPECT_EQ(q.damping.tangential_ratio, 0.9);
  EXPECT_EQ(q.ranges.at("kt_ratio").mean, 1.0 / 3.0);
  EXPECT_EQ((*q.ranges.at("kt_ratio").ci95)[1], 0.5);
  EXPECT_EQ(q.provenance.command, p.provenance.command);
  EXPECT_EQ(q.provenance.notes, p.provenance.notes);
  ASSERT_EQ(q.provenance.inputs.size(), 1u);
  EXPECT_EQ(q.provenance.inputs[0].parameters.at("E_Pa").ci95[1], 6.4e10);
  EXPECT_EQ(q.provenance.inputs[0].parameters.at("E_Pa").unit, "Pa");
  // Writing what was read gives the same bytes.
  EXPECT_EQ(format_dem_params(q), text);
}

TEST(ParamsFile, DistributionTable) {
  auto lines = kBase;
  lines[3] = "[material.E_Pa]\ndistribution = \"normal\"\nmean = 6e10\nstd = 1e10\nmin = 3e10\nseed = 7";
  // material keys after line 4 now sit in the E_Pa sub-table: move them before it.
  lines[3] = "poisson = 0.12\ndensity_kg_m3 = 2650.0\n" + lines[3];
  lines[4] = lines[5] = "";
  const DemParams p = parse_dem_params(join(lines), "dist.toml");
  EXPECT_EQ(p.E.kind, ModulusDistribution::Kind::normal);
  EXPECT_EQ(p.E.std_Pa, 1e10);
  EXPECT_EQ(p.E.min_Pa, 3e10);
  EXPECT_TRUE(std::isinf(p.E.max_Pa));
  EXPECT_EQ(p.E.seed, 7u);
}

TEST(ParamsFile, UnknownKeyNamesItsLine) {
  const Rejection r = reject(with_line(8, "mu = 0.21\nmu_static = 0.3"));
  EXPECT_EQ(r.line, 9);
  EXPECT_EQ(r.key, "friction.mu_static");
  EXPECT_NE(r.message.find("unknown key"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("bad.toml:9:"), std::string::npos) << r.message;
}

TEST(ParamsFile, KeyWithoutUnitIsRejected) {
  const Rejection r = reject(with_line(4, "E = 6.2e10"));
  EXPECT_EQ(r.line, 4);
  EXPECT_EQ(r.key, "material.E");
  EXPECT_NE(r.message.find("no unit"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("E_Pa"), std::string::npos) << r.message;
  const Rejection d = reject(with_line(6, "density = 2650.0"));
  EXPECT_EQ(d.line, 6);
  EXPECT_NE(d.message.find("density_kg_m3"), std::string::npos) << d.message;
}

TEST(ParamsFile, KeyWithAnotherUnitIsRejected) {
  const Rejection r = reject(with_line(4, "E_GPa = 62"));
  EXPECT_EQ(r.line, 4);
  EXPECT_NE(r.message.find("unit not accepted"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("E_Pa"), std::string::npos) << r.message;
}

TEST(ParamsFile, ValuesOutsideTheirPhysicalRange) {
  struct Case {
    int line;
    std::string text, key;
  };
  const std::vector<Case> cases = {
      {4, "E_Pa = 0.0", "material.E_Pa"},           {4, "E_Pa = -5e10", "material.E_Pa"},
      {5, "poisson = 0.5", "material.poisson"},     {5, "poisson = -1.0", "material.poisson"},
      {6, "density_kg_m3 = 0", "material.density_kg_m3"}, {8, "mu = -0.1", "friction.mu"},
      {11, "kt_ratio = 0", "tangential.kt_ratio"},  {13, "restitution = 0", "damping.restitution"},
      {13, "restitution = 1.2", "damping.restitution"},
  };
  for (const auto& c : cases) {
    const Rejection r = reject(with_line(c.line, c.text));
    EXPECT_EQ(r.line, c.line) << c.text;
    EXPECT_EQ(r.key, c.key) << c.text;
    EXPECT_NE(r.message.find("outside its physical range"), std::string::npos) << r.message;
  }
  // Edges that are physical pass.
  EXPECT_NO_THROW(parse_dem_params(with_line(5, "poisson = -0.99"), "ok.toml"));
  EXPECT_NO_THROW(parse_dem_params(with_line(8, "mu = 0"), "ok.toml"));
  EXPECT_NO_THROW(parse_dem_params(with_line(13, "restitution = 1.0"), "ok.toml"));
}

TEST(ParamsFile, WrongTypesAndUnknownNames) {
  Rejection r = reject(with_line(8, "mu = \"0.2\""));
  EXPECT_EQ(r.line, 8);
  EXPECT_NE(r.message.find("must be a number"), std::string::npos) << r.message;
  r = reject(with_line(8, "mu = true"));
  EXPECT_EQ(r.line, 8);
  r = reject(with_line(10, "law = \"hooke\""));
  EXPECT_EQ(r.line, 10);
  EXPECT_NE(r.message.find("mindlin"), std::string::npos) << r.message;
  r = reject(with_line(2, "version = 2"));
  EXPECT_EQ(r.line, 2);
}

TEST(ParamsFile, MissingRequiredKeyNamesItsTable) {
  const Rejection r = reject(with_line(4, ""));
  EXPECT_EQ(r.line, 3);  // the [material] header
  EXPECT_EQ(r.key, "material.E_Pa");
  EXPECT_NE(r.message.find("missing"), std::string::npos) << r.message;
}

TEST(ParamsFile, SyntaxErrorNamesItsLine) {
  const Rejection r = reject(with_line(11, "kt_ratio = = 0.2"));
  EXPECT_EQ(r.line, 11);
  EXPECT_NE(r.message.find("TOML syntax"), std::string::npos) << r.message;
}

TEST(ParamsFile, RoughnessNeedsItsOffset) {
  auto text = join(kBase) + "[roughness]\nmodel = \"asperity_layer\"\nplastic_offset = 4e-7\n";
  Rejection r = reject(text);
  EXPECT_EQ(r.line, 16);
  EXPECT_NE(r.message.find("plastic_offset_m"), std::string::npos) << r.message;
  text = join(kBase) + "[roughness]\nmodel = \"asperity_layer\"\nplastic_offset_m = -4e-7\n";
  r = reject(text);
  EXPECT_EQ(r.line, 16);
}

TEST(ParamsFile, NormalLawDefaultsToHertz) {
  const DemParams p = parse_dem_params(join(kBase), "ok.toml");
  EXPECT_EQ(p.normal.law, "hertz");
  // a file without [normal] is written without it (older readers keep working)
  EXPECT_EQ(format_dem_params(p).find("[normal]"), std::string::npos);
}

TEST(ParamsFile, RoughHertzNormalLawRoundTrips) {
  const std::string text =
      join(kBase) + "[normal]\nlaw = \"rough_hertz\"\nroughness_m = 4.5e-7\nroughness_force_N = 0.25\n";
  const DemParams p = parse_dem_params(text, "rough.toml");
  EXPECT_EQ(p.normal.law, "rough_hertz");
  EXPECT_EQ(p.normal.roughness_m, 4.5e-7);
  EXPECT_EQ(p.normal.roughness_force_N, 0.25);
  const DemParams q = parse_dem_params(format_dem_params(p), "again.toml");
  EXPECT_EQ(q.normal.law, "rough_hertz");
  EXPECT_EQ(q.normal.roughness_m, p.normal.roughness_m);
  EXPECT_EQ(q.normal.roughness_force_N, p.normal.roughness_force_N);
}

TEST(ParamsFile, NormalLawIsValidated) {
  const std::string base = join(kBase) + "[normal]\n";  // [normal] on line 14
  // unknown law, on its line
  Rejection r = reject(base + "law = \"jkr\"\n");
  EXPECT_EQ(r.line, 15);
  EXPECT_EQ(r.key, "normal.law");
  EXPECT_NE(r.message.find("rough_hertz"), std::string::npos) << r.message;
  // rough_hertz needs both of its parameters
  r = reject(base + "law = \"rough_hertz\"\nroughness_m = 4e-7\n");
  EXPECT_EQ(r.key, "normal.roughness_force_N");
  EXPECT_NE(r.message.find("missing"), std::string::npos) << r.message;
  // out of range, without a unit, or given to smooth Hertz
  r = reject(base + "law = \"rough_hertz\"\nroughness_m = -4e-7\nroughness_force_N = 0.2\n");
  EXPECT_EQ(r.line, 16);
  EXPECT_EQ(r.key, "normal.roughness_m");
  r = reject(base + "law = \"rough_hertz\"\nroughness_m = 4e-7\nroughness_force_N = 0\n");
  EXPECT_EQ(r.line, 17);
  r = reject(base + "law = \"rough_hertz\"\nroughness = 4e-7\nroughness_force_N = 0.2\n");
  EXPECT_EQ(r.line, 16);
  EXPECT_NE(r.message.find("roughness_m"), std::string::npos) << r.message;
  r = reject(base + "law = \"hertz\"\nroughness_m = 4e-7\n");
  EXPECT_EQ(r.line, 16);
  EXPECT_NE(r.message.find("rough_hertz"), std::string::npos) << r.message;
}

TEST(ParamsFile, DistributionTruncationMustBeConsistent) {
  auto lines = kBase;
  lines[3] = "[material.E_Pa]\ndistribution = \"lognormal\"\nmean = 6e10\nstd = 1e10\nmin = 8e10\nmax = 7e10";
  lines[3] = "poisson = 0.12\ndensity_kg_m3 = 2650.0\n" + lines[3];
  lines[4] = lines[5] = "";
  const Rejection r = reject(join(lines));
  EXPECT_EQ(r.line, 10);  // the min line
  EXPECT_EQ(r.key, "material.E_Pa.min");
}

TEST(ParamsFile, MissingFileIsAnError) {
  EXPECT_THROW(read_dem_params("/nonexistent/p.toml"), DemParamsError);
}

}  // namespace
}  // namespace graincal::formats

namespace graincal::formats {
namespace {

// linear_hertz (lib/laws/linear_hertz.hpp) is read and written through its registry row:
// nothing in the reader names it.
TEST(ParamsFile, LinearHertzNormalLawRoundTrips) {
  const std::string text = join(kBase) + "[normal]\nlaw = \"linear_hertz\"\nlinear_limit_force_N = 0.15\n";
  const DemParams p = parse_dem_params(text, "linear.toml");
  EXPECT_EQ(p.normal.law, "linear_hertz");
  EXPECT_EQ(p.normal.parameters.at("linear_limit_force_N"), 0.15);
  EXPECT_TRUE(p.warnings.empty());
  const std::string written = format_dem_params(p);
  EXPECT_NE(written.find("linear_limit_force_N = 0.14999999999999999"), std::string::npos) << written;
  const DemParams q = parse_dem_params(written, "again.toml");
  EXPECT_EQ(q.normal.law, "linear_hertz");
  EXPECT_EQ(q.normal.parameters, p.normal.parameters);
  // one built in code: an awkward double survives the round trip bit for bit
  DemParams c = p;
  c.normal.parameters["linear_limit_force_N"] = 0.1 + 0.2;
  EXPECT_EQ(parse_dem_params(format_dem_params(c), "c.toml").normal.parameters.at("linear_limit_force_N"), 0.1 + 0.2);
  // required, inside its spec, and not a parameter of another law
  const std::string base = join(kBase) + "[normal]\n";  // [normal] on line 14
  Rejection r = reject(base + "law = \"linear_hertz\"\n");
  EXPECT_EQ(r.key, "normal.linear_limit_force_N");
  EXPECT_NE(r.message.find("missing"), std::string::npos) << r.message;
  r = reject(base + "law = \"linear_hertz\"\nlinear_limit_force_N = 0.0\n");
  EXPECT_EQ(r.line, 16);
  EXPECT_NE(r.message.find("outside its physical range"), std::string::npos) << r.message;
  r = reject(base + "law = \"rough_hertz\"\nroughness_m = 4e-7\nroughness_force_N = 0.2\nlinear_limit_force_N = 0.1\n");
  EXPECT_EQ(r.line, 18);
  EXPECT_NE(r.message.find("linear_hertz parameter"), std::string::npos) << r.message;
}

// Files written before the asperity layer had one name pair: [roughness] plastic_offset_m and
// soft_start_force_N are read as roughness_m and roughness_force_N, each with a warning that
// names the file, the line and the new key; what is written uses the new keys.
TEST(ParamsFile, FormerRoughnessKeysAreReadWithAWarningNamingTheNewKey) {
  const std::string text =
      join(kBase) + "[roughness]\nmodel = \"asperity_layer\"\nplastic_offset_m = 4e-7\nsoft_start_force_N = 0.1\n";
  const DemParams p = parse_dem_params(text, "old.toml");
  ASSERT_TRUE(p.roughness.has_value());
  EXPECT_EQ(p.roughness->plastic_offset_m, 4e-7);
  EXPECT_EQ(*p.roughness->soft_start_force_N, 0.1);
  ASSERT_EQ(p.warnings.size(), 2u);
  EXPECT_NE(p.warnings[0].find("old.toml:16:"), std::string::npos) << p.warnings[0];
  EXPECT_NE(p.warnings[0].find("write 'roughness_m'"), std::string::npos) << p.warnings[0];
  EXPECT_NE(p.warnings[1].find("old.toml:17:"), std::string::npos) << p.warnings[1];
  EXPECT_NE(p.warnings[1].find("write 'roughness_force_N'"), std::string::npos) << p.warnings[1];
  const std::string written = format_dem_params(p);
  EXPECT_EQ(written.find("plastic_offset_m"), std::string::npos) << written;
  EXPECT_EQ(written.find("soft_start_force_N"), std::string::npos) << written;
  const DemParams q = parse_dem_params(written, "new.toml");
  EXPECT_TRUE(q.warnings.empty());
  EXPECT_EQ(q.roughness->plastic_offset_m, 4e-7);
  EXPECT_EQ(*q.roughness->soft_start_force_N, 0.1);
  // both spellings at once: refused (which one is meant?)
  const Rejection r =
      reject(join(kBase) + "[roughness]\nmodel = \"asperity_layer\"\nplastic_offset_m = 4e-7\nroughness_m = 5e-7\n");
  EXPECT_NE(r.message.find("former name of 'roughness_m'"), std::string::npos) << r.message;
}

// E is checked against the law's spec (lib/laws/material_parameters.hpp), the same bounds
// the fits and the laws use.
TEST(ParamsFile, YoungsModulusUsesTheLawsSpec) {
  const Rejection r = reject(with_line(4, "E_Pa = 5e7"));
  EXPECT_EQ(r.line, 4);
  EXPECT_NE(r.message.find("[1e+08, 2e+12] Pa"), std::string::npos) << r.message;
  EXPECT_NO_THROW(parse_dem_params(with_line(4, "E_Pa = 1.5e12"), "ok.toml"));
}

}  // namespace
}  // namespace graincal::formats
