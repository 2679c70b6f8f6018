#pragma once
// Honest intervals, judged over a family of seeds: how often the 95 % interval holds the
// truth (against a binomial floor with a stated false-alarm rate), and whether the stated
// standard error matches the scatter of the estimates over the seeds (a second method).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "lib/fit/fit_summary.hpp"

namespace graincal::test {

struct Coverage {
  int hits = 0, n = 0;
  std::vector<double> estimates, std_errors;
  void add(const fit::FitSummary& s, const char* name, double truth) {
    const auto* p = s.find(name);
    ASSERT_NE(p, nullptr) << name;
    ++n;
    hits += p->ci95_low <= truth && truth <= p->ci95_high;
    estimates.push_back(p->value);
    std_errors.push_back(p->std_error);
  }
  // The scatter of the estimates over the seeds (Monte Carlo) over the rms stated std error.
  double scatter_ratio() const {
    double m = 0, ss = 0, se2 = 0;
    for (double e : estimates) m += e / double(n);
    for (double e : estimates) ss += (e - m) * (e - m);
    for (double s : std_errors) se2 += s * s / double(n);
    return std::sqrt(ss / double(n - 1)) / std::sqrt(se2);
  }
};

// The fewest hits of n honest 95 % intervals that still passes: P(hits < min) <= `alarm`
// (binomial tail, so the false-alarm rate is stated, whatever n is). n = 20, 2 %: 17.
inline int min_hits(int n, double alarm = 0.02) {
  for (int k = n; k >= 0; --k) {  // P(X <= k - 1), X ~ Binomial(n, 0.95)
    double tail = 0;
    for (int x = 0; x < k; ++x)
      tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(x + 1.0) - std::lgamma(n - x + 1.0) + x * std::log(0.95) +
                       (n - x) * std::log(0.05));
    if (tail <= alarm) return k;
  }
  return 0;
}

// Coverage by the rule above, and the Monte-Carlo scatter over the stated error within
// [0.6, 1.5] (chi-square with 19 degrees of freedom: 0.4 % + 0.15 % false alarms).
inline void expect_honest(const Coverage& c, const std::string& what) {
  ASSERT_GE(c.n, 10) << what << ": too few usable fits to judge their intervals";
  EXPECT_GE(c.hits, min_hits(c.n)) << what << ": the 95 % interval holds the truth in " << c.hits << " of " << c.n;
  const double r = c.scatter_ratio();
  EXPECT_GT(r, 0.6) << what << ": the stated standard error is larger than the scatter over seeds (" << r << ")";
  EXPECT_LT(r, 1.5) << what << ": the stated standard error is smaller than the scatter over seeds (" << r << ")";
  std::printf("%s: truth inside the 95 %% interval in %d of %d seeds; scatter / stated error %.3f\n", what.c_str(),
              c.hits, c.n, r);
}

}  // namespace graincal::test
