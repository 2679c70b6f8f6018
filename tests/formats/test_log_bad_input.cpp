// One test per class of bad input: each rejection is one line naming file, line and
// column and saying what was expected.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <chrono>
#include <filesystem>

#include "data_formats/log/log_reader.hpp"
#include "tests/formats/log_test_files.hpp"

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

// Issues 16 and 18: input a hostile user found accepted, misread or badly reported.

namespace {

// The rejection of a file read from disk (read_apparatus_log), for the checks made there.
Rejection reject_file(const std::filesystem::path& path, const ReadOptions& options = {}) {
  try {
    read_apparatus_log(path, options);
  } catch (const LogReadError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(path.string() + ":" + std::to_string(e.line) + ":" + std::to_string(e.column) + ": ", 0), 0u)
        << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find("expected"), std::string::npos) << what;
    return {e.line, e.column, what};
  }
  ADD_FAILURE() << "accepted: " << path;
  return {};
}

std::string utf16le(const std::string& ascii) {
  std::string out;
  for (char c : ascii) out += std::string{c, '\0'};
  return out;
}

long peak_rss_kib() {
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

}  // namespace

TEST(LogBadInput, RowWithMoreFieldsThanTheHeader) {
  // `3,5` meant as 3.5 under a comma delimiter: the row's values would shift by one column.
  const auto r = reject(kHeader + "0,0,0,0,0\n350,3.51,3,5,0,0\n");
  EXPECT_EQ(r.line, 3u);
  EXPECT_EQ(r.column, 16u);  // the sixth field
  EXPECT_TRUE(says(r, "field 6 '0' is beyond the 5 columns of the header on line 1")) << r.what;
  EXPECT_TRUE(says(r, "decimal comma")) << r.what;
  // The same on the general path (a field with blanks) and on the first row.
  EXPECT_EQ(reject(kHeader + " 0, 0, 0, 0, 0, 7\n").column, 17u);
  // Beyond unmapped header columns and header-trailing empty columns alike.
  const auto unmapped = reject("time_s,normal_disp_um,normal_force_N,note,,\n0,0,0,x,,9\n");
  EXPECT_EQ(unmapped.column, 10u);
  EXPECT_TRUE(says(unmapped, "field 6 '9' is beyond the 4 columns")) << unmapped.what;
  // Trailing empty fields (a trailing delimiter) stay accepted, as do unmapped columns.
  EXPECT_EQ(parse_apparatus_log(kHeader + "0,0,0,0,0,\n1,1,1,1,1, ,\"\"\n", "ok.csv").rows(), 2u);
  EXPECT_EQ(parse_apparatus_log("time_s,normal_disp_um,normal_force_N,note\n0,0,0,x\n", "ok.csv").rows(), 1u);
}

TEST(LogBadInput, UnknownUnitSuffixOnARecognisedQuantity) {
  const auto r = reject("time_s,normal_disp_um,normal_force_furlongs,tangential_disp_um,tangential_force_N\n"
                        "0,0,1,0,0\n");
  EXPECT_EQ(r.line, 1u);
  EXPECT_EQ(r.column, 23u);  // where normal_force_furlongs starts
  EXPECT_TRUE(says(r, "unit 'furlongs' of column 'normal_force_furlongs' is not known")) << r.what;
  EXPECT_TRUE(says(r, "N, mN, kN, uN")) << r.what;
  // A column that only looks like one is ignored when another column gives the quantity.
  EXPECT_EQ(parse_apparatus_log("time_s,time_stamp,normal_disp_um,normal_force_N\n0,x,0,0\n", "ok.csv").rows(), 1u);
}

TEST(LogBadInput, RequiredQuantityMissingIsNeverZeroFilled) {
  // `Load (lbf)` is no alias: the normal force is missing, not zero.
  const auto lbf = reject("Time (s),dn [um],Load (lbf),dt [um],Ft [N]\n0,0,1,0,0\n");
  EXPECT_EQ(lbf.line, 1u);
  EXPECT_TRUE(says(lbf, "has no normal_force column")) << lbf.what;
  EXPECT_TRUE(says(lbf, "--column normal_force=NAME:UNIT")) << lbf.what;
  const auto no_normal = reject("time_s,tangential_disp_um,tangential_force_N\n0,0,0\n");
  EXPECT_TRUE(says(no_normal, "has no normal_disp column")) << no_normal.what;
  const auto half_arm = reject("time_s,normal_disp_um,normal_force_N,tangential_force_N\n0,0,0,0\n");
  EXPECT_TRUE(says(half_arm, "has no tangential_disp column (it has tangential_force)")) << half_arm.what;
  const auto shear = reject("# test: tangential\ntime_s,normal_disp_um,normal_force_N\n0,0,0\n");
  EXPECT_EQ(shear.line, 2u);
  EXPECT_TRUE(says(shear, "but the test is tangential (line 1 of bad.csv)")) << shear.what;
  EXPECT_TRUE(says(shear, "--column tangential_disp=NAME:UNIT")) << shear.what;
}

TEST(LogBadInput, MetadataKeyGivenTwice) {
  const auto r = reject("# radius1_mm: 0.5\n# radius2_mm: 0.4\n# radius1_mm: 0.6\n" + kHeader + "0,0,0,0,0\n");
  EXPECT_EQ(r.line, 3u);
  EXPECT_EQ(r.column, 3u);  // the key
  EXPECT_TRUE(says(r, "radius1_mm is given on line 1 and again on line 3")) << r.what;
}

TEST(LogBadInput, UnknownFormatVersion) {
  const auto r = reject("# graincal-log: 2\n" + kHeader + "0,0,0,0,0\n");
  EXPECT_EQ(r.line, 1u);
  EXPECT_EQ(r.column, 17u);  // the value
  EXPECT_TRUE(says(r, "graincal-log is '2'")) << r.what;
  EXPECT_TRUE(says(r, "expected 1")) << r.what;
  EXPECT_EQ(parse_apparatus_log("# graincal-log: 1\n" + kHeader + "0,0,0,0,0\n", "ok.csv").rows(), 1u);
}

TEST(LogBadInput, DirectoryIsNotALogFile) {
  const auto dir = test::temp_dir("bad-input-dir");
  const auto r = reject_file(dir);
  EXPECT_EQ(r.line, 0u);
  EXPECT_TRUE(says(r, "is a directory, not a log file")) << r.what;
  EXPECT_TRUE(says(reject_file(dir / "absent.csv"), "does not exist")) << r.what;
  std::filesystem::remove_all(dir);
}

TEST(LogBadInput, Utf16AndUtf32TextIsNamed) {
  const std::string canonical = "# test: normal\n" + kHeader + "0,0,0,0,0\n";
  const auto bom = reject("\xFF\xFE" + utf16le(canonical));
  EXPECT_EQ(bom.line, 1u);
  EXPECT_TRUE(says(bom, "the file is UTF-16 (little-endian) text")) << bom.what;
  EXPECT_TRUE(says(bom, "save it as UTF-8")) << bom.what;
  EXPECT_FALSE(says(bom, "\xFF")) << bom.what;
  EXPECT_TRUE(says(reject(utf16le(canonical)), "UTF-16 (little-endian)"));  // no mark, NUL-interleaved
  EXPECT_TRUE(says(reject(std::string("\xFE\xFF", 2) + '\0' + "#"), "UTF-16 (big-endian)"));
  EXPECT_TRUE(says(reject(std::string("\xFF\xFE\0\0", 4) + "#\0\0\0", ReadOptions{}), "UTF-32"));
}

TEST(LogBadInput, EchoedTextIsCut) {
  const std::string huge(10'000'000, 'x');
  const std::string ellipsis = "\xE2\x80\xA6";
  for (const std::string& text :
       {kHeader + "0,0," + huge + ",0,0\n", kHeader + "0,0,0,0,0\n" + huge + ",0,0,0,0\n",
        "time_s,normal_disp_um,normal_force_" + huge + "\n0,0,0\n", "# radius1_mm: " + huge + "\n" + kHeader,
        "time_s,normal_disp_um," + huge + "\n0,0,0\n", "time_s,normal_disp_um,normal_force_N,phase\n0,0,0," + huge}) {
    const auto r = reject(text);
    EXPECT_LT(r.what.size(), 700u) << r.what.substr(0, 700);
    EXPECT_TRUE(says(r, "xxxxxxxxxx" + ellipsis)) << r.what.substr(0, 700);
  }
}

TEST(LogBadInput, BinaryFileIsRefusedFromItsFirstBytes) {
  const auto nul = reject(kHeader + "0,0,0,0,0\n1,0" + std::string(1, '\0') + ",0,0,0\n");
  EXPECT_EQ(nul.line, 3u);
  EXPECT_EQ(nul.column, 4u);
  EXPECT_TRUE(says(nul, "the file is binary")) << nul.what;
  // A 2 GB sparse file of NULs: refused at once, without reading (or holding) it.
  const auto dir = test::temp_dir("bad-input-binary");
  const auto sparse = dir / "sparse.csv";
  test::write_file(sparse, "");
  std::filesystem::resize_file(sparse, std::uintmax_t(2) << 30);
  const auto start = std::chrono::steady_clock::now();
  const auto r = reject_file(sparse);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0);
  EXPECT_EQ(r.line, 1u);
  EXPECT_TRUE(says(r, "NUL byte at offset 0: the file is binary")) << r.what;
  EXPECT_LT(peak_rss_kib(), 256L * 1024) << "peak memory in KiB";
  // Text at the start but over the size bound: refused before the rest is read.
  const auto big = dir / "big.csv";
  std::string rows = kHeader;
  for (int i = 0; i < 8000; ++i) rows += "0,0,0,0,0\n";  // text through the first 64 KiB
  test::write_file(big, rows);
  std::filesystem::resize_file(big, std::uintmax_t(3) << 29);  // 1.5 GiB
  EXPECT_TRUE(says(reject_file(big), "is 1536 MiB; expected a log of at most 1024 MiB"));
  EXPECT_LT(peak_rss_kib(), 256L * 1024) << "peak memory in KiB";
  std::filesystem::remove_all(dir);
}
