// Honest intervals: over many seeds of the virtual apparatus (only declared physics),
// each parameter's 95 % interval must contain the truth in 90–99 % of the fits.
// A too-narrow interval (over-confident) or a too-wide one (useless) both fail.
#include <gtest/gtest.h>

#include <iostream>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"

using namespace graincal;

namespace {

constexpr int kSeeds = 60;

bool covers(const fit::FitSummary& s, const char* name, double truth) {
  const auto* p = s.find(name);
  return p && p->ci95_low <= truth && truth <= p->ci95_high;
}

void expect_coverage(int hits, int n, const char* what) {
  const double c = double(hits) / double(n);
  std::cout << what << ": 95 % interval covers the truth in " << hits << "/" << n << " = " << c << "\n";
  EXPECT_GE(c, 0.90) << what;
  EXPECT_LE(c, 0.99) << what;
}

}  // namespace

TEST(FitCoverage, NormalIntervalsCoverTruth) {
  int n = 0, E_hits = 0, d0_hits = 0;
  for (int seed = 1000; seed < 1000 + kSeeds; ++seed) {
    auto run = apparatus::simulate_apparatus(apparatus::lbs_normal_test(seed));
    const auto r = fit::fit_normal_test(run.log);
    ASSERT_TRUE(r.summary.usable) << "seed " << seed << ": " << r.summary.message;
    ++n;
    E_hits += covers(r.summary, "E_Pa", run.truth["E_Pa"]);
    d0_hits += covers(r.summary, "plastic_offset_m", run.truth["plastic_offset_m"]);
  }
  expect_coverage(E_hits, n, "E_Pa");
  expect_coverage(d0_hits, n, "plastic_offset_m");
}

TEST(FitCoverage, TangentialIntervalsCoverTruth) {
  int n = 0, mu_hits = 0, ds_hits = 0, k_hits = 0;
  const double forces[] = {2.0, 5.0, 10.0};
  for (int seed = 2000; seed < 2000 + kSeeds; ++seed) {
    const double N = forces[seed % 3];
    auto run = apparatus::simulate_apparatus(apparatus::lbs_tangential_test(N, seed));
    const auto r = fit::fit_tangential_test(run.log);
    ASSERT_FALSE(r.legs.empty());
    const auto& s = r.legs[0].summary;  // the virgin leg
    ASSERT_TRUE(s.usable) << "seed " << seed << ": " << s.message;
    ++n;
    mu_hits += covers(s, "mu", run.truth["mu"]);
    ds_hits += covers(s, "delta_slip_m", run.truth["delta_slip_m"]);
    k_hits += covers(s, "kt0_N_per_m", run.truth["kt0_N_per_m"]);
  }
  expect_coverage(mu_hits, n, "mu");
  expect_coverage(ds_hits, n, "delta_slip_m");
  expect_coverage(k_hits, n, "kt0_N_per_m");
}
