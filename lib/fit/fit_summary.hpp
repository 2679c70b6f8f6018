#pragma once
// What every fit hands on: parameters with value / standard error / 95 % interval / unit,
// their correlation, goodness of fit, the window of data it used, whether the solver
// converged, and a message that says what is wrong when the numbers must not be used.
#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace graincal::fit {

struct FittedParameter {
  std::string name;  // with unit: E_Pa, plastic_offset_m, mu, delta_slip_m, kt0_N_per_m
  std::string unit;
  double value = 0;
  double std_error = 0;               // s²-rescaled (see Goodness::residual_scale)
  double ci95_low = 0, ci95_high = 0;  // value ± t_{0.975, N−p} · std_error (GSL gsl_cdf_tdist_Pinv)
  bool fixed = false;    // held, not estimated
  bool derived = false;  // function of fitted ones (delta method), e.g. kt0_N_per_m
  bool at_bound = false;  // solution on a bound: interval not meaningful
};

struct Goodness {
  std::size_t n_points = 0;
  std::size_t n_parameters = 0;  // free parameters p
  double rss_weighted = 0;       // Σ ((y − ŷ)/σ_i)²  (χ²)
  double rmse = 0;               // √(Σ (y − ŷ)² / N), in residual_unit
  std::string residual_unit;
  double noise_sigma = 0;        // σ of the observable from the noise estimate (residual_unit)
  std::string noise_source;      // how σ was estimated, stated in the output
  double reduced_chi2 = 0;       // χ² / (N − p)
  double residual_scale = 1;     // s² = 2·cost/(N − p) that rescaled the covariance
  double residual_lag1_autocorrelation = 0;  // ρ of the weighted residuals in sample order
  double variance_inflation = 1;  // (1 + ρ)/(1 − ρ) applied to the covariance (ρ > 0 only)
  double aic = 0;                // N ln(χ²/N) + 2p
  double bic = 0;                // N ln(χ²/N) + p ln N
};

struct FitWindow {
  std::string rule;  // stated in words: which branch, which rows excluded and why
  std::vector<std::pair<std::size_t, std::size_t>> rows;  // [begin, end) row ranges used
  std::size_t n_points = 0;
  double force_lower_N = 0;  // lower force bound of the window (past the resolution)
  double force_upper_N = 0;
};

struct FitSummary {
  std::string law;
  std::vector<FittedParameter> parameters;
  std::vector<std::string> correlation_names;  // free + derived parameter order of `correlation`
  Eigen::MatrixXd correlation;
  Goodness goodness;
  FitWindow window;
  bool converged = false;
  bool usable = false;  // converged, enough data, covariance available, nothing at a bound
  // Converged, but no covariance or a parameter on its bound: the values are reported as a
  // point estimate without intervals (usable stays false, so nothing downstream takes them
  // as calibrated), with the message saying why and the notes what to run.
  bool point_estimate = false;
  std::string message;  // empty when all is well; otherwise what is wrong
  std::vector<std::string> notes;  // what the user should know about a fit that stands
  int iterations = 0;
  std::vector<double> residuals;  // y − ŷ per window point, residual_unit

  const FittedParameter* find(std::string_view name) const {
    for (const auto& p : parameters)
      if (p.name == name) return &p;
    return nullptr;
  }
};

}  // namespace graincal::fit
