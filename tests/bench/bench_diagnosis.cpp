// Diagnosis speed: one ~3,000-row virtual normal log (base fit + candidate search), and a
// batch of logs over 2 threads. Logs are simulated before timing.
//   build-x/bench/bench_diagnosis [--logs 1000] [--threads 2] [--singles 15]
// Prints the median of single-log runs and the batch wall time (targets: < 20 ms one log,
// < 20 s for 1,000 logs on 2 cores), each with the process CPU time beside it (std::clock:
// all threads), which is what to compare on a machine others are using.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <thread>
#include <vector>

#include <glog/logging.h>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/diagnosis/diagnosis.hpp"
#include "lib/fit/blas_threads.hpp"

using namespace graincal;

int main(int argc, char** argv) {
  FLAGS_minloglevel = 3;
  graincal::fit::release_idle_blas_threads();  // as graincal's main does
  int logs = 1000, threads = 2, singles = 15;
  for (int i = 1; i + 1 < argc; ++i) {
    if (!std::strcmp(argv[i], "--logs")) logs = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--singles")) singles = std::atoi(argv[i + 1]);
  }
  // A mix like a campaign: clean logs and logs with one effect.
  std::vector<ApparatusLog> pool;
  for (int k = 0; k < 8; ++k) {
    apparatus::Config c = apparatus::lbs_normal_test(100 + k);
    if (k % 4 == 1) c.effects.normal_compliance_m_per_N = 3e-8;
    if (k % 4 == 2) c.effects.normal_drift_m_per_s = 2e-10;
    if (k % 4 == 3) c.effects.normal_force_baseline_N = 0.1;
    pool.push_back(apparatus::simulate_apparatus(c).log);
  }
  std::printf("log rows: %zu\n", pool[0].rows());
  using clock = std::chrono::steady_clock;
  std::vector<double> ms, cpu_ms;
  for (int i = 0; i < singles; ++i) {
    const auto t0 = clock::now();
    const std::clock_t c0 = std::clock();
    const auto r = diagnosis::diagnose(pool[std::size_t(i) % pool.size()]);
    cpu_ms.push_back(1e3 * double(std::clock() - c0) / CLOCKS_PER_SEC);
    ms.push_back(std::chrono::duration<double, std::milli>(clock::now() - t0).count());
    if (!r.usable) std::printf("unusable: %s\n", r.message.c_str());
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu_ms.begin(), cpu_ms.end());
  std::printf("single log: median %.1f ms (min %.1f, max %.1f) over %d runs; CPU median %.1f ms\n", ms[ms.size() / 2],
              ms.front(), ms.back(), singles, cpu_ms[cpu_ms.size() / 2]);
  std::atomic<int> next{0};
  const auto t0 = clock::now();
  const std::clock_t c0 = std::clock();
  std::vector<std::thread> workers;
  for (int w = 0; w < threads; ++w)
    workers.emplace_back([&] {
      for (int i = next++; i < logs; i = next++) (void)diagnosis::diagnose(pool[std::size_t(i) % pool.size()]);
    });
  for (auto& w : workers) w.join();
  const double s = std::chrono::duration<double>(clock::now() - t0).count();
  const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  std::printf("batch: %d logs on %d threads in %.2f s (%.1f ms/log); CPU %.2f s (%.1f ms/log)\n", logs, threads, s,
              1e3 * s / logs, cpu, 1e3 * cpu / logs);
  return 0;
}
