#include "lib/fit/hardin.hpp"

#include <cmath>
#include <stdexcept>

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_fit.h>

namespace graincal::fit {

HardinFit fit_hardin(const std::vector<double>& p, const std::vector<double>& G, double pa,
                     double confidence) {
  if (p.size() != G.size()) throw std::invalid_argument("fit_hardin: p' and G_max must have the same length");
  if (p.size() < 2) throw std::invalid_argument("fit_hardin: need at least 2 (p', G_max) points");
  if (!(pa > 0)) throw std::invalid_argument("fit_hardin: reference pressure must be > 0");
  if (!(confidence > 0 && confidence < 1)) throw std::invalid_argument("fit_hardin: confidence must lie in (0, 1)");
  std::vector<double> x(p.size()), y(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!(p[i] > 0) || !(G[i] > 0))
      throw std::invalid_argument("fit_hardin: point " + std::to_string(i) + " has p' or G_max not > 0");
    x[i] = std::log(p[i] / pa);
    y[i] = std::log(G[i]);
  }
  double c0, c1, cov00, cov01, cov11, sumsq;
  gsl_fit_linear(x.data(), 1, y.data(), 1, x.size(), &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
  HardinFit f;
  f.reference_pressure_Pa = pa;
  f.confidence = confidence;
  f.points = p.size();
  f.A_Pa = std::exp(c0);
  f.n = c1;
  if (!std::isfinite(c1)) throw std::invalid_argument("fit_hardin: all points at one pressure: n is undetermined");
  const std::size_t dof = p.size() - 2;
  if (dof == 0) {
    f.A_low_Pa = f.A_high_Pa = f.A_Pa;
    f.n_low = f.n_high = f.n;
    f.note = "2 points: no interval";
    return f;
  }
  // gsl_fit_linear's covariance is already scaled by the residual variance s² = sumsq/dof
  const double t = gsl_cdf_tdist_Pinv(0.5 + 0.5 * confidence, double(dof));
  f.relative_scatter = std::sqrt(sumsq / double(dof));
  const double hn = t * std::sqrt(cov11), hA = t * std::sqrt(cov00);
  f.n_low = c1 - hn;
  f.n_high = c1 + hn;
  f.A_low_Pa = std::exp(c0 - hA);
  f.A_high_Pa = std::exp(c0 + hA);
  f.has_intervals = true;
  return f;
}

double hardin_G(const HardinFit& f, double p_Pa) {
  return f.A_Pa * std::pow(p_Pa / f.reference_pressure_Pa, f.n);
}

}  // namespace graincal::fit
