// release_idle_blas_threads() (lib/fit/blas_threads.hpp): OpenBLAS's load-time worker pool
// is stopped (no worker threads left in the process), and a later threaded BLAS call, as
// CHOLMOD makes in the DEM and G_max paths, gets its full pool back and the right answer.
#include <gtest/gtest.h>
#include <dlfcn.h>

#include <filesystem>
#include <random>
#include <vector>

#include "lib/fit/blas_threads.hpp"

namespace {

std::size_t thread_count() {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}

using Dgemm = void (*)(const char*, const char*, const int*, const int*, const int*, const double*, const double*,
                       const int*, const double*, const int*, const double*, double*, const int*);
using GetThreads = int (*)();

}  // namespace

TEST(FitBlasThreads, PoolStopsAndComesBackForTheNextThreadedCall) {
  // This test links nothing that needs BLAS; load OpenBLAS as CHOLMOD's dependency would
  // (its pool starts at load time, as in graincal).
  if (!dlsym(RTLD_DEFAULT, "openblas_get_num_threads")) dlopen("libopenblas.so.0", RTLD_NOW | RTLD_GLOBAL);
  const auto get_threads = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  const auto dgemm = reinterpret_cast<Dgemm>(dlsym(RTLD_DEFAULT, "dgemm_"));
  if (!get_threads || !dgemm) GTEST_SKIP() << "no OpenBLAS loaded in this process";
  const int pool = get_threads();
  if (pool < 2) GTEST_SKIP() << "OpenBLAS runs single-threaded here (" << pool << " thread)";
  const std::size_t before = thread_count();
  ASSERT_TRUE(graincal::fit::release_idle_blas_threads());
  const std::size_t after = thread_count();
  EXPECT_EQ(before - after, static_cast<std::size_t>(pool - 1)) << "the pool's workers did not stop";

  // A product big enough for OpenBLAS to split across its threads, checked element-wise.
  const int n = 384;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> a(n * n), b(n * n), c(n * n, 0.0);
  for (auto& x : a) x = u(rng);
  for (auto& x : b) x = u(rng);
  const double one = 1, zero = 0;
  dgemm("N", "N", &n, &n, &n, &one, a.data(), &n, b.data(), &n, &zero, c.data(), &n);
  EXPECT_EQ(thread_count(), before) << "the next threaded BLAS call did not get its pool back";
  EXPECT_EQ(get_threads(), pool);
  for (int i : {0, 17, n - 1})
    for (int j : {0, 101, n - 1}) {
      double ref = 0;
      for (int k = 0; k < n; ++k) ref += a[i + k * n] * b[k + j * n];
      EXPECT_NEAR(c[i + j * n], ref, 1e-12 * n);
    }
  // Releasing twice, or with the pool already down, is harmless.
  EXPECT_TRUE(graincal::fit::release_idle_blas_threads());
  EXPECT_TRUE(graincal::fit::release_idle_blas_threads());
  EXPECT_EQ(thread_count(), after);
}
