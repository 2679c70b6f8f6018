#include "lib/fit/noise_floor.hpp"

#include <gsl/gsl_fit.h>
#include <gsl/gsl_statistics_double.h>

#include <algorithm>
#include <cmath>

namespace graincal::fit {

NoiseFloor estimate_noise_floor(const std::vector<double>& time_s, const std::vector<double>& disp_m,
                                const std::vector<double>& force_N, std::size_t begin, std::size_t end,
                                double force_resolution_N, double disp_resolution_m) {
  NoiseFloor nf;
  const double q = 1.0 / std::sqrt(12.0);
  nf.force_sigma_N = force_resolution_N * q;
  nf.disp_sigma_m = disp_resolution_m * q;
  end = std::min(end, force_N.size());
  if (end <= begin + 2) return nf;
  const std::size_t n = end - begin;
  nf.rows = n;
  const double* F = force_N.data() + begin;
  nf.baseline_force_N = gsl_stats_mean(F, 1, n);
  const double sd = gsl_stats_sd_m(F, 1, n, nf.baseline_force_N);
  nf.force_sigma_N = std::max(sd, force_resolution_N * q);
  nf.baseline_force_stderr_N = nf.force_sigma_N / std::sqrt(double(n));
  double c0, c1, cov00, cov01, cov11, sumsq;
  gsl_fit_linear(time_s.data() + begin, 1, disp_m.data() + begin, 1, n, &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
  const double sd_disp = std::sqrt(sumsq / double(n - 2));
  nf.disp_sigma_m = std::max(sd_disp, disp_resolution_m * q);
  nf.source = std::to_string(n) + " rows out of contact before the loading branch";
  return nf;
}

namespace {
double second_difference_sigma(const std::vector<double>& x, std::size_t begin, std::size_t end) {
  double ss = 0;
  std::size_t n = 0;
  for (std::size_t i = begin + 1; i + 1 < end; ++i) {
    const double d2 = x[i + 1] - 2.0 * x[i] + x[i - 1];
    ss += d2 * d2, ++n;
  }
  return n ? std::sqrt(ss / (6.0 * double(n))) : 0.0;
}
}  // namespace

NoiseFloor estimate_noise_from_scatter(const std::vector<double>& disp_m, const std::vector<double>& force_N,
                                       std::size_t begin, std::size_t end, double force_resolution_N,
                                       double disp_resolution_m) {
  NoiseFloor nf;
  const double q = 1.0 / std::sqrt(12.0);
  end = std::min({end, force_N.size(), disp_m.size()});
  nf.force_sigma_N = std::max(second_difference_sigma(force_N, begin, end), force_resolution_N * q);
  nf.disp_sigma_m = std::max(second_difference_sigma(disp_m, begin, end), disp_resolution_m * q);
  nf.baseline_force_N = 0;
  nf.baseline_force_stderr_N = 0;
  nf.rows = 0;
  nf.source = "no rows out of contact: baseline force taken as the instrument's zero, sigmas from the scatter of "
              "second differences over " + std::to_string(end > begin ? end - begin : 0) + " rows of the loading branch";
  return nf;
}

}  // namespace graincal::fit
