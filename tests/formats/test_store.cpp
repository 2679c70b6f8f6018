// The HDF5 store: logs and results round-trip bit for bit, equal bytes are stored once,
// bad store files get a message naming them, and a writer killed at any instant leaves
// the previous store byte-identical. Issue 18: the same bytes with other metadata, and
// results computed with other metadata, are refused; damage is caught by Fletcher32 and
// the content hash on read and before a copy-forward; symlinked stores keep their link.
#include <gtest/gtest.h>
#include <H5Cpp.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <thread>

#include "data_formats/store/atomic_file.hpp"
#include "data_formats/store/store.hpp"
#include "tests/formats/hdf5_damage.hpp"

namespace fs = std::filesystem;
using graincal::ApparatusLog;
using graincal::Phase;
using graincal::PhaseKind;
using graincal::TestKind;
using namespace graincal::store;

namespace {

std::string fake_sha(unsigned n) {
  char text[65];
  std::snprintf(text, sizeof text, "%064x", n * 2654435761u + 7u);
  return text;
}

// A log whose numbers exercise every bit pattern a double may carry through the store.
ApparatusLog make_log(unsigned n, std::size_t rows) {
  ApparatusLog log;
  log.source_path = "bench/run " + std::to_string(n) + "/LBS-" + std::to_string(n) + ".csv";
  log.source_sha256 = fake_sha(n);
  log.test = n % 2 ? TestKind::tangential : TestKind::combined;
  log.specimen = "LBS-A" + std::to_string(n);
  log.material = "quartz (Leighton Buzzard) — µ test";
  log.radius1_m = 0.612e-3 + n * 1e-9;
  log.radius2_m = 0.587e-3;
  log.poisson = std::nextafter(0.12, 1.0);
  if (n % 2) log.normal_force_setpoint_N = 5.0;
  log.metadata = {{"operator", "A. N. Other"}, {"notes", "line one\nline two, ünïcode"},
                  {"path/like key", "x"}, {"sample_rate_Hz", "100"}, {".", "dot"}};
  std::mt19937_64 random(n);
  std::uniform_real_distribution<double> uniform(-1e-3, 1e-3);
  for (std::size_t i = 0; i < rows; ++i) {
    log.time_s.push_back(0.01 * static_cast<double>(i));
    log.normal_disp_m.push_back(uniform(random));
    log.normal_force_N.push_back(uniform(random) * 1e4);
    log.tangential_disp_m.push_back(uniform(random));
    log.tangential_force_N.push_back(uniform(random));
  }
  if (rows >= 4) {
    log.normal_disp_m[0] = -0.0;
    log.normal_disp_m[1] = std::numeric_limits<double>::denorm_min();
    log.normal_force_N[2] = std::numeric_limits<double>::max();
    log.tangential_force_N[3] = std::nextafter(1.0, 2.0);
  }
  log.phases = {{PhaseKind::approach, 0, rows / 4, 0}, {PhaseKind::load, rows / 4, rows / 2, 0},
                {PhaseKind::shear, rows / 2, rows * 3 / 4, +1}, {PhaseKind::shear, rows * 3 / 4, rows, -1},
                {PhaseKind::unclassified, rows, rows, 0}};
  log.phases_from_column = n % 3 == 0;
  log.header_line = 9 + n;
  log.metadata_origin = {{"operator", {log.source_path, 3, 12}}, {"notes", {"command line", 0, 0}}};
  return log;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

void expect_same_log(const ApparatusLog& a, const ApparatusLog& b) {
  EXPECT_EQ(a.source_path, b.source_path);
  EXPECT_EQ(a.source_sha256, b.source_sha256);
  EXPECT_EQ(a.test, b.test);
  EXPECT_EQ(a.specimen, b.specimen);
  EXPECT_EQ(a.material, b.material);
  EXPECT_EQ(a.radius1_m, b.radius1_m);
  EXPECT_EQ(a.radius2_m, b.radius2_m);
  EXPECT_EQ(a.poisson, b.poisson);
  EXPECT_EQ(a.normal_force_setpoint_N, b.normal_force_setpoint_N);
  EXPECT_EQ(a.metadata, b.metadata);
  EXPECT_TRUE(same_bits(a.time_s, b.time_s));
  EXPECT_TRUE(same_bits(a.normal_disp_m, b.normal_disp_m));
  EXPECT_TRUE(same_bits(a.normal_force_N, b.normal_force_N));
  EXPECT_TRUE(same_bits(a.tangential_disp_m, b.tangential_disp_m));
  EXPECT_TRUE(same_bits(a.tangential_force_N, b.tangential_force_N));
  ASSERT_EQ(a.phases.size(), b.phases.size());
  for (std::size_t i = 0; i < a.phases.size(); ++i) {
    EXPECT_EQ(a.phases[i].kind, b.phases[i].kind);
    EXPECT_EQ(a.phases[i].begin, b.phases[i].begin);
    EXPECT_EQ(a.phases[i].end, b.phases[i].end);
    EXPECT_EQ(a.phases[i].direction, b.phases[i].direction);
  }
  EXPECT_EQ(a.phases_from_column, b.phases_from_column);
  EXPECT_EQ(a.header_line, b.header_line);
  ASSERT_EQ(a.metadata_origin.size(), b.metadata_origin.size());
  for (const auto& [key, origin] : a.metadata_origin) {
    ASSERT_TRUE(b.metadata_origin.count(key)) << key;
    EXPECT_EQ(origin.file, b.metadata_origin.at(key).file);
    EXPECT_EQ(origin.line, b.metadata_origin.at(key).line);
    EXPECT_EQ(origin.column, b.metadata_origin.at(key).column);
  }
}

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

std::size_t temporaries_beside(const fs::path& store) {
  std::size_t count = 0;
  for (const auto& entry : fs::directory_iterator(store.parent_path()))
    if (entry.path().filename().string().rfind(temporary_prefix(store), 0) == 0) ++count;
  return count;
}

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("graincal-store-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    store_ = dir_ / "store.h5";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_, store_;
};

}  // namespace

TEST_F(StoreTest, StoreLogRoundTripsBitForBit) {
  const ApparatusLog first = make_log(1, 1001), second = make_log(2, 7);
  ApparatusLog bare;  // nothing optional, no rows, no phases
  bare.source_path = "empty.csv";
  bare.source_sha256 = fake_sha(3);
  {
    StoreTransaction tx(store_);
    EXPECT_TRUE(tx.put_log(first, "9.9.9"));
    EXPECT_TRUE(tx.put_log(second, "9.9.9"));
    EXPECT_TRUE(tx.put_log(bare, "9.9.9"));
    expect_same_log(tx.load_log(first.source_sha256), first);  // own writes visible
    tx.commit();
  }
  Store store = Store::open(store_);
  auto logs = store.list_logs();
  ASSERT_EQ(logs.size(), 3u);
  EXPECT_EQ(logs[0].sha256, first.source_sha256);
  EXPECT_EQ(logs[0].source_name, "LBS-1.csv");
  EXPECT_EQ(logs[0].test, TestKind::tangential);
  EXPECT_EQ(logs[0].specimen, "LBS-A1");
  EXPECT_EQ(logs[0].rows, 1001u);
  EXPECT_EQ(logs[1].sha256, second.source_sha256);
  EXPECT_EQ(logs[2].rows, 0u);
  expect_same_log(store.load_log(first.source_sha256), first);
  expect_same_log(store.load_log(second.source_sha256), second);
  expect_same_log(store.load_log(bare.source_sha256), bare);
  EXPECT_THROW(store.load_log(fake_sha(99)), StoreError);
}

TEST_F(StoreTest, StoreProvenanceAndUnitsAreInTheFile) {
  {
    StoreTransaction tx(store_);
    tx.put_log(make_log(5, 10), "1.2.3");
    tx.commit();
  }
  // Read with the plain HDF5 API, as any other tool would.
  H5::H5File file(store_.string(), H5F_ACC_RDONLY);
  H5::Group provenance = file.openGroup("/logs/" + fake_sha(5) + "/provenance");
  std::string version, name;
  H5::Attribute a = provenance.openAttribute("reader_version");
  a.read(a.getStrType(), version);
  H5::Attribute b = provenance.openAttribute("source_name");
  b.read(b.getStrType(), name);
  EXPECT_EQ(version, "1.2.3");
  EXPECT_EQ(name, "LBS-5.csv");
  H5::DataSet force = file.openDataSet("/logs/" + fake_sha(5) + "/normal_force_N");
  std::string units;
  H5::Attribute u = force.openAttribute("units");
  u.read(u.getStrType(), units);
  EXPECT_EQ(units, "N");
  EXPECT_EQ(force.getDataType().getSize(), 8u);
}

TEST_F(StoreTest, StoreDedupesEqualBytes) {
  const ApparatusLog log = make_log(4, 50);
  ApparatusLog renamed = log;
  renamed.source_path = "elsewhere/copy.csv";
  {
    StoreTransaction tx(store_);
    EXPECT_TRUE(tx.put_log(log, "v"));
    EXPECT_FALSE(tx.put_log(renamed, "v"));  // same bytes in the same transaction
    tx.commit();
  }
  const std::string before = file_bytes(store_);
  {
    StoreTransaction tx(store_);
    EXPECT_FALSE(tx.put_log(renamed, "v"));  // and in a later one
    EXPECT_FALSE(tx.changed());
    tx.commit();
  }
  EXPECT_TRUE(file_bytes(store_) == before) << "the store's bytes changed";
  Store store = Store::open(store_);
  ASSERT_EQ(store.list_logs().size(), 1u);
  EXPECT_EQ(store.load_log(log.source_sha256).source_path, log.source_path);
}

TEST_F(StoreTest, StoreDocumentsAndArraysRoundTrip) {
  const nlohmann::json fit = {{"law", "hertz"},
                              {"E_Pa", 0.1 + 0.2},
                              {"interval", {{"low", 7.0e10}, {"high", 8.123456789012345e10}}},
                              {"note", "µ = 0.5 ✓"},
                              {"flags", {true, false, nullptr}}};
  const std::vector<double> residuals = {1.0, -0.0, std::numeric_limits<double>::quiet_NaN(),
                                         std::numeric_limits<double>::infinity(), 5e-324};
  const std::string group = "/fits/" + fake_sha(1);
  {
    StoreTransaction tx(store_);
    tx.put_document(group, "hertz", {{"law", "old"}});
    tx.put_document(group, "hertz", fit);  // replaces
    tx.put_array(group, "residual_N", residuals, "N");
    tx.put_array(group, "empty", std::vector<double>{});
    tx.put_document("/", "summary", nlohmann::json::array({1, 2, 3}));
    EXPECT_THROW(tx.put_document("/logs/x", "a", {}), StoreError);
    EXPECT_THROW(tx.put_array("/index", "a", residuals), StoreError);
    EXPECT_THROW(tx.put_document("fits", "a", {}), StoreError);      // not absolute
    EXPECT_THROW(tx.put_document("/fits//x", "a", {}), StoreError);  // empty component
    EXPECT_THROW(tx.put_document("/fits", "a/b", {}), StoreError);
    tx.commit();
  }
  Store store = Store::open(store_);
  EXPECT_EQ(store.get_document(group, "hertz"), fit);
  EXPECT_EQ(store.get_document(group, "hertz")->at("E_Pa").get<double>(), 0.1 + 0.2);
  EXPECT_TRUE(same_bits(*store.get_array(group, "residual_N"), residuals));
  EXPECT_TRUE(store.get_array(group, "empty")->empty());
  EXPECT_EQ(store.get_document("/", "summary"), nlohmann::json::array({1, 2, 3}));
  EXPECT_FALSE(store.get_document(group, "mindlin").has_value());
  EXPECT_FALSE(store.get_array("/diagnoses/none", "x").has_value());
  EXPECT_THROW(store.get_document(group, "residual_N"), StoreError);  // an array, not text
}

// Writing a document or stage hash equal to the one stored is no write at all: the
// transaction reports no change and the file keeps its bytes (HDF5 would otherwise place
// the replacement elsewhere in the file). A different document still replaces it.
TEST_F(StoreTest, StoreEqualDocumentRewriteKeepsBytes) {
  const std::string group = "/fits/" + fake_sha(3);
  const nlohmann::json fit = {{"law", "hertz"}, {"E_Pa", 7.1e10}, {"note", "µ"}};
  {
    StoreTransaction tx(store_);
    tx.put_document(group, "fit", fit);
    tx.put_stage_hash("fit", fake_sha(3), "aaa");
    tx.commit();
  }
  const std::string before = file_bytes(store_);
  {
    StoreTransaction tx(store_);
    tx.put_document(group, "fit", nlohmann::json::parse(fit.dump()));  // equal content, new object
    tx.put_stage_hash("fit", fake_sha(3), "aaa");
    EXPECT_FALSE(tx.changed());
    tx.commit();
  }
  EXPECT_TRUE(file_bytes(store_) == before) << "an equal rewrite changed the store's bytes";
  {
    StoreTransaction tx(store_);
    tx.put_document(group, "fit", {{"law", "hertz"}, {"E_Pa", 7.2e10}});
    EXPECT_TRUE(tx.changed());
    tx.commit();
  }
  EXPECT_FALSE(file_bytes(store_) == before);
  EXPECT_EQ(Store::open(store_).get_document(group, "fit")->at("E_Pa").get<double>(), 7.2e10);
  {
    StoreTransaction tx(store_);
    tx.put_stage_hash("fit", fake_sha(3), "bbb");
    EXPECT_TRUE(tx.changed());
    tx.commit();
  }
  EXPECT_EQ(Store::open(store_).get_stage_hash("fit", fake_sha(3)), "bbb");
}

TEST_F(StoreTest, StoreStageHashesRoundTrip) {
  {
    StoreTransaction tx(store_);
    tx.put_stage_hash("fit", fake_sha(1), "aaa");
    tx.put_stage_hash("fit", fake_sha(1), "bbb");  // replaces
    tx.put_stage_hash("fit", "settings/with slash", "ccc");
    tx.put_stage_hash("diagnose", fake_sha(1), "ddd");
    EXPECT_THROW(tx.put_stage_hash("a/b", "k", "h"), StoreError);
    EXPECT_THROW(tx.put_stage_hash("fit", "", "h"), StoreError);
    tx.commit();
  }
  Store store = Store::open(store_);
  EXPECT_EQ(store.get_stage_hash("fit", fake_sha(1)), "bbb");
  EXPECT_EQ(store.get_stage_hash("fit", "settings/with slash"), "ccc");
  EXPECT_EQ(store.get_stage_hash("diagnose", fake_sha(1)), "ddd");
  EXPECT_FALSE(store.get_stage_hash("fit", fake_sha(2)).has_value());
  EXPECT_FALSE(store.get_stage_hash("dem", fake_sha(1)).has_value());
}

TEST_F(StoreTest, StoreBadFilesGetAMessageNamingThem) {
  auto message_of = [](auto&& action) {
    try {
      action();
    } catch (const StoreError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // Not HDF5 at all.
  std::ofstream(store_) << "time_s,normal_force_N\n0,0\n";
  std::string text = message_of([&] { Store::open(store_); });
  EXPECT_NE(text.find(store_.string()), std::string::npos) << text;
  EXPECT_NE(text.find("not an HDF5 file"), std::string::npos) << text;
  text = message_of([&] { StoreTransaction tx(store_); });
  EXPECT_NE(text.find(store_.string()), std::string::npos) << text;
  EXPECT_EQ(file_bytes(store_), "time_s,normal_force_N\n0,0\n");  // untouched
  EXPECT_EQ(temporaries_beside(store_), 0u);

  // HDF5, but not a store.
  fs::remove(store_);
  H5::H5File(store_.string(), H5F_ACC_TRUNC).createGroup("something");
  text = message_of([&] { Store::open(store_); });
  EXPECT_NE(text.find(store_.string()), std::string::npos) << text;
  EXPECT_NE(text.find("not a GrainCal store"), std::string::npos) << text;

  // A store cut short (a torn copy, a full disk).
  fs::remove(store_);
  {
    StoreTransaction tx(store_);
    tx.put_log(make_log(1, 20000), "v");
    tx.commit();
  }
  fs::resize_file(store_, fs::file_size(store_) / 2);
  text = message_of([&] { Store::open(store_).load_log(fake_sha(1)); });
  EXPECT_NE(text.find(store_.string()), std::string::npos) << text;

  fs::remove(store_);
  text = message_of([&] { Store::open(store_); });
  EXPECT_NE(text.find("no such store file"), std::string::npos) << text;
}

TEST_F(StoreTest, StoreUncommittedTransactionLeavesNothing) {
  {
    StoreTransaction tx(store_);
    tx.put_log(make_log(1, 10), "v");
  }
  EXPECT_FALSE(fs::exists(store_));
  EXPECT_EQ(temporaries_beside(store_), 0u);
}

TEST_F(StoreTest, StoreSameImportsGiveSameBytes) {
  for (const char* name : {"a.h5", "b.h5"}) {
    // a second apart: no timestamp of any object (the root group's included) may reach the
    // file, or stores written at different times differ
    if (std::string(name) == "b.h5") std::this_thread::sleep_for(std::chrono::milliseconds(1100));
    StoreTransaction tx(dir_ / name);
    tx.put_log(make_log(1, 300), "v");
    tx.put_log(make_log(2, 300), "v");
    tx.put_document("/fits/x", "hertz", {{"E_Pa", 7e10}});
    tx.commit();
  }
  EXPECT_TRUE(file_bytes(dir_ / "a.h5") == file_bytes(dir_ / "b.h5")) << "the two stores differ";
}

// ------------------------------------------------------------ atomicity under SIGKILL

namespace {

// In a child process: adds three large logs in one transaction and commits, killing
// itself with SIGKILL at `kill_at` (the n-th occurrence of that step), or never.
pid_t start_writer(const fs::path& store, std::string kill_at, int occurrence) {
  pid_t pid = ::fork();
  if (pid != 0) return pid;
  int seen = 0;
  TransactionOptions options;
  options.on_step = [&](std::string_view point) {
    if (point == kill_at && ++seen == occurrence) ::raise(SIGKILL);
  };
  try {
    StoreTransaction tx(store, options);
    for (unsigned n = 10; n < 13; ++n) tx.put_log(make_log(n, 200000), "v");
    tx.put_document("/fits/" + fake_sha(10), "hertz", {{"E_Pa", 1.0}});
    tx.commit();
  } catch (...) {
    ::_exit(3);
  }
  ::_exit(0);
}

int wait_for(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

}  // namespace

class StoreKillTest : public StoreTest {
 protected:
  void SetUp() override {
    StoreTest::SetUp();
    StoreTransaction tx(store_);
    tx.put_log(old_log_, "v");
    tx.put_stage_hash("fit", fake_sha(1), "old");
    tx.commit();
    old_bytes_ = file_bytes(store_);
  }
  // The store opens and holds exactly what it held before the killed write.
  void expect_old_store() {
    EXPECT_TRUE(file_bytes(store_) == old_bytes_) << "the store's bytes changed";
    Store store = Store::open(store_);
    ASSERT_EQ(store.list_logs().size(), 1u);
    expect_same_log(store.load_log(old_log_.source_sha256), old_log_);
    EXPECT_EQ(store.get_stage_hash("fit", fake_sha(1)), "old");
    EXPECT_FALSE(store.get_document("/fits/" + fake_sha(10), "hertz").has_value());
  }
  void expect_new_store() {
    Store store = Store::open(store_);
    ASSERT_EQ(store.list_logs().size(), 4u);
    expect_same_log(store.load_log(fake_sha(12)), make_log(12, 200000));
    EXPECT_EQ(store.get_document("/fits/" + fake_sha(10), "hertz"), (nlohmann::json{{"E_Pa", 1.0}}));
  }
  const ApparatusLog old_log_ = make_log(1, 500);
  std::string old_bytes_;
};

TEST_F(StoreKillTest, StoreKilledAtEachStepBeforeRenameKeepsOldStore) {
  const std::vector<std::pair<std::string, int>> points = {
      {"copied", 1}, {"log-written", 1}, {"log-written", 3}, {"index-written", 1}, {"closed", 1}, {"synced", 1}};
  for (const auto& [point, occurrence] : points) {
    SCOPED_TRACE(point + " #" + std::to_string(occurrence));
    int status = wait_for(start_writer(store_, point, occurrence));
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    EXPECT_EQ(temporaries_beside(store_), 1u);  // the dead writer's copy is left behind
    expect_old_store();
  }
  // The next writer removes the leftover copy before making its own.
  { StoreTransaction tx(store_); EXPECT_EQ(temporaries_beside(store_), 1u); }
  EXPECT_EQ(temporaries_beside(store_), 0u);
  expect_old_store();
}

TEST_F(StoreKillTest, StoreKilledAfterRenameHasNewStore) {
  int status = wait_for(start_writer(store_, "renamed", 1));
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(temporaries_beside(store_), 0u);
  expect_new_store();
}

TEST_F(StoreKillTest, StoreKilledAtRandomInstantsIsOldOrNew) {
  // Time one whole write, then kill writers at uniformly random instants within it.
  const auto begin = std::chrono::steady_clock::now();
  ASSERT_EQ(WEXITSTATUS(wait_for(start_writer(dir_ / "timing.h5", "", 0))), 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  fs::remove(dir_ / "timing.h5");
  std::mt19937 random(20261212);
  std::uniform_real_distribution<double> instant(0.0, seconds);
  int killed_mid_write = 0;
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    pid_t pid = start_writer(store_, "", 0);
    std::this_thread::sleep_for(std::chrono::duration<double>(instant(random)));
    ::kill(pid, SIGKILL);
    int status = wait_for(pid);
    if (WIFSIGNALED(status)) {
      ++killed_mid_write;
      if (file_bytes(store_) == old_bytes_) {
        expect_old_store();
        continue;
      }
    }
    expect_new_store();  // it got as far as the rename
    // Start the next trial from the old store again.
    StoreTransaction tx(store_);  // (also clears any leftover copy)
    fs::remove(store_);
    std::ofstream(store_, std::ios::binary) << old_bytes_;
  }
  EXPECT_GE(killed_mid_write, 4);  // most instants fall inside the write (slack for load)
}

TEST_F(StoreTest, StoreConcurrentWritersBothLand) {
  // Two writers at once: the directory lock serialises them, so neither's copy of the
  // store overwrites the other's log.
  std::vector<pid_t> writers;
  for (unsigned n = 20; n < 24; ++n) {
    pid_t pid = ::fork();
    if (pid == 0) {
      try {
        StoreTransaction tx(store_);
        tx.put_log(make_log(n, 100000), "v");
        tx.commit();
      } catch (...) {
        ::_exit(3);
      }
      ::_exit(0);
    }
    writers.push_back(pid);
  }
  for (pid_t pid : writers) EXPECT_EQ(WEXITSTATUS(wait_for(pid)), 0);
  Store store = Store::open(store_);
  EXPECT_EQ(store.list_logs().size(), 4u);
  for (unsigned n = 20; n < 24; ++n) EXPECT_TRUE(store.has_log(fake_sha(n))) << n;
}

// ------------------------------------------------------------ issue 18: identity, damage, links

namespace {

std::string message_of_store_error(const std::function<void()>& action) {
  try {
    action();
  } catch (const StoreError& e) {
    return e.what();
  }
  return "no error";
}

using graincal::test::corrupt_dataset;

bool has_fletcher32(const H5::DataSet& dataset) {
  const hid_t creation = H5Dget_create_plist(dataset.getId());
  const htri_t found = H5Pget_filter_by_id2(creation, H5Z_FILTER_FLETCHER32, nullptr, nullptr, nullptr, 0,
                                            nullptr, nullptr);
  H5Pclose(creation);
  return found >= 0;
}

}  // namespace

// A log is its bytes and its metadata: the same bytes again with another value of a key is
// refused, naming the key and both values, and the stored log keeps its own.
TEST_F(StoreTest, StoreSameBytesWithOtherMetadataIsRefusedNamingBothValues) {
  ApparatusLog log = make_log(1, 50);
  log.metadata["radius1_mm"] = "0.72";
  {
    StoreTransaction tx(store_);
    tx.put_log(log, "v");
    tx.commit();
  }
  ApparatusLog corrected = log;
  corrected.metadata["radius1_mm"] = "0.5";
  corrected.source_path = "elsewhere/LBS-1.csv";
  const std::string text = message_of_store_error([&] {
    StoreTransaction tx(store_);
    tx.put_log(corrected, "v");
  });
  EXPECT_NE(text.find(store_.string()), std::string::npos) << text;
  EXPECT_NE(text.find("radius1_mm"), std::string::npos) << text;
  EXPECT_NE(text.find("0.72"), std::string::npos) << text;
  EXPECT_NE(text.find("0.5"), std::string::npos) << text;
  EXPECT_EQ(Store::open(store_).load_log(log.source_sha256).metadata.at("radius1_mm"), "0.72");
  ApparatusLog moved = log;  // same bytes and metadata from another path: still the same log
  moved.source_path = "copy.csv";
  StoreTransaction tx(store_);
  EXPECT_FALSE(tx.put_log(moved, "v"));
}

// A result that says which metadata it was computed with cannot be attached to a stored
// log recorded with other metadata (graincal fit --radius1-mm 0.5 against a 0.72 mm log).
TEST_F(StoreTest, StoreRefusesAResultComputedWithOtherMetadata) {
  ApparatusLog log = make_log(2, 50);
  log.metadata["radius1_mm"] = "0.72";
  nlohmann::json fit = {{"E_Pa", 7e10}, {"metadata", log.metadata}};
  {
    StoreTransaction tx(store_);
    tx.put_log(log, "v");
    tx.put_document("/fits/" + log.source_sha256, "fit", fit);  // the stored metadata: fine
    tx.commit();
  }
  fit["metadata"]["radius1_mm"] = "0.5";
  fit["E_Pa"] = 9e10;
  for (const std::string& group : {"/fits/" + log.source_sha256, "/pipeline/fits/" + log.source_sha256}) {
    SCOPED_TRACE(group);
    const std::string text = message_of_store_error([&] {
      StoreTransaction tx(store_);
      tx.put_document(group, "fit", fit);
      tx.commit();
    });
    EXPECT_NE(text.find("radius1_mm"), std::string::npos) << text;
    EXPECT_NE(text.find("0.72"), std::string::npos) << text;
    EXPECT_NE(text.find("0.5"), std::string::npos) << text;
  }
  EXPECT_EQ(Store::open(store_).get_document("/fits/" + log.source_sha256, "fit")->at("E_Pa"), 7e10);
}

// 4 KiB of garbage inside a channel: reading the log fails naming the store and the log,
// and no later transaction copies the damaged store forward.
TEST_F(StoreTest, StoreDamagedLogIsRefusedOnReadAndOnCopy) {
  const ApparatusLog log = make_log(1, 4000);
  {
    StoreTransaction tx(store_);
    tx.put_log(log, "v");
    tx.put_log(make_log(2, 100), "v");
    tx.commit();
  }
  corrupt_dataset(store_, "/logs/" + log.source_sha256 + "/normal_force_N");
  const std::string damaged = file_bytes(store_);
  std::string text = message_of_store_error([&] { Store::open(store_).load_log(log.source_sha256); });
  EXPECT_NE(text.find(store_.string()), std::string::npos) << text;
  EXPECT_NE(text.find(log.source_sha256), std::string::npos) << text;
  text = message_of_store_error([&] {
    StoreTransaction tx(store_);
    tx.put_log(make_log(3, 10), "v");
    tx.commit();
  });
  EXPECT_NE(text.find(store_.string()), std::string::npos) << text;
  EXPECT_NE(text.find(log.source_sha256), std::string::npos) << text;
  EXPECT_NE(text.find("LBS-1.csv"), std::string::npos) << text;
  EXPECT_TRUE(file_bytes(store_) == damaged) << "the damaged store was rewritten";
  EXPECT_EQ(temporaries_beside(store_), 0u);
}

// New datasets carry HDF5's Fletcher32 checksum, so HDF5 itself refuses a damaged chunk.
TEST_F(StoreTest, StoreDatasetsCarryFletcher32) {
  const ApparatusLog log = make_log(1, 3000);
  {
    StoreTransaction tx(store_);
    tx.put_log(log, "v");
    tx.put_array("/fits/x", "residual_N", log.normal_force_N, "N");
    tx.commit();
  }
  {
    H5::H5File file(store_.string(), H5F_ACC_RDONLY);
    for (const char* name : {"time_s", "normal_force_N", "tangential_force_N", "phases"})
      EXPECT_TRUE(has_fletcher32(file.openDataSet("/logs/" + log.source_sha256 + "/" + name))) << name;
    EXPECT_TRUE(has_fletcher32(file.openDataSet("/fits/x/residual_N")));
  }
  corrupt_dataset(store_, "/fits/x/residual_N");
  const std::string text = message_of_store_error([&] { Store::open(store_).get_array("/fits/x", "residual_N"); });
  EXPECT_NE(text.find("Fletcher32"), std::string::npos) << text;
}

// A store reached through a symbolic link: the link stays a link and its target gets the
// write, also when the link is in another folder or points at a store not yet made.
TEST_F(StoreTest, StoreThroughASymlinkWritesItsTarget) {
  {
    StoreTransaction tx(store_);
    tx.put_log(make_log(1, 10), "v");
    tx.commit();
  }
  fs::create_directories(dir_ / "links");
  const fs::path link = dir_ / "links" / "S.h5";
  fs::create_symlink(store_, link);
  {
    StoreTransaction tx(link);
    EXPECT_TRUE(tx.put_log(make_log(2, 10), "v"));
    tx.commit();
  }
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(Store::open(store_).list_logs().size(), 2u);
  const fs::path dangling = dir_ / "links" / "new.h5";
  fs::create_symlink("../later.h5", dangling);
  {
    StoreTransaction tx(dangling);
    tx.put_log(make_log(3, 10), "v");
    tx.commit();
  }
  EXPECT_TRUE(fs::is_symlink(dangling));
  EXPECT_EQ(Store::open(dir_ / "later.h5").list_logs().size(), 1u);
}

// A change HDF5 cannot see (the data rewritten through the HDF5 API, so the Fletcher32
// checksums are recomputed) is still caught: the data no longer match their content hash.
TEST_F(StoreTest, StoreContentHashCatchesWhatChecksumsAccept) {
  const ApparatusLog log = make_log(1, 600);
  {
    StoreTransaction tx(store_);
    tx.put_log(log, "v");
    tx.commit();
  }
  {
    H5::H5File file(store_.string(), H5F_ACC_RDWR);
    std::vector<double> forces = log.normal_force_N;
    forces[17] = 5e307;
    file.openDataSet("/logs/" + log.source_sha256 + "/normal_force_N").write(forces.data(), H5::PredType::NATIVE_DOUBLE);
  }
  const std::string text = message_of_store_error([&] { Store::open(store_).load_log(log.source_sha256); });
  EXPECT_NE(text.find("content_sha256"), std::string::npos) << text;
  EXPECT_NE(text.find("LBS-1.csv"), std::string::npos) << text;
}

// verify() reads everything and names each damaged log and result, the others ok.
TEST_F(StoreTest, StoreVerifyNamesEachDamagedObject) {
  const ApparatusLog damaged = make_log(1, 3000), intact = make_log(2, 3000);
  {
    StoreTransaction tx(store_);
    tx.put_log(damaged, "v");
    tx.put_log(intact, "v");
    tx.put_array("/fits/x", "residual_N", intact.normal_force_N, "N");
    tx.put_document("/fits/x", "fit", {{"E_Pa", 7e10}});
    tx.commit();
  }
  EXPECT_TRUE(Store::open(store_).verify().ok());
  corrupt_dataset(store_, "/logs/" + damaged.source_sha256 + "/time_s");
  corrupt_dataset(store_, "/fits/x/residual_N");
  const VerifyReport report = Store::open(store_).verify();
  EXPECT_FALSE(report.ok());
  EXPECT_EQ(report.damaged_logs(), 1u);
  ASSERT_EQ(report.logs.size(), 2u);
  EXPECT_EQ(report.logs[0].entry.sha256, damaged.source_sha256);
  EXPECT_NE(report.logs[0].problem.find("time_s"), std::string::npos) << report.logs[0].problem;
  EXPECT_TRUE(report.logs[1].problem.empty()) << report.logs[1].problem;
  ASSERT_EQ(report.other_problems.size(), 1u);
  EXPECT_NE(report.other_problems[0].find("/fits/x/residual_N"), std::string::npos) << report.other_problems[0];
}

// A killed writer's copy is removed by the next transaction, which says which it removed.
TEST_F(StoreTest, StoreLeftoverCopiesAreRemovedAndListed) {
  const fs::path leftover = dir_ / (temporary_prefix(store_) + "AbC123");
  std::ofstream(leftover) << "half a store";
  EXPECT_EQ(temporaries_of(resolve_store_target(store_)).size(), 1u);
  StoreTransaction tx(store_);
  ASSERT_EQ(tx.removed_leftovers().size(), 1u);
  EXPECT_EQ(tx.removed_leftovers()[0].filename(), leftover.filename());
  EXPECT_FALSE(fs::exists(leftover));
}
