// Store speed: writing logs in one transaction, the fixed cost of a transaction on a
// store of a given size (file copy + fsync + rename), and reading a log back.
//   build-X/bench/bench_store --benchmark_min_time=1
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <random>

#include "data_formats/store/store.hpp"

namespace fs = std::filesystem;
using namespace graincal;

namespace {

fs::path scratch(const char* name) {
  fs::path dir = fs::temp_directory_path() / ("graincal-bench-store-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

ApparatusLog synthetic_log(unsigned n, std::size_t rows) {
  ApparatusLog log;
  char sha[65];
  std::snprintf(sha, sizeof sha, "%064x", n + 1);
  log.source_sha256 = sha;
  log.source_path = "bench-" + std::to_string(n) + ".csv";
  log.radius1_m = log.radius2_m = 0.7e-3;
  log.metadata = {{"operator", "bench"}, {"sample_rate_Hz", "100"}};
  std::mt19937_64 random(n);
  std::normal_distribution<double> noise;
  for (std::size_t i = 0; i < rows; ++i) {
    log.time_s.push_back(0.01 * static_cast<double>(i));
    log.normal_disp_m.push_back(noise(random));
    log.normal_force_N.push_back(noise(random));
    log.tangential_disp_m.push_back(noise(random));
    log.tangential_force_N.push_back(noise(random));
  }
  log.phases = {{PhaseKind::load, 0, rows, 0}};
  return log;
}

// Six logs of range(0) rows into a fresh store, one transaction, committed.
void BM_StoreImportSixLogs(benchmark::State& state) {
  const auto rows = static_cast<std::size_t>(state.range(0));
  std::vector<ApparatusLog> logs;
  for (unsigned n = 0; n < 6; ++n) logs.push_back(synthetic_log(n, rows));
  const fs::path path = scratch("import.h5");
  for (auto _ : state) {
    fs::remove(path);
    store::StoreTransaction tx(path);
    for (const auto& log : logs) tx.put_log(log, "bench");
    tx.commit();
  }
  state.SetItemsProcessed(state.iterations() * 6 * static_cast<long>(rows));
  state.counters["store_MB"] = static_cast<double>(fs::file_size(path)) / 1e6;
}
BENCHMARK(BM_StoreImportSixLogs)->Arg(3000)->Arg(100000)->Unit(benchmark::kMillisecond);

// One small write (a stage hash) on an existing store of about range(0) MB: the cost
// every transaction pays for atomicity (copy, fsync, rename).
void BM_StoreSmallTransaction(benchmark::State& state) {
  const fs::path path = scratch("existing.h5");
  fs::remove(path);
  {
    store::StoreTransaction tx(path);
    const std::size_t rows = static_cast<std::size_t>(state.range(0)) * 1000000 / 40 / 4;
    for (unsigned n = 0; n < 4; ++n) tx.put_log(synthetic_log(n, rows), "bench");
    tx.commit();
  }
  int i = 0;
  for (auto _ : state) {
    store::StoreTransaction tx(path);
    tx.put_stage_hash("bench", "key", std::to_string(i++));
    tx.commit();
  }
  state.counters["store_MB"] = static_cast<double>(fs::file_size(path)) / 1e6;
}
BENCHMARK(BM_StoreSmallTransaction)->Arg(1)->Arg(100)->Unit(benchmark::kMillisecond);

void BM_StoreLoadLog(benchmark::State& state) {
  const auto rows = static_cast<std::size_t>(state.range(0));
  const fs::path path = scratch("load.h5");
  fs::remove(path);
  const ApparatusLog log = synthetic_log(0, rows);
  {
    store::StoreTransaction tx(path);
    tx.put_log(log, "bench");
    tx.commit();
  }
  store::Store store = store::Store::open(path);
  for (auto _ : state) benchmark::DoNotOptimize(store.load_log(log.source_sha256));
  state.SetItemsProcessed(state.iterations() * static_cast<long>(rows));
}
BENCHMARK(BM_StoreLoadLog)->Arg(3000)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  fs::remove_all(scratch("x").parent_path());
  return 0;
}
