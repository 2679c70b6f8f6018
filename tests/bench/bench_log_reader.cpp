// Reading a 1,000,000-row canonical log (~40 MB) end to end: file bytes, SHA-256,
// parse, unit conversion and phase segmentation. Target: median < 0.5 s.
//   build-reader/bench/bench_log_reader --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>

#include "data_formats/log/log_reader.hpp"

namespace {

// A bench-like normal test: approach, Hertz loading to 10 N, unloading; quantised noise.
std::filesystem::path write_canonical_log(std::size_t rows) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("graincal-bench-log-" + std::to_string(::getpid()) + ".csv");
  std::ofstream out(path, std::ios::binary);
  out << "# graincal-log: 1\n# test: normal\n# specimen: BENCH\n# material: quartz\n"
         "# radius1_mm: 0.72\n# radius2_mm: 0.81\n# poisson: 0.12\n"
         "time_s,normal_disp_um,normal_force_N,tangential_disp_um,tangential_force_N\n";
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise_f(0.0, 0.004), noise_d(0.0, 0.0035);
  const std::size_t turn = rows / 2;
  const double step_um = 14.0 / static_cast<double>(rows);
  char line[128];
  for (std::size_t i = 0; i < rows; ++i) {
    const double arm = (i < turn ? i : 2 * turn - i) * step_um;
    const double overlap = std::max(0.0, arm - 2.0);
    const double f = 10.0 * std::pow(overlap / 5.0, 1.5);
    const double d = std::round((arm + noise_d(rng)) / 0.01) * 0.01;
    const double fq = std::round((f + noise_f(rng)) / 0.02) * 0.02;
    const int n = std::snprintf(line, sizeof line, "%.1f,%.2f,%.2f,0,0\n", 0.5 * static_cast<double>(i), d, fq);
    out.write(line, n);
  }
  return path;
}

void BM_ReadCanonicalLog(benchmark::State& state) {
  const auto rows = static_cast<std::size_t>(state.range(0));
  const auto path = write_canonical_log(rows);
  const auto bytes = std::filesystem::file_size(path);
  for (auto _ : state) {
    graincal::ApparatusLog log = graincal::read_apparatus_log(path);
    if (log.rows() != rows) state.SkipWithError("wrong row count");
    benchmark::DoNotOptimize(log.normal_force_N.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
  state.counters["rows"] = static_cast<double>(rows);
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReadCanonicalLog)->Arg(1'000'000)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
