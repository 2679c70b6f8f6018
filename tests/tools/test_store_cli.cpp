// The store end to end through the built tool (issue 18): the same bytes with corrected
// metadata are refused, naming the key and both values; a fit computed with other
// metadata is not attached to the stored log; a damaged store is not carried forward and
// `graincal store verify` names each damaged log; a symlinked store keeps its link; and a
// killed writer's leftover copy is reported and removed.
#include <gtest/gtest.h>
#include <H5Cpp.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "data_formats/store/store.hpp"
#include "tests/test_data.hpp"
#include "tests/tools/run_command.hpp"
#include "tests/formats/hdf5_damage.hpp"

namespace fs = std::filesystem;
using graincal::testing::CommandResult;
using graincal::testing::run_graincal;
using graincal::testing::run_shell;

namespace {

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

std::string sha_of(const std::string& log) { return graincal::read_apparatus_log(log).source_sha256; }

using graincal::test::corrupt_dataset;

std::vector<fs::path> leftovers(const fs::path& dir) {
  std::vector<fs::path> found;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path().filename().string().rfind("S.h5.tmp.", 0) == 0) found.push_back(entry.path());
  return found;
}

class StoreCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("graincal-store-cli-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    store_ = (dir_ / "S.h5").string();
  }
  void TearDown() override { fs::remove_all(dir_); }
  CommandResult import(const std::string& logs, const std::string& more = "") {
    return run_graincal("import " + logs + " " + more + " --store '" + store_ + "'");
  }
  CommandResult verify() { return run_graincal("store verify '" + store_ + "'"); }
  static std::string bench(const char* name) { return graincal::test::bench_log(name); }
  fs::path dir_;
  std::string store_;
};

}  // namespace

TEST_F(StoreCliTest, StoreCliReimportWithCorrectedMetadataIsRefusedNamingBothValues) {
  ASSERT_EQ(import(bench("LBS-N01.csv")).exit_code, 0);
  const CommandResult run = import(bench("LBS-N01.csv"), "--radius1-mm 0.5");
  EXPECT_NE(run.exit_code, 0) << run.output;
  EXPECT_EQ(run.output.find("already in store as"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("radius1_mm"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("0.72"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("0.5"), std::string::npos) << run.output;
  const auto log = graincal::store::Store::open(store_).load_log(sha_of(bench("LBS-N01.csv")));
  EXPECT_EQ(log.metadata.at("radius1_mm"), "0.72");
  // The same bytes and metadata again are still "already in store".
  const CommandResult same = import(bench("LBS-N01.csv"));
  EXPECT_EQ(same.exit_code, 0) << same.output;
  EXPECT_NE(same.output.find("already in store as"), std::string::npos) << same.output;
}

TEST_F(StoreCliTest, StoreCliFitWithOtherMetadataIsNotAttachedToTheStoredLog) {
  ASSERT_EQ(import(bench("LBS-N01.csv")).exit_code, 0);
  const std::string sha = sha_of(bench("LBS-N01.csv"));
  const std::string out = (dir_ / "o").string();
  const CommandResult wrong =
      run_graincal("fit " + bench("LBS-N01.csv") + " --radius1-mm 0.5 --store '" + store_ + "' --out '" + out + "'");
  EXPECT_NE(wrong.exit_code, 0) << wrong.output;
  EXPECT_NE(wrong.output.find("radius1_mm"), std::string::npos) << wrong.output;
  EXPECT_NE(wrong.output.find("0.72"), std::string::npos) << wrong.output;
  EXPECT_FALSE(graincal::store::Store::open(store_).get_document("/fits/" + sha, "fit").has_value());
  // With the metadata the log was imported with, the fit is stored.
  const CommandResult right =
      run_graincal("fit " + bench("LBS-N01.csv") + " --store '" + store_ + "' --out '" + out + "'");
  EXPECT_EQ(right.exit_code, 0) << right.output;
  const auto fit = graincal::store::Store::open(store_).get_document("/fits/" + sha, "fit");
  ASSERT_TRUE(fit.has_value());
  EXPECT_EQ(fit->at("metadata").at("radius1_mm"), "0.72");
}

TEST_F(StoreCliTest, StoreCliDamagedStoreIsNotCarriedForwardAndVerifyNamesTheLog) {
  ASSERT_EQ(import(bench("LBS-N01.csv") + " " + bench("LBS-N02.csv")).exit_code, 0);
  const CommandResult clean = verify();
  EXPECT_EQ(clean.exit_code, 0) << clean.output;
  const std::string sha = sha_of(bench("LBS-N01.csv"));
  corrupt_dataset(store_, "/logs/" + sha + "/normal_force_N");
  const std::string damaged = file_bytes(store_);

  const CommandResult run = import(bench("LBS-T02.csv"));
  EXPECT_NE(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find(store_), std::string::npos) << run.output;
  EXPECT_NE(run.output.find(sha), std::string::npos) << run.output;
  EXPECT_TRUE(file_bytes(store_) == damaged) << "the damaged store was rewritten";
  EXPECT_TRUE(leftovers(dir_).empty());

  const CommandResult check = verify();
  EXPECT_NE(check.exit_code, 0) << check.output;
  EXPECT_NE(check.output.find(store_), std::string::npos) << check.output;
  EXPECT_NE(check.output.find("LBS-N01.csv"), std::string::npos) << check.output;
  EXPECT_NE(check.output.find(sha), std::string::npos) << check.output;
  EXPECT_NE(check.output.find("1 of 2 logs damaged"), std::string::npos) << check.output;
}

TEST_F(StoreCliTest, StoreCliImportThroughASymlinkWritesTheTarget) {
  ASSERT_EQ(import(bench("LBS-N01.csv")).exit_code, 0);
  fs::create_directories(dir_ / "elsewhere");
  const fs::path link = dir_ / "elsewhere" / "link.h5";
  fs::create_symlink(store_, link);
  const CommandResult run = run_graincal("import " + bench("LBS-N02.csv") + " --store '" + link.string() + "'");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_TRUE(fs::is_symlink(link)) << "the link was replaced by a file";
  EXPECT_EQ(graincal::store::Store::open(store_).list_logs().size(), 2u);
}

TEST_F(StoreCliTest, StoreCliLeftoverOfAKilledImportIsReportedThenRemoved) {
  ASSERT_EQ(import(bench("LBS-N01.csv")).exit_code, 0);
  run_shell("GRAINCAL_STORE_KILL_AT=copied '" + std::string(GRAINCAL_EXE) + "' import " + bench("LBS-N02.csv") +
            " --store '" + store_ + "'");
  const auto left = leftovers(dir_);
  ASSERT_EQ(left.size(), 1u) << "the killed import left no copy behind";
  const std::string name = left[0].filename().string();

  const CommandResult check = verify();  // reports it, and removes nothing (it only reads)
  EXPECT_EQ(check.exit_code, 0) << check.output;
  EXPECT_NE(check.output.find(name), std::string::npos) << check.output;
  EXPECT_EQ(leftovers(dir_).size(), 1u);

  const CommandResult run = import(bench("LBS-N02.csv"));
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("removed"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find(name), std::string::npos) << run.output;
  EXPECT_TRUE(leftovers(dir_).empty());
}
