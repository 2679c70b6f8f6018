// The canonical form, metadata precedence (command line > sidecar > file), the typed
// fields, the sidecar names and the file's SHA-256.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

#include "data_formats/hash/sha256.hpp"
#include "data_formats/log/log_reader.hpp"
#include "tests/formats/log_test_files.hpp"

using namespace graincal;
using graincal::test::bench_dir;
using graincal::test::temp_dir;
using graincal::test::write_file;

namespace {

const char* kCanonical =
    "# graincal-log: 1\n"
    "# test: normal\n"
    "# specimen: LBS-A03\n"
    "# material: quartz\n"
    "# radius1_mm: 0.612\n"
    "# radius2_mm: 0.587\n"
    "# poisson: 0.12\n"
    "# operator: J. Doe\n"
    "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N\n"
    "0.0,0.000,0.01,0.000,0.00\n"
    "0.5,0.052,0.01,0.000,0.00\n"
    "1.0,0.104,0.03,0.010,-0.02\n";

}  // namespace

TEST(LogReaderSha256, MatchesFipsVectors) {
  // FIPS 180-2 appendix B test vectors.
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(LogReaderCanonical, ReadsValuesInSiAndTypedMetadata) {
  const ApparatusLog log = parse_apparatus_log(kCanonical, "mem.csv");
  ASSERT_EQ(log.rows(), 3u);
  EXPECT_EQ(log.test, TestKind::normal);
  EXPECT_EQ(log.specimen, "LBS-A03");
  EXPECT_EQ(log.material, "quartz");
  ASSERT_TRUE(log.radius1_m && log.radius2_m && log.poisson);
  EXPECT_DOUBLE_EQ(*log.radius1_m, 0.612e-3);
  EXPECT_DOUBLE_EQ(*log.radius2_m, 0.587e-3);
  EXPECT_DOUBLE_EQ(*log.poisson, 0.12);
  EXPECT_EQ(log.metadata.at("operator"), "J. Doe");
  EXPECT_EQ(log.metadata.at("graincal-log"), "1");
  EXPECT_DOUBLE_EQ(log.time_s[1], 0.5);
  EXPECT_DOUBLE_EQ(log.normal_disp_m[1], 0.052e-6);
  EXPECT_DOUBLE_EQ(log.normal_force_N[2], 0.03);
  EXPECT_DOUBLE_EQ(log.tangential_disp_m[2], 0.010e-6);
  EXPECT_DOUBLE_EQ(log.tangential_force_N[2], -0.02);
  EXPECT_EQ(log.header_line, 9u);
  EXPECT_EQ(log.metadata_origin.at("radius1_mm").line, 5u);
  EXPECT_EQ(log.source_sha256, sha256_hex(kCanonical));
}

TEST(LogReaderCanonical, BenchLogMatchesTruthAndHashesExactBytes) {
  const auto path = bench_dir() / "LBS-N01.csv";
  const ApparatusLog log = read_apparatus_log(path);
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  EXPECT_EQ(log.source_sha256, sha256_hex(bytes.str()));
  EXPECT_EQ(log.rows(), 2761u);  // 2769 lines less 7 metadata and 1 header
  ASSERT_TRUE(log.radius1_m && log.radius2_m);
  EXPECT_DOUBLE_EQ(*log.radius1_m, 0.00072);  // truth.json
  EXPECT_DOUBLE_EQ(*log.radius2_m, 0.00081);
  EXPECT_FALSE(log.phases_from_column);
}

TEST(LogReaderSidecar, FindsBothSidecarNamesAndBenchN03) {
  const auto dir = temp_dir("sidecar-names");
  write_file(dir / "a.csv", "time_s,normal_disp_um,normal_force_N\n0,0,0\n1,1,1\n");
  write_file(dir / "a.meta.toml", "radius1_mm = 0.5\nradius2_mm = 0.25\n");
  EXPECT_EQ(find_sidecar(dir / "a.csv"), dir / "a.meta.toml");
  write_file(dir / "a.csv.meta.toml", "radius1_mm = 0.7\nradius2_mm = 0.8\n");
  EXPECT_EQ(find_sidecar(dir / "a.csv"), dir / "a.csv.meta.toml");  // the exact name wins
  EXPECT_DOUBLE_EQ(*read_apparatus_log(dir / "a.csv").radius1_m, 0.7e-3);

  const ApparatusLog n03 = read_apparatus_log(bench_dir() / "LBS-N03.csv");
  ASSERT_TRUE(n03.radius1_m && n03.radius2_m);
  EXPECT_DOUBLE_EQ(*n03.radius1_m, 0.00066);  // truth.json
  EXPECT_DOUBLE_EQ(*n03.radius2_m, 0.0007);
  EXPECT_EQ(n03.specimen, "LBS-N03");
  EXPECT_EQ(n03.metadata_origin.at("radius2_mm").line, 5u);  // the sidecar's line
  std::filesystem::remove_all(dir);
}

TEST(LogReaderMetadata, CommandLineBeatsSidecarBeatsFile) {
  const auto dir = temp_dir("precedence");
  write_file(dir / "p.csv",
             "# radius1_mm: 0.5\n# radius2_mm: 0.5\n# specimen: from-file\n# material: glass\n"
             "time_s,normal_disp_um,normal_force_N\n0,0,0\n1,1,1\n");
  EXPECT_DOUBLE_EQ(*read_apparatus_log(dir / "p.csv").radius1_m, 0.5e-3);
  write_file(dir / "p.meta.toml", "radius1_mm = 0.6\nspecimen = \"from-sidecar\"\n");
  ReadOptions options;
  ApparatusLog log = read_apparatus_log(dir / "p.csv", options);
  EXPECT_DOUBLE_EQ(*log.radius1_m, 0.6e-3);
  EXPECT_DOUBLE_EQ(*log.radius2_m, 0.5e-3);  // only in the file
  EXPECT_EQ(log.specimen, "from-sidecar");
  EXPECT_EQ(log.material, "glass");
  options.metadata["radius1_mm"] = "0.7";
  options.metadata["specimen"] = "from-cli";
  log = read_apparatus_log(dir / "p.csv", options);
  EXPECT_DOUBLE_EQ(*log.radius1_m, 0.7e-3);
  EXPECT_EQ(log.specimen, "from-cli");
  EXPECT_EQ(log.metadata_origin.at("specimen").line, 0u);  // the command line has no line
  options.read_sidecar = false;
  options.metadata.clear();
  EXPECT_EQ(read_apparatus_log(dir / "p.csv", options).specimen, "from-file");
  std::filesystem::remove_all(dir);
}

TEST(LogReaderMetadata, MissingRadiusReadsButRequireRadiiNamesWhere) {
  const std::string text = "# test: normal\ntime_s,normal_disp_um,normal_force_N\n0,0,0\n1,1,1\n";
  const ApparatusLog log = parse_apparatus_log(text, "nor.csv");
  EXPECT_FALSE(log.radius1_m);
  try {
    require_radii(log);
    FAIL() << "require_radii accepted a log without radii";
  } catch (const LogReadError& e) {
    EXPECT_EQ(e.file, "nor.csv");
    EXPECT_EQ(e.line, 2u);  // the header: the metadata would go before it
    EXPECT_NE(std::string(e.what()).find("radius1_mm is missing"), std::string::npos) << e.what();
  }
  ReadOptions with;
  with.metadata = {{"radius1_mm", "1"}, {"radius2_mm", "2"}};
  EXPECT_NO_THROW(require_radii(parse_apparatus_log(text, "nor.csv", with)));
}

TEST(LogReaderMetadata, TangentialSetpointAndJudgedTestKind) {
  const ApparatusLog t = read_apparatus_log(bench_dir() / "LBS-T10.csv");
  EXPECT_EQ(t.test, TestKind::tangential);
  ASSERT_TRUE(t.normal_force_setpoint_N);
  EXPECT_DOUBLE_EQ(*t.normal_force_setpoint_N, 10.0);
  // Without a `test` key the kind is judged from what the arms did.
  std::string shear = "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N\n";
  for (int i = 0; i < 200; ++i)
    shear += std::to_string(i) + ",5,2," + std::to_string(0.1 * i) + "," + std::to_string(0.001 * i) + "\n";
  EXPECT_EQ(parse_apparatus_log(shear, "s.csv").test, TestKind::tangential);
}

// Numbers: the reader's shortcut for plain decimals must give exactly the double that
// strtod (correct rounding) gives, for every form a log writes: signs, leading '+',
// many digits, 19+ digits, exponents, decimal comma in a semicolon file.
TEST(LogReaderNumbers, EveryFieldIsTheCorrectlyRoundedDouble) {
  std::mt19937_64 rng(17);
  std::vector<std::string> texts = {"0", "-0", "+7", "1.5", "-0.000001", "123456789012345678", "9007199254740993",
                                    "12345678901234567890.5", "0.1234567890123456789", "1e-3", "-2.5E+2",
                                    "4503599627370497.5", "0.30000000000000004"};
  std::uniform_int_distribution<int> digits(1, 17), point(0, 17), sign(0, 2);
  std::uniform_int_distribution<int> digit(0, 9);
  for (int i = 0; i < 3000; ++i) {
    std::string t = sign(rng) == 0 ? "-" : "";
    const int n = digits(rng), at = point(rng);
    for (int k = 0; k < n; ++k) {
      if (k == at && k > 0) t += '.';
      t += char('0' + digit(rng));
    }
    texts.push_back(t);
  }
  for (const bool comma : {false, true}) {
    std::string file = "# test: normal\n" + std::string(comma ? "time_s;normal_disp_um;normal_force_N\n"
                                                              : "time_s,normal_disp_um,normal_force_N\n");
    for (std::size_t i = 0; i < texts.size(); ++i) {
      std::string v = texts[i];
      if (comma)
        for (char& c : v)
          if (c == '.') c = ',';
      file += std::to_string(i) + (comma ? ";0;" : ",0,") + v + "\n";
    }
    ReadOptions options;
    options.infer_phases = false;
    const ApparatusLog log = parse_apparatus_log(file, "numbers.csv", options);
    ASSERT_EQ(log.rows(), texts.size());
    for (std::size_t i = 0; i < texts.size(); ++i) {
      const double expected = std::strtod(texts[i].c_str(), nullptr);
      EXPECT_EQ(std::bit_cast<std::uint64_t>(log.normal_force_N[i]), std::bit_cast<std::uint64_t>(expected))
          << texts[i] << (comma ? " (decimal comma)" : "");
    }
  }
}

// Plain rows are parsed in one pass straight from the buffer; every other row (spaces,
// quotes, '+', exponents, short rows, a time that runs backwards) goes through the general
// field splitter. Both must give the same doubles, the same line numbers in messages, and
// treat CRLF, extra columns and columns the reader does not need alike.
TEST(LogReaderNumbers, PlainRowPathAgreesWithGeneralPathAndKeepsLineNumbers) {
  std::mt19937_64 rng(23);
  std::uniform_int_distribution<int> value(-99999, 99999);
  std::vector<std::array<std::string, 3>> rows;
  for (int i = 0; i < 400; ++i)
    rows.push_back({std::to_string(i) + "." + std::to_string(i % 7), std::to_string(value(rng)) + ".0" +
                                                                         std::to_string(i % 10),
                    std::to_string(value(rng) / 1000.0)});
  // `note`: a header column the reader does not need, so rows may leave it out.
  const std::string header = "time_s,normal_disp_um,extra,normal_force_N,note\n";
  std::string plain = header, general = header;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    // plain: CRLF on odd rows, the trailing unread column on every third
    plain += r[0] + "," + r[1] + ",x y," + r[2] + (i % 3 == 0 ? ",tail" : "") + (i % 2 ? "\r\n" : "\n");
    // general: a space after each delimiter, quotes, a leading '+' where positive
    const std::string force = r[2][0] == '-' ? r[2] : "+" + r[2];
    general += r[0] + ", \"" + r[1] + "\", x y , " + force + "\n";
  }
  ReadOptions options;
  options.infer_phases = false;
  const ApparatusLog a = parse_apparatus_log(plain, "plain.csv", options);
  const ApparatusLog b = parse_apparatus_log(general, "general.csv", options);
  ASSERT_EQ(a.rows(), rows.size());
  ASSERT_EQ(b.rows(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.time_s[i]), std::bit_cast<std::uint64_t>(b.time_s[i])) << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.normal_disp_m[i]), std::bit_cast<std::uint64_t>(b.normal_disp_m[i])) << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.normal_force_N[i]), std::bit_cast<std::uint64_t>(b.normal_force_N[i])) << i;
    EXPECT_EQ(a.normal_disp_m[i], std::strtod(rows[i][1].c_str(), nullptr) * 1e-6) << i;
  }

  // Errors after plain rows: the line of the offending row (header on line 1).
  auto message_of = [&](const std::string& text) {
    try {
      parse_apparatus_log(text, "bad.csv", options);
    } catch (const LogReadError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string head = "time_s,normal_disp_um,normal_force_N\n0,1,2\n1,1,2\r\n2,1,2\n";  // lines 1-4
  EXPECT_EQ(message_of(head + "1.5,1,2\n"),
            "bad.csv:5:1: time 1.5 is earlier than the time on line 4; expected time that never runs backwards");
  EXPECT_NE(message_of(head + "3,1\n").find("bad.csv:5:4: row has 2 fields; expected at least 3"), std::string::npos);
  EXPECT_NE(message_of(head + "# comment\n\n3,1,x\n").find("bad.csv:7:5: field 'x'"), std::string::npos);
  // (a stray CR is quoted as \r: a raw one would break the one-line message)
  EXPECT_NE(message_of(head + "3,1,2\r\r\n").find("bad.csv:5:5: field '2\\r'"), std::string::npos);
  // A last row without a newline, with and without a CR.
  EXPECT_EQ(parse_apparatus_log(head + "3,1,2", "end.csv", options).rows(), 4u);
  EXPECT_EQ(parse_apparatus_log(head + "3,1,2\r", "end.csv", options).rows(), 4u);
}

// Issue 16: what the reader assumes, it says (ApparatusLog::warnings; inspect shows them).
TEST(LogReaderWarnings, UnitAssumedForAColumnWithoutOneIsSaid) {
  const ApparatusLog log = parse_apparatus_log("time_s,dn,normal_force_N,dt,Ft [N]\n0,2,0,3,0\n", "w.csv");
  EXPECT_DOUBLE_EQ(log.normal_disp_m[0], 2e-6);  // read as um, as before
  EXPECT_DOUBLE_EQ(log.tangential_disp_m[0], 3e-6);
  ASSERT_EQ(log.warnings.size(), 2u);
  EXPECT_EQ(log.warnings[0].rfind("w.csv:1:8: column 'dn' names no unit; read as um, the canonical unit of normal_disp", 0),
            0u)
      << log.warnings[0];
  EXPECT_EQ(log.warnings[1].rfind("w.csv:1:26: column 'dt' names no unit", 0), 0u) << log.warnings[1];
  const ApparatusLog mapped = parse_apparatus_log("time_s,normal_disp,normal_force_N,tangential_disp_um,tangential_force_N\n"
                                                  "0,0,0,0,0\n",
                                                  "m.csv");
  ASSERT_EQ(mapped.warnings.size(), 1u);
  EXPECT_NE(mapped.warnings[0].find("--column normal_disp=normal_disp:UNIT"), std::string::npos) << mapped.warnings[0];
  EXPECT_TRUE(parse_apparatus_log(kCanonical, "c.csv").warnings.empty());
}

TEST(LogReaderWarnings, AbsentTangentialArmIsSaid) {
  const ApparatusLog log = parse_apparatus_log("time_s,normal_disp_um,normal_force_N\n0,0,0\n1,1,1\n", "n.csv");
  ASSERT_EQ(log.tangential_force_N.size(), 2u);
  ASSERT_EQ(log.warnings.size(), 1u);
  EXPECT_EQ(log.warnings[0].rfind("n.csv:1:1: no tangential columns: the tangential arm is taken as still", 0), 0u)
      << log.warnings[0];
}
