#pragma once
// Is a fit residual white noise, or does it carry structure a model lacks?
// Input: standardised residuals z_i = r_i/σ_i in time order, with each point's force and
// time. Five tests (GSL distributions), each a p-value under "independent noise":
//   runs         Wald–Wolfowitz runs test on the signs of z (zeros dropped: quantised
//                readings give exact zeros); one-sided, too FEW runs = positive correlation.
//                Normal approximation, Wald & Wolfowitz (1940) Ann. Math. Stat. 11, 147.
//   ljung_box    Q = n(n+2) Σ_{k≤h} ρ_k²/(n−k), χ²_h; h = min(20, n/5). Ljung & Box (1978).
//   trend_force  one-way ANOVA F-test of the means of z in K equal-count bins of force.
//   trend_time   the same in bins of time. K = clamp(n/60, 4, 20).
//   spectral     Fisher's g = max periodogram ordinate / their sum (mean removed, FFT over
//                the first n' points, n' the largest 2^a 3^b 5^c <= n: an FFT of any other
//                length is O(n^2) in GSL);
//                p = min(1, m(1−g)^{m−1}), the first term of Fisher's (1929) exact series
//                (an upper bound, accurate where p is small).
// Verdict: "white" iff every test's p > α/5 (Bonferroni over the five tests), α = 0.01 by
// default; the verdict's p-value is min(1, 5·min p). Quantisation (0.02 N, 0.01 µm) makes
// residuals discrete; runs ignore exact zeros, and the diagnosis collapses runs of rows
// that read the same quantised force (lib/diagnosis/diagnosis.hpp) before testing.
#include <string>
#include <vector>

namespace graincal::diagnosis {

struct ResidualTest {
  std::string name;
  double statistic = 0;
  double p_value = 1;
  std::string detail;
};

struct ResidualTestSettings {
  double alpha = 0.01;
  int max_lags = 20;
  int min_bins = 4, max_bins = 20;
  int rows_per_bin = 60;
};

struct BinMean {
  double lo = 0, hi = 0;  // covariate range of the bin
  double mean_z = 0;      // mean standardised residual
  double mean_r = 0;      // mean raw residual (residual units)
  std::size_t n = 0;
};

struct ResidualVerdict {
  bool white = true;
  double p_value = 1;  // Bonferroni-adjusted smallest p
  std::vector<ResidualTest> tests;
  std::vector<BinMean> force_bins, time_bins;  // for "where" when structured
  double peak_period_s = 0;                    // period of the largest periodogram ordinate
  const char* verdict() const { return white ? "white" : "structured"; }
};

// z, raw r, force and time of the same points, time-ordered. n < 20: white, p = 1,
// with a test entry saying there are too few points.
ResidualVerdict test_residuals(const std::vector<double>& z, const std::vector<double>& r,
                               const std::vector<double>& force, const std::vector<double>& time,
                               const ResidualTestSettings& settings = {});

// Single tests, for unit tests and reuse.
ResidualTest runs_test(const std::vector<double>& z);
ResidualTest ljung_box_test(const std::vector<double>& z, int lags);
ResidualTest binned_means_test(const std::vector<double>& z, const std::vector<double>& covariate, int bins,
                               const char* name, std::vector<BinMean>* means = nullptr,
                               const std::vector<double>* raw = nullptr);
// dt: sampling step for the period of the peak (0: in samples).
ResidualTest fisher_g_test(const std::vector<double>& z, double dt, double* peak_period = nullptr);

}  // namespace graincal::diagnosis
