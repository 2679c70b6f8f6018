// Fit benchmark: per bench log, the wall time of read + fit + covariance (the whole
// `graincal fit` work for one log, minus writing JSON), median over repeats.
// Peer: tests/bench/fit_scipy.py (scipy.optimize.curve_fit on the same models and data);
// run both with tests/bench/run_fit_benchmark.sh. Besides the wall median it prints the
// median process CPU time per log (CLOCK_PROCESS_CPUTIME_ID), the figure that stays
// repeatable when the machine is shared (wall time then mostly measures waiting).
//   bench_fit [LOG_DIR (default tests/data/bench, from the repo root)] [REPEATS] [--detail] [--trim-heap]
//             [--keep-blas-threads]
// prints one line per log and the total medians (ms); --detail adds solver iterations,
// --trim-heap leaves glibc's heap trimming on (graincal fit turns it off, see below),
// --keep-blas-threads leaves OpenBLAS's spinning worker pool running (graincal fit stops it).
#include <glog/logging.h>
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "lib/fit/blas_threads.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"

namespace {

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * double(ts.tv_sec) + 1e-6 * double(ts.tv_nsec);
}

void keep_freed_heap() {
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_TOP_PAD, 16 << 20);
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  FLAGS_minloglevel = 3;
  // As `graincal fit` does (tools/commands/fit.cpp): keep freed heap for the next log instead
  // of handing it back to the OS and faulting it in again (the page faults cost more than the
  // fit). --trim-heap measures glibc's default behaviour instead.
  bool trim_heap = false, detail = false, keep_blas_threads = false;
  for (int a = 3; a < argc; ++a) {
    trim_heap = trim_heap || std::string(argv[a]) == "--trim-heap";
    detail = detail || std::string(argv[a]) == "--detail";
    keep_blas_threads = keep_blas_threads || std::string(argv[a]) == "--keep-blas-threads";
  }
  if (!trim_heap) keep_freed_heap();
  // As `graincal fit` does: stop OpenBLAS's load-time worker pool, which would otherwise
  // busy-wait beside the fits for its first ~0.1 s (lib/fit/blas_threads.hpp);
  // --keep-blas-threads measures with it.
  if (!keep_blas_threads) graincal::fit::release_idle_blas_threads();
  const std::string log_dir = argc > 1 ? argv[1] : "tests/data/bench";
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 30;
  const char* logs[] = {"LBS-N01.csv", "LBS-N02.csv", "LBS-N03.csv", "LBS-T02.csv", "LBS-T05.csv", "LBS-T10.csv"};
  double total = 0, total_cpu = 0;
  for (const char* name : logs) {
    const std::string path = log_dir + "/" + name;
    std::vector<double> ms, cpu;
    double check = 0;
    for (int r = 0; r < repeats; ++r) {
      const double c0 = cpu_ms();
      const auto t0 = std::chrono::steady_clock::now();
      const auto log = graincal::read_apparatus_log(path);
      if (log.test == graincal::TestKind::normal) {
        const auto f = graincal::fit::fit_normal_test(log);
        check = f.summary.find("E_Pa")->value;
        if (detail && r == 0) std::printf("  %s normal: %d iterations (last pass)\n", name, f.summary.iterations);
      } else {
        const auto f = graincal::fit::fit_tangential_test(log);
        check = f.combined.find("delta_slip_m")->value;
        if (detail && r == 0)
          for (const auto& leg : f.legs)
            std::printf("  %s leg %zu: %d iterations (last pass), combined %d\n", name, leg.leg.index,
                        leg.summary.iterations, f.combined.iterations);
      }
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      cpu.push_back(cpu_ms() - c0);
    }
    const double wall = median(ms), cpu_median = median(cpu);
    total += wall;
    total_cpu += cpu_median;
    std::printf("cpp %s median_ms %.3f cpu_ms %.3f result %.6g\n", name, wall, cpu_median, check);
  }
  std::printf("cpp TOTAL median_ms %.3f cpu_ms %.3f\n", total, total_cpu);
  return 0;
}
