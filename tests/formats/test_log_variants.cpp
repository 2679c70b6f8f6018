// Every variant the bench writes reads to the same SI numbers as the canonical form;
// the foreign Hysitron export reads when its columns are mapped and is rejected with
// the options to pass when they are not.
#include <gtest/gtest.h>

#include <cmath>

#include "data_formats/log/log_reader.hpp"
#include "tests/formats/log_test_files.hpp"
#include "tests/test_data.hpp"

using namespace graincal;

namespace {

// One small run: time s, normal disp um, normal force N, tangential disp um, force N.
struct Row {
  double t, dn, fn, dt, ft;
};
const Row kRows[] = {{0.0, 0.000, 0.00, 0.00, 0.00},
                     {0.5, 0.052, 0.02, 0.01, 0.00},
                     {1.0, 0.104, 0.14, 0.02, -0.04},
                     {1.5, 0.156, 0.38, 0.03, 0.06}};

std::string fixed(double value, double scale, bool decimal_comma = false) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.15g", value * scale);
  std::string s = buffer;
  if (decimal_comma)
    for (char& c : s)
      if (c == '.') c = ',';
  return s;
}

void expect_same_rows(const ApparatusLog& log) {
  ASSERT_EQ(log.rows(), std::size(kRows));
  for (std::size_t i = 0; i < log.rows(); ++i) {
    EXPECT_NEAR(log.time_s[i], kRows[i].t, 1e-12) << i;
    EXPECT_NEAR(log.normal_disp_m[i], kRows[i].dn * 1e-6, 1e-15) << i;
    EXPECT_NEAR(log.normal_force_N[i], kRows[i].fn, 1e-12) << i;
    EXPECT_NEAR(log.tangential_disp_m[i], kRows[i].dt * 1e-6, 1e-15) << i;
    EXPECT_NEAR(log.tangential_force_N[i], kRows[i].ft, 1e-12) << i;
  }
}

// Writes kRows with a header and per-column scale (value in file = SI-ish value * scale).
std::string table(const std::string& header, char delimiter, const double scale[5], bool decimal_comma,
                  const std::string& eol = "\n") {
  std::string out = header + eol;
  for (const Row& r : kRows) {
    const double v[5] = {r.t, r.dn, r.fn, r.dt, r.ft};
    for (int k = 0; k < 5; ++k) {
      if (k) out += delimiter;
      out += fixed(v[k], scale[k], decimal_comma);
    }
    out += eol;
  }
  return out;
}

}  // namespace

TEST(LogVariants, CanonicalCommaSeparated) {
  const double s[5] = {1, 1, 1, 1, 1};
  expect_same_rows(parse_apparatus_log(
      table("time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N", ',', s, false), "c.csv"));
}

TEST(LogVariants, SemicolonDecimalCommaMmMnCrlf) {
  const double s[5] = {1, 1e-3, 1e3, 1e-3, 1e3};  // um -> mm, N -> mN
  expect_same_rows(parse_apparatus_log(
      table("Time (s);Vertical Displacement [mm];Vertical Load (mN);Horizontal Displacement [mm];Horizontal Load (mN)",
            ';', s, true, "\r\n"),
      "semi.csv"));
}

TEST(LogVariants, TabMsNmKnAndShortNames) {
  const double s[5] = {1e3, 1e3, 1e-3, 1e3, 1e-3};  // s -> ms, um -> nm, N -> kN
  expect_same_rows(parse_apparatus_log(table("Time [ms]\tdn [nm]\tFn [kN]\tdt [nm]\tFt [kN]", '\t', s, false), "tab.txt"));
}

TEST(LogVariants, MicroSignMetresMinutesAndUnitlessFtDt) {
  // µ as UTF-8 micro sign (C2 B5); `Ft`, `dt` without a unit take the canonical N and um.
  const double s[5] = {1.0 / 60.0, 1, 1e-6 * 1e6, 1, 1};
  std::string header = "Time (min),dn [\xC2\xB5m],Fn [N],dt,Ft";
  const ApparatusLog log = parse_apparatus_log(table(header, ',', s, false), "mu.csv");
  expect_same_rows(log);
  const double m[5] = {1, 1e-6, 1, 1e-6, 1};
  expect_same_rows(parse_apparatus_log(table("t (s),Normal Displacement (m),Normal Force (N),"
                                             "Tangential Displacement (m),Tangential Force (N)",
                                             ',', m, false),
                                       "m.csv"));
}

TEST(LogVariants, BomBlankLinesCommentsTrailingEmptyColumnsCaseBlind) {
  std::string text = "\xEF\xBB\xBF# test: normal\n\n# a plain comment without colon\n";
  text += "TIME_S,Normal_Disp_UM,NORMAL_FORCE_N,tangential_disp_um,Tangential_Force_N,,\n";
  int i = 0;
  for (const Row& r : kRows) {
    if (i++ == 2) text += "\n# comment between rows: ignored\n   \n";
    text += fixed(r.t, 1) + "," + fixed(r.dn, 1) + "," + fixed(r.fn, 1) + "," + fixed(r.dt, 1) + "," + fixed(r.ft, 1) + ",,\n";
  }
  expect_same_rows(parse_apparatus_log(text, "bom.csv"));
}

TEST(LogVariants, BenchVariantsAgreeOnUnits) {
  // LBS-N02: semicolon, decimal comma, mm and mN, CRLF. First rows "0;1e-05;0;0;0" and "0,5;2e-05;...".
  const ApparatusLog n02 = read_apparatus_log(test::bench_dir() / "LBS-N02.csv");
  ASSERT_GT(n02.rows(), 2000u);
  EXPECT_DOUBLE_EQ(n02.time_s[1], 0.5);
  EXPECT_NEAR(n02.normal_disp_m[0], 1e-8, 1e-20);
  double peak = 0;
  for (double f : n02.normal_force_N) peak = std::max(peak, f);
  EXPECT_NEAR(peak, 10.0, 0.1);  // truth.json max_force_N, written in mN
  // LBS-N03: tab separated; its metadata in the sidecar.
  const ApparatusLog n03 = read_apparatus_log(test::bench_dir() / "LBS-N03.csv");
  peak = 0;
  for (double f : n03.normal_force_N) peak = std::max(peak, f);
  EXPECT_NEAR(peak, 7.0, 0.1);
}

TEST(LogVariants, PhaseColumnGivesPhasesAndShearLegDirections) {
  std::string text = "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N,phase\n";
  int row = 0;
  for (int i = 0; i < 20; ++i, ++row) text += std::to_string(row) + "," + std::to_string(0.1 * i) + ",0,0,0,approach\n";
  for (int i = 0; i < 20; ++i, ++row) text += std::to_string(row) + "," + std::to_string(2 + 0.1 * i) + ",1,0,0,load\n";
  for (int i = 0; i < 60; ++i, ++row) text += std::to_string(row) + ",4,2," + std::to_string(0.5 * i) + ",0.1,shear\n";
  for (int i = 0; i < 60; ++i, ++row)
    text += std::to_string(row) + ",4,2," + std::to_string(30 - 0.5 * i) + ",-0.1,shear\n";
  const ApparatusLog log = parse_apparatus_log(text, "ph.csv");
  EXPECT_TRUE(log.phases_from_column);
  ASSERT_EQ(log.phases.size(), 4u);
  EXPECT_EQ(log.phases[0].kind, PhaseKind::approach);
  EXPECT_EQ(log.phases[1].kind, PhaseKind::load);
  EXPECT_EQ(log.phases[2].kind, PhaseKind::shear);
  EXPECT_EQ(log.phases[2].direction, 1);
  EXPECT_EQ(log.phases[3].kind, PhaseKind::shear);
  EXPECT_EQ(log.phases[3].direction, -1);
  EXPECT_NEAR(static_cast<double>(log.phases[3].begin), 100.0, 3.0);
  EXPECT_EQ(log.test, TestKind::combined);  // no test key: load and shear found
}

namespace {
// A real nanoindenter export (corpus group: skipped, saying so, without the shared folder).
const std::filesystem::path kForeign =
    graincal::test::foreign_data_dir() / "hysitron-steel" / "RobinSteel0000LC.txt";
}

TEST(CorpusLogVariants, HysitronReadsWithColumnMapping) {
  GRAINCAL_REQUIRE_FOREIGN(kForeign);
  ReadOptions options;
  options.columns = ColumnMapping{};
  options.columns->add("normal_disp=Depth:nm");
  options.columns->add("normal_force=Load:uN");
  options.columns->add("time=Time:s");
  options.skip_lines = 3;
  options.encoding = "latin1";
  options.metadata["test"] = "normal";
  const ApparatusLog log = read_apparatus_log(kForeign, options);
  EXPECT_EQ(log.rows(), 5304u);  // "Number of Points = 5304"
  EXPECT_NEAR(log.normal_disp_m[0], 0.814723e-9, 1e-18);  // first row: 0.814723 nm, 1.836146 uN
  EXPECT_NEAR(log.normal_force_N[0], 1.836146e-6, 1e-15);
  double peak = 0, lowest = 0;
  for (double f : log.normal_force_N) peak = std::max(peak, f);
  for (double d : log.normal_disp_m) lowest = std::min(lowest, d);
  EXPECT_NEAR(peak, 3000e-6, 100e-6);  // SOURCE.md: loading to 3,000 uN
  EXPECT_NEAR(lowest, -49e-9, 5e-9);   // approach from -49 nm
  // The header's "Load (µN)" (Latin-1 byte B5) gives the unit when the mapping omits it.
  ReadOptions by_header = options;
  by_header.columns = ColumnMapping{};
  by_header.columns->add("normal_disp=#1");
  by_header.columns->add("normal_force=#2");
  const ApparatusLog again = read_apparatus_log(kForeign, by_header);
  EXPECT_DOUBLE_EQ(again.normal_force_N[10], log.normal_force_N[10]);
  EXPECT_DOUBLE_EQ(again.normal_disp_m[10], log.normal_disp_m[10]);
  bool has_load = false;
  for (const Phase& p : log.phases) has_load |= p.kind == PhaseKind::load;
  EXPECT_TRUE(has_load);
}

TEST(CorpusLogVariants, HysitronWithoutMappingSaysWhichOptionsToPass) {
  GRAINCAL_REQUIRE_FOREIGN(kForeign);
  try {
    read_apparatus_log(kForeign);
    FAIL() << "a foreign export was read without a mapping";
  } catch (const LogReadError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.line, 1u);
    EXPECT_NE(what.find("--column normal_force="), std::string::npos) << what;
    EXPECT_NE(what.find("--skip-lines"), std::string::npos) << what;
    EXPECT_NE(what.find("--encoding latin1"), std::string::npos) << what;
  }
  // Skipping to the header but mapping nothing: the header is not UTF-8 and has no alias.
  ReadOptions skip;
  skip.skip_lines = 3;
  try {
    read_apparatus_log(kForeign, skip);
    FAIL();
  } catch (const LogReadError& e) {
    EXPECT_EQ(e.line, 4u);
    EXPECT_NE(std::string(e.what()).find("not UTF-8"), std::string::npos) << e.what();
  }
}

TEST(LogVariantsMapping, RejectsBadSpecs) {
  ColumnMapping m;
  EXPECT_THROW(m.add("normal_disp"), std::invalid_argument);
  EXPECT_THROW(m.add("weight=Load:N"), std::invalid_argument);
  EXPECT_THROW(m.add("normal_force=Load:lbf"), std::invalid_argument);
  EXPECT_THROW(m.add("time=#0"), std::invalid_argument);
  EXPECT_NO_THROW(m.add("time=#3:ms"));
  EXPECT_EQ(m.columns.at(LogQuantity::time).index, 3u);
}

// Two quantities on one column would give the log two copies of one signal (and, before
// this check, columns of different lengths when one of them took the plain-row parse).
TEST(LogVariantsMapping, TwoQuantitiesOnOneColumnAreRefusedNamingBoth) {
  // The shape of a Hysitron export: three preamble lines, then a tab-separated header.
  const auto file = test::write_file(test::temp_dir("mapping") / "indent.txt",
                               "Mon Apr 29 10:41:06 2019\n\nNumber of Points = 2\n"
                               "Depth (nm)\tLoad (M-5N)\tTime (s)\n"
                               "0.81\t1.83\t0.000\n0.55\t1.84\t0.005\n");
  ReadOptions options;
  options.columns = ColumnMapping{};
  options.columns->add("normal_disp=Depth:nm");
  options.columns->add("normal_force=Load:uN");
  options.columns->add("time=#2:s");  // column 2 is Load
  options.skip_lines = 3;
  options.encoding = "latin1";
  options.metadata["test"] = "normal";
  try {
    read_apparatus_log(file, options);
    FAIL() << "two quantities were read from one column";
  } catch (const LogReadError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.line, 4u);
    EXPECT_NE(what.find("normal_force"), std::string::npos) << what;
    EXPECT_NE(what.find("--column time"), std::string::npos) << what;
    EXPECT_NE(what.find("one column per quantity"), std::string::npos) << what;
  }
}
