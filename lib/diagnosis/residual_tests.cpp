#include "lib/diagnosis/residual_tests.hpp"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_fft_real.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace graincal::diagnosis {

namespace {
std::string fmt(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}
}  // namespace

ResidualTest runs_test(const std::vector<double>& z) {
  ResidualTest t{"runs", 0, 1, ""};
  std::size_t n1 = 0, n2 = 0, runs = 0;
  int last = 0;
  for (double v : z) {
    if (v == 0.0) continue;
    const int s = v > 0 ? 1 : -1;
    (s > 0 ? n1 : n2)++;
    if (s != last) ++runs, last = s;
  }
  const double a = double(n1), b = double(n2), n = a + b;
  if (n1 < 2 || n2 < 2) {
    t.detail = "fewer than two residuals of one sign: all on one side of the fit";
    t.p_value = n >= 20 ? 0.0 : 1.0;
    t.statistic = -1e9;
    return t;
  }
  const double mean = 2 * a * b / n + 1;
  const double var = 2 * a * b * (2 * a * b - n) / (n * n * (n - 1));
  t.statistic = (double(runs) - mean) / std::sqrt(var);
  t.p_value = gsl_cdf_ugaussian_P(t.statistic);
  t.detail = std::to_string(runs) + " runs, expected " + fmt(mean) + " (" + std::to_string(n1) + " +, " +
             std::to_string(n2) + " -)";
  return t;
}

ResidualTest ljung_box_test(const std::vector<double>& z, int lags) {
  ResidualTest t{"ljung_box", 0, 1, ""};
  const std::size_t n = z.size();
  const double mean = std::accumulate(z.begin(), z.end(), 0.0) / double(n);
  double c0 = 0;
  for (double v : z) c0 += (v - mean) * (v - mean);
  if (!(c0 > 0)) {
    t.detail = "residual constant";
    return t;
  }
  double q = 0, rho1 = 0;
  for (int k = 1; k <= lags; ++k) {
    double c = 0;
    for (std::size_t i = std::size_t(k); i < n; ++i) c += (z[i] - mean) * (z[i - k] - mean);
    const double rho = c / c0;
    if (k == 1) rho1 = rho;
    q += rho * rho / double(n - std::size_t(k));
  }
  q *= double(n) * double(n + 2);
  t.statistic = q;
  t.p_value = gsl_cdf_chisq_Q(q, lags);
  t.detail = "Q = " + fmt(q) + " over " + std::to_string(lags) + " lags, lag-1 autocorrelation " + fmt(rho1);
  return t;
}

ResidualTest binned_means_test(const std::vector<double>& z, const std::vector<double>& covariate, int bins,
                               const char* name, std::vector<BinMean>* means, const std::vector<double>* raw) {
  ResidualTest t{name, 0, 1, ""};
  const std::size_t n = z.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return covariate[a] < covariate[b]; });
  const double grand = std::accumulate(z.begin(), z.end(), 0.0) / double(n);
  double between = 0, within = 0;
  std::vector<BinMean> out;
  for (int k = 0; k < bins; ++k) {
    const std::size_t b = n * std::size_t(k) / std::size_t(bins), e = n * std::size_t(k + 1) / std::size_t(bins);
    if (e <= b) continue;
    BinMean m;
    m.n = e - b;
    m.lo = covariate[order[b]];
    m.hi = covariate[order[e - 1]];
    for (std::size_t i = b; i < e; ++i) m.mean_z += z[order[i]], m.mean_r += raw ? (*raw)[order[i]] : 0.0;
    m.mean_z /= double(m.n);
    m.mean_r /= double(m.n);
    for (std::size_t i = b; i < e; ++i) within += (z[order[i]] - m.mean_z) * (z[order[i]] - m.mean_z);
    between += double(m.n) * (m.mean_z - grand) * (m.mean_z - grand);
    out.push_back(m);
  }
  const double k = double(out.size());
  if (k < 2 || !(within > 0) || double(n) <= k) {
    t.detail = "not enough distinct points";
    return t;
  }
  t.statistic = (between / (k - 1)) / (within / (double(n) - k));
  t.p_value = gsl_cdf_fdist_Q(t.statistic, k - 1, double(n) - k);
  t.detail = "F = " + fmt(t.statistic) + " on (" + fmt(k - 1) + ", " + fmt(double(n) - k) + ") over " +
             std::to_string(out.size()) + " bins";
  if (means) *means = out;
  return t;
}

namespace {
// The largest m <= n whose prime factors are 2, 3 and 5: GSL's mixed-radix FFT falls back
// to an O(n^2) step for any other prime factor (a prime n of 2,000 cost ~5e6 operations).
std::size_t smooth_length(std::size_t n) {
  for (std::size_t m = n; m > 1; --m) {
    std::size_t r = m;
    for (std::size_t f : {2u, 3u, 5u})
      while (r % f == 0) r /= f;
    if (r == 1) return m;
  }
  return n;
}
}  // namespace

ResidualTest fisher_g_test(const std::vector<double>& z, double dt, double* peak_period) {
  ResidualTest t{"spectral", 0, 1, ""};
  // The first n points with n 5-smooth: at most a few per cent of the tail dropped
  // (consecutive 5-smooth numbers near 10^3 differ by < 3 %), which a periodicity test
  // over the record does not miss.
  const std::size_t n = smooth_length(z.size());
  const double mean = std::accumulate(z.begin(), z.begin() + std::ptrdiff_t(n), 0.0) / double(n);
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = z[i] - mean;
  gsl_fft_real_wavetable* wt = gsl_fft_real_wavetable_alloc(n);
  gsl_fft_real_workspace* ws = gsl_fft_real_workspace_alloc(n);
  gsl_fft_real_transform(x.data(), 1, n, wt, ws);
  gsl_fft_real_wavetable_free(wt);
  gsl_fft_real_workspace_free(ws);
  // halfcomplex: x[2j-1] = Re, x[2j] = Im for j = 1..(n-1)/2
  const std::size_t m = (n - 1) / 2;
  double sum = 0, best = 0;
  std::size_t best_j = 0;
  for (std::size_t j = 1; j <= m; ++j) {
    const double re = x[2 * j - 1], im = x[2 * j];
    const double I = re * re + im * im;
    sum += I;
    if (I > best) best = I, best_j = j;
  }
  if (!(sum > 0) || m < 2) {
    t.detail = "flat spectrum";
    return t;
  }
  const double g = best / sum;
  t.statistic = g;
  t.p_value = std::min(1.0, double(m) * std::pow(1.0 - g, double(m - 1)));
  const double period = double(n) / double(best_j) * (dt > 0 ? dt : 1.0);
  if (peak_period) *peak_period = period;
  t.detail = "g = " + fmt(g) + " at period " + fmt(period) + (dt > 0 ? " s" : " samples") + " (" +
             std::to_string(m) + " ordinates, mean g " + fmt(1.0 / double(m)) + ")";
  return t;
}

ResidualVerdict test_residuals(const std::vector<double>& z, const std::vector<double>& r,
                               const std::vector<double>& force, const std::vector<double>& time,
                               const ResidualTestSettings& settings) {
  ResidualVerdict v;
  const std::size_t n = z.size();
  if (n < 20) {
    v.tests.push_back({"too_few_points", double(n), 1.0, "fewer than 20 points: no test"});
    return v;
  }
  const int lags = std::max(1, std::min<int>(settings.max_lags, int(n / 5)));
  const int bins = std::clamp<int>(int(n) / settings.rows_per_bin, settings.min_bins, settings.max_bins);
  v.tests.push_back(runs_test(z));
  v.tests.push_back(ljung_box_test(z, lags));
  v.tests.push_back(binned_means_test(z, force, bins, "trend_force", &v.force_bins, &r));
  v.tests.push_back(binned_means_test(z, time, bins, "trend_time", &v.time_bins, &r));
  // median sampling step for the period of the peak
  std::vector<double> dts;
  for (std::size_t i = 1; i < n; ++i) dts.push_back(time[i] - time[i - 1]);
  std::nth_element(dts.begin(), dts.begin() + std::ptrdiff_t(dts.size() / 2), dts.end());
  v.tests.push_back(fisher_g_test(z, dts[dts.size() / 2], &v.peak_period_s));
  double pmin = 1;
  for (const auto& t : v.tests) pmin = std::min(pmin, t.p_value);
  const double k = double(v.tests.size());
  v.p_value = std::min(1.0, k * pmin);
  v.white = pmin > settings.alpha / k;
  return v;
}

}  // namespace graincal::diagnosis
