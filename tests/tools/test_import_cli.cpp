// `graincal import` end to end: runs the built tool on the bench logs and checks what
// lands in the store against the reader's own result, dedupe, the batch rule (go on past
// a rejected file, non-zero exit counting them), a bad store file, and SIGKILL at every
// write step leaving the previous store byte-identical.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "data_formats/store/store.hpp"
#include "tests/test_data.hpp"

namespace fs = std::filesystem;
using namespace graincal;

namespace {

const fs::path kBench = graincal::test::bench_data_dir();

struct CliRun {
  int status = 0;  // as from waitpid
  std::string output;  // stdout and stderr together
  int exit_code() const { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }
  bool killed() const { return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL; }
};

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// Runs GRAINCAL_EXE with `args`; `kill_at` sets the hidden fault-injection variable.
CliRun graincal(const std::vector<std::string>& args, const fs::path& output_file,
             const std::string& kill_at = "") {
  pid_t pid = ::fork();
  if (pid == 0) {
    int fd = ::open(output_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    if (!kill_at.empty()) ::setenv("GRAINCAL_STORE_KILL_AT", kill_at.c_str(), 1);
    std::vector<char*> argv{const_cast<char*>(GRAINCAL_EXE)};
    for (const auto& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
    argv.push_back(nullptr);
    ::execv(GRAINCAL_EXE, argv.data());
    ::_exit(127);
  }
  CliRun run;
  ::waitpid(pid, &run.status, 0);
  run.output = file_bytes(output_file);
  return run;
}

std::size_t count(const std::string& text, const std::string& word) {
  std::size_t n = 0;
  for (auto at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) ++n;
  return n;
}

class ImportCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("graincal-import-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    store_ = (dir_ / "store.h5").string();
  }
  void TearDown() override { fs::remove_all(dir_); }
  CliRun import(std::vector<std::string> args, const std::string& kill_at = "") {
    args.insert(args.begin(), "import");
    args.push_back("--store");
    args.push_back(store_);
    return graincal(args, dir_ / "output.txt", kill_at);
  }
  static std::string bench(const char* name) { return (kBench / name).string(); }
  fs::path dir_;
  std::string store_;
};

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

}  // namespace

TEST_F(ImportCliTest, ImportCliStoresWhatTheReaderReads) {
  const std::vector<std::string> logs = {bench("LBS-N01.csv"), bench("LBS-N02.csv"), bench("LBS-N03.csv"),
                                         bench("LBS-T02.csv"), bench("LBS-T05.csv"), bench("LBS-T10.csv")};
  CliRun run = import(logs);
  ASSERT_EQ(run.exit_code(), 0) << run.output;
  EXPECT_EQ(count(run.output, "imported as /logs/"), 6u) << run.output;

  store::Store store = store::Store::open(store_);
  const auto entries = store.list_logs();
  ASSERT_EQ(entries.size(), 6u);
  for (std::size_t i = 0; i < logs.size(); ++i) {
    SCOPED_TRACE(logs[i]);
    const ApparatusLog expected = read_apparatus_log(logs[i]);  // the reader, directly
    EXPECT_EQ(entries[i].sha256, expected.source_sha256);
    EXPECT_EQ(entries[i].source_name, fs::path(logs[i]).filename().string());
    const ApparatusLog stored = store.load_log(expected.source_sha256);
    EXPECT_EQ(stored.test, expected.test);
    EXPECT_EQ(stored.specimen, expected.specimen);
    EXPECT_EQ(stored.radius1_m, expected.radius1_m);
    EXPECT_EQ(stored.radius2_m, expected.radius2_m);
    EXPECT_EQ(stored.poisson, expected.poisson);
    EXPECT_EQ(stored.normal_force_setpoint_N, expected.normal_force_setpoint_N);
    EXPECT_EQ(stored.metadata, expected.metadata);
    EXPECT_TRUE(same_bits(stored.time_s, expected.time_s));
    EXPECT_TRUE(same_bits(stored.normal_disp_m, expected.normal_disp_m));
    EXPECT_TRUE(same_bits(stored.normal_force_N, expected.normal_force_N));
    EXPECT_TRUE(same_bits(stored.tangential_disp_m, expected.tangential_disp_m));
    EXPECT_TRUE(same_bits(stored.tangential_force_N, expected.tangential_force_N));
    ASSERT_EQ(stored.phases.size(), expected.phases.size());
    for (std::size_t k = 0; k < stored.phases.size(); ++k) {
      EXPECT_EQ(stored.phases[k].kind, expected.phases[k].kind);
      EXPECT_EQ(stored.phases[k].begin, expected.phases[k].begin);
      EXPECT_EQ(stored.phases[k].end, expected.phases[k].end);
      EXPECT_EQ(stored.phases[k].direction, expected.phases[k].direction);
    }
    EXPECT_EQ(stored.phases_from_column, expected.phases_from_column);
  }
}

TEST_F(ImportCliTest, ImportCliSameBytesTwiceStoresThemOnce) {
  ASSERT_EQ(import({bench("LBS-N01.csv")}).exit_code(), 0);
  const std::string before = file_bytes(store_);
  // A byte copy under another name is the same log.
  fs::copy_file(bench("LBS-N01.csv"), dir_ / "renamed.csv");
  CliRun run = import({bench("LBS-N01.csv"), (dir_ / "renamed.csv").string()});
  EXPECT_EQ(run.exit_code(), 0) << run.output;
  EXPECT_EQ(count(run.output, "already in store as"), 2u) << run.output;
  EXPECT_TRUE(file_bytes(store_) == before) << "a duplicate-only import rewrote the store";
  EXPECT_EQ(store::Store::open(store_).list_logs().size(), 1u);
}

TEST_F(ImportCliTest, ImportCliGoesOnPastRejectedFilesAndCountsThem) {
  std::ofstream(dir_ / "bad.csv") << "time_s,normal_disp_um,normal_force_N\n0,0,0\n1,x,2\n";
  CliRun run = import({(dir_ / "bad.csv").string(), bench("LBS-T05.csv"), (dir_ / "missing.csv").string()});
  EXPECT_NE(run.exit_code(), 0) << run.output;
  EXPECT_NE(run.output.find("2 of 3 files rejected"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("bad.csv:3:"), std::string::npos) << run.output;  // file:line of the bad field
  const auto logs = store::Store::open(store_).list_logs();
  ASSERT_EQ(logs.size(), 1u);  // the good one went in, nothing of the bad ones
  EXPECT_EQ(logs[0].source_name, "LBS-T05.csv");
}

TEST_F(ImportCliTest, ImportCliMetadataOptionsReachTheStore) {
  ASSERT_EQ(import({bench("LBS-N02.csv"), "--specimen", "OVERRIDDEN", "--meta", "operator=CLI"}).exit_code(), 0);
  store::Store store = store::Store::open(store_);
  const ApparatusLog log = store.load_log(store.list_logs().at(0).sha256);
  EXPECT_EQ(log.specimen, "OVERRIDDEN");
  EXPECT_EQ(log.metadata.at("operator"), "CLI");
}

TEST_F(ImportCliTest, ImportCliRejectsAStoreThatIsNotOne) {
  std::ofstream(store_) << "not hdf5";
  CliRun run = import({bench("LBS-N01.csv")});
  EXPECT_NE(run.exit_code(), 0);
  EXPECT_NE(run.output.find(store_ + ": not an HDF5 file"), std::string::npos) << run.output;
  EXPECT_EQ(file_bytes(store_), "not hdf5");
}

TEST_F(ImportCliTest, ImportCliKilledAtAnyWriteStepKeepsThePreviousStore) {
  ASSERT_EQ(import({bench("LBS-N01.csv")}).exit_code(), 0);
  const std::string before = file_bytes(store_);
  const std::vector<std::string> more = {bench("LBS-N02.csv"), bench("LBS-T02.csv"), bench("LBS-T10.csv")};
  for (const char* step : {"copied", "log-written:1", "log-written:3", "index-written", "closed", "synced"}) {
    SCOPED_TRACE(step);
    CliRun run = import(more, step);
    ASSERT_TRUE(run.killed()) << run.output;
    EXPECT_TRUE(file_bytes(store_) == before) << "the killed import changed the store";
    store::Store store = store::Store::open(store_);
    ASSERT_EQ(store.list_logs().size(), 1u);
    EXPECT_EQ(store.list_logs()[0].source_name, "LBS-N01.csv");
  }
  // Killed after the rename: the new store is complete; the next import cleans up.
  EXPECT_TRUE(import(more, "renamed").killed());
  EXPECT_EQ(store::Store::open(store_).list_logs().size(), 4u);
  CliRun again = import(more);
  EXPECT_EQ(again.exit_code(), 0) << again.output;
  EXPECT_EQ(count(again.output, "already in store as"), 3u) << again.output;
  for (const auto& entry : fs::directory_iterator(dir_))
    EXPECT_EQ(entry.path().filename().string().find("store.h5.tmp."), std::string::npos) << entry.path();
}
