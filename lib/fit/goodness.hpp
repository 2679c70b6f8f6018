#pragma once
// The goodness block of a weighted least-squares fit (lib/fit/fit_summary.hpp: Goodness),
// from its residuals y − ŷ and the samples' σ, for every fit that fills one (FitProblem and
// the diagnosis' stack fit). χ² = Σ (r/σ)², RMSE = √(Σ r²/N), reduced χ² = χ²/(N − p),
// AIC = N ln(χ²/N) + 2p, BIC = N ln(χ²/N) + p ln N; the lag-1 autocorrelation of r/σ pairs
// consecutive samples of the same group only, and (1 + ρ)/(1 − ρ) (ρ clamped to [0, 0.95])
// is the variance inflation when autocorrelation_correction is on.
// s² = residual_scale: 2·cost/(N − p) from the solver when a robust loss may be on
// (two_cost given), χ²/(N − p) otherwise.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <optional>
#include <vector>

#include "lib/fit/fit_summary.hpp"

namespace graincal::fit {

// Samples: a random-access range of objects with .sigma and .group.
template <class Samples>
void fill_goodness(Goodness& g, const std::vector<double>& residuals, const Samples& samples,
                   std::size_t n_parameters, std::optional<double> two_cost, bool autocorrelation_correction) {
  const std::size_t n = residuals.size();
  double chi2 = 0, ss = 0, lag1 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = residuals[i] / samples[i].sigma;
    ss += residuals[i] * residuals[i];
    chi2 += w * w;
    if (i + 1 < n && samples[i + 1].group == samples[i].group) lag1 += w * residuals[i + 1] / samples[i + 1].sigma;
  }
  const double p = double(n_parameters), dof = double(n) - p;
  g.n_points = n;
  g.n_parameters = n_parameters;
  g.rss_weighted = chi2;
  g.rmse = n ? std::sqrt(ss / double(n)) : 0;
  g.reduced_chi2 = dof > 0 ? chi2 / dof : std::nan("");
  g.residual_scale = dof > 0 ? two_cost.value_or(chi2) / dof : std::nan("");
  g.residual_lag1_autocorrelation = chi2 > 0 ? lag1 / chi2 : 0.0;
  const double rho = std::clamp(g.residual_lag1_autocorrelation, 0.0, 0.95);
  g.variance_inflation = autocorrelation_correction ? (1 + rho) / (1 - rho) : 1.0;
  g.aic = double(n) * std::log(chi2 / double(n)) + 2.0 * p;
  g.bic = double(n) * std::log(chi2 / double(n)) + p * std::log(double(n));
}

// A residual with structure the noise does not explain: lag-1 autocorrelation of the
// weighted residuals ρ ≥ 0.5, or reduced χ² ≥ 4 (the noise floor predicts 1). The values are
// then the law's best account of data it does not fully describe: biased. Noted, so the
// user runs the diagnosis, which names the effect (frame compliance, drift, creep...).
inline bool residual_is_structured(const Goodness& g) {
  return g.residual_lag1_autocorrelation >= 0.5 || g.reduced_chi2 >= 4.0;
}

inline void note_structured_residual(FitSummary& s) {
  if (!(s.usable || s.point_estimate) || !residual_is_structured(s.goodness)) return;
  char text[160];
  std::snprintf(text, sizeof text, "reduced chi2 %.3g, lag-1 autocorrelation %.2f", s.goodness.reduced_chi2,
                s.goodness.residual_lag1_autocorrelation);
  s.notes.push_back(std::string("the residual is structured (") + text +
                    "): the law does not describe everything in this log and the values are biased; run "
                    "graincal diagnose on it to name the effect");
}

}  // namespace graincal::fit
