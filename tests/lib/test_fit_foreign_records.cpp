// Real records from other instruments (the shared folder's data/foreign/, corpus group):
// every data file there gets a fit or an honest one-sentence verdict that says what in the
// data stands in the way, never a library's text and never nothing. The references are the
// records' own documentation (SOURCE.md): the Hysitron indentation of steel is mostly
// plastic (about 135 of 160 nm stay), the MTS XP film shows pop-ins and returns only about
// 10 of 100 nm. Files not known here (records held back, added later) are read with the
// reader's defaults and a nominal geometry; they must still end in a fit or a sentence.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "tests/test_data.hpp"

using namespace graincal;

namespace {

namespace fs = std::filesystem;

// A message a user may see: one sentence of our own, no library's words in it.
void expect_own_sentence(const std::string& message, const std::string& what) {
  EXPECT_FALSE(message.empty()) << what;
  EXPECT_EQ(message.find('\n'), std::string::npos) << what << ": " << message;
  for (const char* foreign : {"Ceres", "ParameterBlock", "infeasible bound", "HDF5", "H5", "CLI11", "0x7f"})
    EXPECT_EQ(message.find(foreign), std::string::npos) << what << " shows '" << foreign << "': " << message;
}

// A sphere-on-flat geometry for records that give the tip radius (or none): the verdicts
// below do not depend on it, the fitted modulus does.
void nominal_geometry(ReadOptions& options, const char* tip_radius_mm, const char* poisson) {
  options.metadata["test"] = "normal";
  options.metadata["radius1_mm"] = tip_radius_mm;
  options.metadata["radius2_mm"] = "1000";  // a flat
  options.metadata["poisson"] = poisson;
}

ReadOptions hysitron_options() {
  ReadOptions o;
  o.columns = ColumnMapping{};
  o.columns->add("normal_disp=Depth:nm");
  o.columns->add("normal_force=Load:uN");
  o.columns->add("time=Time:s");
  o.skip_lines = 3;
  o.encoding = "latin1";
  nominal_geometry(o, "0.001", "0.3");  // tip radius not recorded: 1 um nominal
  return o;
}

ReadOptions mts_csv_options() {
  ReadOptions o;
  o.columns = ColumnMapping{};
  o.columns->add("normal_disp=displacement_into_surface_nm:nm");
  o.columns->add("normal_force=load_on_sample_mN:mN");
  o.columns->add("time=time_on_sample_s:s");
  nominal_geometry(o, "0.005", "0.25");  // SOURCE.md: spherical tip, R = 5 um
  return o;
}

bool is_documentation(const fs::path& p) {
  const std::string name = p.filename().string(), ext = p.extension().string();
  return ext == ".md" || ext == ".yaml" || name.rfind("LICENSE", 0) == 0 || name == "sample_details.txt";
}

struct Outcome {
  bool read = false, fitted = false;
  std::string sentence;  // the verdict (or the reader's refusal) when not fitted
  fit::NormalFitResult normal;
};

Outcome fit_or_verdict(const fs::path& file) {
  Outcome o;
  ReadOptions options;
  const std::string name = file.filename().string();
  if (name == "RobinSteel0000LC.txt") options = hysitron_options();
  else if (file.parent_path().filename() == "csv" && name.rfind("Test_", 0) == 0) options = mts_csv_options();
  else nominal_geometry(options, "1", "0.3");
  ApparatusLog log;
  try {
    log = read_apparatus_log(file, options);
  } catch (const std::exception& e) {
    o.sentence = e.what();
    return o;
  }
  o.read = true;
  if (log.test == TestKind::tangential) {
    const auto t = fit::fit_tangential_test(log);
    o.fitted = t.combined.usable || t.combined.point_estimate;
    o.sentence = t.combined.message;
    return o;
  }
  o.normal = fit::fit_normal_test(log);
  o.fitted = o.normal.summary.usable || o.normal.summary.point_estimate;
  o.sentence = o.normal.summary.message;
  return o;
}

const fs::path kForeign = test::foreign_data_dir();

}  // namespace

TEST(CorpusFitForeignRecords, EveryDataFileGetsAFitOrAVerdict) {
  GRAINCAL_REQUIRE_FOREIGN(kForeign);
  std::size_t files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(kForeign)) {
    if (!entry.is_regular_file() || is_documentation(entry.path())) continue;
    ++files;
    const Outcome o = fit_or_verdict(entry.path());
    const std::string what = entry.path().string();
    if (o.fitted) continue;
    expect_own_sentence(o.sentence, what);
    std::cout << "[ verdict  ] " << entry.path().filename().string() << ": " << o.sentence << "\n";
  }
  EXPECT_GE(files, 5u);  // the Hysitron record, the MTS .xls and its three CSV tests
}

TEST(CorpusFitForeignRecords, HysitronSteelIsMostlyPlastic) {
  const fs::path file = kForeign / "hysitron-steel" / "RobinSteel0000LC.txt";
  GRAINCAL_REQUIRE_FOREIGN(file);
  const Outcome o = fit_or_verdict(file);
  ASSERT_TRUE(o.read) << o.sentence;
  EXPECT_FALSE(o.fitted);
  expect_own_sentence(o.sentence, file.string());
  EXPECT_NE(o.sentence.find("mostly plastic"), std::string::npos) << o.sentence;
  // SOURCE.md: loading to about 160 nm, about 135 nm stay: some 15 % come back.
  ASSERT_TRUE(o.normal.unloading_recovery.has_value());
  EXPECT_GT(*o.normal.unloading_recovery, 0.05);
  EXPECT_LT(*o.normal.unloading_recovery, 0.3);
  // The log's own scales: µN and nm, not the bench's newtons (the window starts well below
  // the bench's 0.04 N, which is 13 times this record's peak).
  EXPECT_LT(o.normal.summary.window.force_lower_N, 1e-4);
  EXPECT_GT(o.normal.noise.rows, 10u);
}

TEST(CorpusFitForeignRecords, MtsXpFilmIsMostlyPlasticWithPopIns) {
  for (const char* test_name : {"Test_001.csv", "Test_010.csv", "Test_040.csv"}) {
    const fs::path file = kForeign / "mts-xp-alumina-popin" / "csv" / test_name;
    GRAINCAL_REQUIRE_FOREIGN(file);
    const Outcome o = fit_or_verdict(file);
    ASSERT_TRUE(o.read) << o.sentence;
    EXPECT_FALSE(o.fitted) << test_name;
    expect_own_sentence(o.sentence, test_name);
    EXPECT_NE(o.sentence.find("mostly plastic"), std::string::npos) << o.sentence;
    EXPECT_NE(o.sentence.find("pop-in"), std::string::npos) << o.sentence;
    // SOURCE.md: only about 10 of 100 nm come back on unloading.
    ASSERT_TRUE(o.normal.unloading_recovery.has_value());
    EXPECT_NEAR(*o.normal.unloading_recovery, 0.1, 0.05) << test_name;
    // Pop-ins are displacement bursts of nanometres at loads of tens of µN to about a mN.
    ASSERT_FALSE(o.normal.pop_ins.empty()) << test_name;
    for (const auto& p : o.normal.pop_ins) {
      EXPECT_GT(p.size_m, 1e-9) << test_name;
      EXPECT_LT(p.size_m, 30e-9) << test_name;
      EXPECT_GT(p.force_N, 1e-5) << test_name;
      EXPECT_LT(p.force_N, 2e-3) << test_name;
    }
  }
}

// No pop-ins on the bench's elastic logs (a false alarm there would be a note on every fit).
TEST(FitForeignRecordsControls, NoPopInsOrPlasticVerdictOnTheBench) {
  for (const char* name : {"LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv"}) {
    const auto r = fit::fit_normal_test(read_apparatus_log(test::bench_log(name)));
    EXPECT_TRUE(r.summary.usable) << name << ": " << r.summary.message;
    EXPECT_TRUE(r.pop_ins.empty()) << name << ": " << fit::describe_pop_ins(r.pop_ins);
    ASSERT_TRUE(r.unloading_recovery.has_value()) << name;
    EXPECT_GT(*r.unloading_recovery, 0.8) << name;
  }
}
