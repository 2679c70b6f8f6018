// One test per class of bad input: each rejection is one line naming file, line and
// column and saying what was expected.
#include <gtest/gtest.h>

#include "data_formats/log/log_reader.hpp"

using namespace graincal;

namespace {

const std::string kHeader = "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N\n";

struct Rejection {
  std::size_t line, column;
  std::string what;
};

Rejection reject(const std::string& text, const ReadOptions& options = {}) {
  try {
    parse_apparatus_log(text, "bad.csv", options);
  } catch (const LogReadError& e) {
    EXPECT_EQ(e.file, "bad.csv");
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << "message is not one line: " << what;
    EXPECT_EQ(what.rfind("bad.csv:" + std::to_string(e.line) + ":" + std::to_string(e.column) + ": ", 0), 0u) << what;
    EXPECT_NE(what.find("expected"), std::string::npos) << what;
    return {e.line, e.column, what};
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return {};
}

bool says(const Rejection& r, const std::string& part) { return r.what.find(part) != std::string::npos; }

}  // namespace

TEST(LogBadInput, HeaderWithoutForceOrDisplacement) {
  const auto r = reject("# test: normal\ntime_s,temperature_C,humidity\n0,20,50\n");
  EXPECT_EQ(r.line, 2u);
  EXPECT_EQ(r.column, 1u);
  EXPECT_TRUE(says(r, "no recognisable force or displacement column")) << r.what;
  const auto only_force = reject("time_s,normal_force_N\n0,1\n");
  EXPECT_TRUE(says(only_force, "no recognisable displacement column")) << only_force.what;
}

TEST(LogBadInput, UnknownUnit) {
  const auto r = reject("Time (s),Vertical Displacement [mm],Vertical Load (lbf)\n0,0,0\n");
  EXPECT_EQ(r.line, 1u);
  EXPECT_EQ(r.column, 37u);  // where "Vertical Load (lbf)" starts
  EXPECT_TRUE(says(r, "unit 'lbf'")) << r.what;
  EXPECT_TRUE(says(r, "N, mN, kN")) << r.what;
}

TEST(LogBadInput, FieldNotANumber) {
  const auto r = reject(kHeader + "0,0,0,0,0\n0.5,0.05,abc,0,0\n");
  EXPECT_EQ(r.line, 3u);
  EXPECT_EQ(r.column, 10u);
  EXPECT_TRUE(says(r, "'abc'")) << r.what;
  EXPECT_TRUE(says(r, "not a number")) << r.what;
  const auto empty = reject(kHeader + "0,0,,0,0\n");
  EXPECT_TRUE(says(empty, "empty")) << empty.what;
  // A decimal comma is only a decimal point with a semicolon delimiter.
  const auto tab = reject("time_s\tnormal_disp_um\tnormal_force_N\n0\t0,5\t0\n");
  EXPECT_EQ(tab.column, 3u);
}

TEST(LogBadInput, RowWithTooFewFields) {
  const auto r = reject(kHeader + "0,0,0,0,0\n0.5,0.05,0.01\n");
  EXPECT_EQ(r.line, 3u);
  EXPECT_EQ(r.column, 14u);  // just past the end of "0.5,0.05,0.01"
  EXPECT_TRUE(says(r, "row has 3 fields; expected at least 5")) << r.what;
}

TEST(LogBadInput, NanAndInfinity) {
  const auto nan = reject(kHeader + "0,0,0,0,0\n0.5,nan,0,0,0\n");
  EXPECT_EQ(nan.line, 3u);
  EXPECT_EQ(nan.column, 5u);
  EXPECT_TRUE(says(nan, "NaN")) << nan.what;
  const auto inf = reject(kHeader + "0,0,-inf,0,0\n");
  EXPECT_TRUE(says(inf, "infinite")) << inf.what;
  const auto overflow = reject(kHeader + "0,0,1e999,0,0\n");
  EXPECT_TRUE(says(overflow, "finite")) << overflow.what;
}

TEST(LogBadInput, TimeRunningBackwards) {
  const auto r = reject(kHeader + "0,0,0,0,0\n1,0,0,0,0\n0.5,0,0,0,0\n");
  EXPECT_EQ(r.line, 4u);
  EXPECT_EQ(r.column, 1u);
  EXPECT_TRUE(says(r, "earlier than the time on line 3")) << r.what;
}

TEST(LogBadInput, RadiusZeroNegativeOrNotANumber) {
  const auto zero = reject("# radius1_mm: 0\n# radius2_mm: 0.5\n" + kHeader + "0,0,0,0,0\n");
  EXPECT_EQ(zero.line, 1u);
  EXPECT_EQ(zero.column, 15u);  // the value after "# radius1_mm: "
  EXPECT_TRUE(says(zero, "positive grain radius")) << zero.what;
  const auto negative = reject("# radius1_mm: 0.5\n# radius2_mm: -0.3\n" + kHeader + "0,0,0,0,0\n");
  EXPECT_EQ(negative.line, 2u);
  const auto text = reject("# radius1_mm: big\n" + kHeader + "0,0,0,0,0\n");
  EXPECT_TRUE(says(text, "expected a number")) << text.what;
  ReadOptions cli;
  cli.metadata["radius2_mm"] = "-1";
  const auto from_cli = reject(kHeader + "0,0,0,0,0\n", cli);
  EXPECT_EQ(from_cli.line, 0u);
}

TEST(LogBadInput, RadiusMissingIsRejectedByRequireRadii) {
  // Documented choice: reading succeeds (inspect can show it), fitting calls require_radii.
  const ApparatusLog log = parse_apparatus_log("# radius1_mm: 0.5\n" + kHeader + "0,0,0,0,0\n", "bad.csv");
  try {
    require_radii(log);
    FAIL();
  } catch (const LogReadError& e) {
    EXPECT_EQ(e.line, 2u);
    EXPECT_NE(std::string(e.what()).find("radius2_mm is missing"), std::string::npos) << e.what();
  }
}

TEST(LogBadInput, OtherRejections) {
  EXPECT_TRUE(says(reject("# only metadata\n\n"), "before a column header"));
  EXPECT_TRUE(says(reject(kHeader), "no data rows"));
  EXPECT_TRUE(says(reject("# test: sideways\n" + kHeader + "0,0,0,0,0\n"), "normal, tangential or combined"));
  EXPECT_TRUE(says(reject("time_s,normal_disp_um,normal_force_N,phase\n0,0,0,squash\n"), "phase 'squash'"));
  EXPECT_TRUE(says(reject("time_s,dn [um],Fn [N],normal_force_N\n0,0,0,0\n"), "second normal_force"));
  ReadOptions enc;
  enc.encoding = "ebcdic";
  EXPECT_TRUE(says(reject(kHeader + "0,0,0,0,0\n", enc), "utf-8 or latin1"));
}
