// The log writer: the spec's canonical form and the two bench variants, byte for byte
// where the spec fixes them, and writer -> reader round trips for each variant.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "data_formats/log/log_reader.hpp"
#include "data_formats/log/log_writer.hpp"
#include "data_formats/log/phase_segmentation.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"

using namespace graincal;

namespace {

ApparatusLog small_log() {
  ApparatusLog log;
  log.test = TestKind::normal;
  log.specimen = "LBS-X01";
  log.material = "quartz";
  log.radius1_m = 0.66e-3;
  log.radius2_m = 0.7e-3;
  log.poisson = 0.12;
  log.metadata = {{"force_resolution_N", "0.02"}, {"disp_resolution_um", "0.01"}, {"operator", "A. N. Other"}};
  log.time_s = {0.0, 0.5, 1.0, 1.5};
  log.normal_disp_m = {0.0, 0.01e-6, 2.01e-6, 7.76e-6};
  log.normal_force_N = {0.0, -0.02, 0.04, 9.86};
  log.tangential_disp_m = {0.0, 0.0, 0.0, 0.0};
  log.tangential_force_N = {0.0, 0.0, 0.0, 0.0};
  return log;
}

std::filesystem::path temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() / ("graincal_log_writer_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

void expect_same_columns(const ApparatusLog& a, const ApparatusLog& b) {
  ASSERT_EQ(a.rows(), b.rows());
  for (std::size_t i = 0; i < a.rows(); ++i) {
    EXPECT_NEAR(a.time_s[i], b.time_s[i], 1e-12) << i;
    EXPECT_NEAR(a.normal_disp_m[i], b.normal_disp_m[i], 1e-15) << i;
    EXPECT_NEAR(a.normal_force_N[i], b.normal_force_N[i], 1e-12) << i;
    EXPECT_NEAR(a.tangential_disp_m[i], b.tangential_disp_m[i], 1e-15) << i;
    EXPECT_NEAR(a.tangential_force_N[i], b.tangential_force_N[i], 1e-12) << i;
  }
}

}  // namespace

TEST(LogWriter, CanonicalFormIsTheSpecsForm) {
  const std::string text = format_apparatus_log(small_log()).log;
  const std::string expected =
      "# graincal-log: 1\n"
      "# test: normal\n"
      "# specimen: LBS-X01\n"
      "# material: quartz\n"
      "# radius1_mm: 0.66\n"
      "# radius2_mm: 0.7\n"
      "# poisson: 0.12\n"
      "# disp_resolution_um: 0.01\n"
      "# force_resolution_N: 0.02\n"
      "# operator: A. N. Other\n"
      "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N\n"
      "0,0,0,0,0\n"
      "0.5,0.01,-0.02,0,0\n"
      "1,2.01,0.04,0,0\n"
      "1.5,7.76,9.86,0,0\n";
  EXPECT_EQ(text, expected);
}

TEST(LogWriter, SemicolonVariantUsesMillimetresMillinewtonsDecimalCommaAndCrlf) {
  LogWriteOptions o;
  o.variant = LogVariant::semicolon;
  const std::string text = format_apparatus_log(small_log(), o).log;
  EXPECT_EQ(text.rfind("# graincal-log: 1\r\n", 0), 0u);
  EXPECT_NE(text.find("\r\nTime (s);Vertical Displacement [mm];Vertical Load (mN);Horizontal Displacement [mm];"
                      "Horizontal Load (mN)\r\n"),
            std::string::npos);
  EXPECT_NE(text.find("\r\n1,5;0,00776;9860;0;0\r\n"), std::string::npos);
  EXPECT_NE(text.find("\r\n0,5;0,00001;-20;0;0\r\n"), std::string::npos);
  for (std::size_t i = 0; i < text.size(); ++i)
    if (text[i] == '\n') {
      ASSERT_TRUE(i > 0 && text[i - 1] == '\r') << "bare LF at byte " << i;
    }
}

TEST(LogWriter, TabSidecarVariantPutsMetadataInTomlBeside) {
  LogWriteOptions o;
  o.variant = LogVariant::tab_sidecar;
  const FormattedLog f = format_apparatus_log(small_log(), o);
  EXPECT_EQ(f.log.rfind("time_s\tnormal_disp_um\tnormal_force_N\ttangential_disp_um\ttangential_force_N\n", 0), 0u);
  EXPECT_EQ(f.log.find('#'), std::string::npos);
  ASSERT_TRUE(f.sidecar);
  EXPECT_NE(f.sidecar->find("test = \"normal\"\n"), std::string::npos);
  EXPECT_NE(f.sidecar->find("radius1_mm = 0.66\n"), std::string::npos);
  EXPECT_NE(f.sidecar->find("operator = \"A. N. Other\"\n"), std::string::npos);
  EXPECT_EQ(sidecar_path_for("dir/LBS-N03.csv"), std::filesystem::path("dir/LBS-N03.meta.toml"));
}

TEST(LogWriter, RoundTripsThroughTheReaderInEveryVariant) {
  const auto dir = temp_dir("roundtrip");
  const apparatus::VirtualRun run = apparatus::simulate_apparatus(apparatus::lbs_tangential_test(10.0, 5));
  for (LogVariant variant : {LogVariant::canonical, LogVariant::semicolon, LogVariant::tab_sidecar}) {
    SCOPED_TRACE(to_string(variant));
    LogWriteOptions o;
    o.variant = variant;
    const auto path = dir / (std::string("log_") + to_string(variant) + ".csv");
    const auto written = write_apparatus_log(run.log, path, o);
    EXPECT_EQ(written.size(), variant == LogVariant::tab_sidecar ? 2u : 1u);
    const ApparatusLog back = read_apparatus_log(path);
    expect_same_columns(run.log, back);
    EXPECT_EQ(back.test, TestKind::tangential);
    EXPECT_EQ(back.specimen, run.log.specimen);
    EXPECT_EQ(back.material, run.log.material);
    ASSERT_TRUE(back.radius1_m && back.radius2_m && back.poisson && back.normal_force_setpoint_N);
    EXPECT_NEAR(*back.radius1_m, *run.log.radius1_m, 1e-15);
    EXPECT_NEAR(*back.radius2_m, *run.log.radius2_m, 1e-15);
    EXPECT_DOUBLE_EQ(*back.poisson, *run.log.poisson);
    EXPECT_DOUBLE_EQ(*back.normal_force_setpoint_N, 10.0);
  }
  std::filesystem::remove_all(dir);
}

TEST(LogWriter, PhaseColumnRoundTripsTheTruePhases) {
  apparatus::Config c = apparatus::lbs_normal_test(2);
  c.normal.hold_top_s = 20;
  apparatus::VirtualRun run = apparatus::simulate_apparatus(c);
  run.log.phases = apparatus::phase_ranges(run.true_phase, run.true_direction);
  LogWriteOptions o;
  o.phase_column = true;
  const std::string text = format_apparatus_log(run.log, o).log;
  EXPECT_NE(text.find(",tangential_force_N,phase\n"), std::string::npos);
  const ApparatusLog back = parse_apparatus_log(text, "phases.csv");
  EXPECT_TRUE(back.phases_from_column);
  EXPECT_EQ(phase_kind_per_row(back.phases, back.rows()), run.true_phase);
  expect_same_columns(run.log, back);
}

TEST(LogWriter, UnquantisedValuesRoundTripInShortestForm) {
  apparatus::VirtualRun run = apparatus::simulate_apparatus(apparatus::clean_hertz_test(1));
  run.log.metadata.erase("force_resolution_N");
  run.log.metadata.erase("disp_resolution_um");
  const ApparatusLog back = parse_apparatus_log(format_apparatus_log(run.log).log, "clean.csv");
  ASSERT_EQ(back.rows(), run.log.rows());
  for (std::size_t i = 0; i < back.rows(); ++i) {
    EXPECT_NEAR(back.normal_force_N[i], run.log.normal_force_N[i], 1e-15 * std::abs(run.log.normal_force_N[i]));
    EXPECT_NEAR(back.normal_disp_m[i], run.log.normal_disp_m[i], 1e-15 * std::abs(run.log.normal_disp_m[i]) + 1e-30);
  }
}

TEST(LogWriter, SameLogSameBytes) {
  const auto a = format_apparatus_log(apparatus::simulate_apparatus(apparatus::lbs_normal_test(9)).log).log;
  const auto b = format_apparatus_log(apparatus::simulate_apparatus(apparatus::lbs_normal_test(9)).log).log;
  const auto d = format_apparatus_log(apparatus::simulate_apparatus(apparatus::lbs_normal_test(10)).log).log;
  EXPECT_EQ(a, b);
  EXPECT_NE(a, d);
}

TEST(LogWriter, RefusesWhatCannotBeWritten) {
  ApparatusLog log = small_log();
  log.metadata["notes"] = "two\nlines";
  EXPECT_THROW(format_apparatus_log(log), std::invalid_argument);
  log = small_log();
  log.phases = {Phase{PhaseKind::load, 0, 2, 0}};
  LogWriteOptions o;
  o.phase_column = true;
  EXPECT_THROW(format_apparatus_log(log, o), std::invalid_argument);
  log = small_log();
  log.normal_force_N.pop_back();
  EXPECT_THROW(format_apparatus_log(log), std::invalid_argument);
}

TEST(LogWriter, VariantNames) {
  for (LogVariant v : {LogVariant::canonical, LogVariant::semicolon, LogVariant::tab_sidecar})
    EXPECT_EQ(log_variant_from_string(to_string(v)), v);
  EXPECT_FALSE(log_variant_from_string("csv"));
}
