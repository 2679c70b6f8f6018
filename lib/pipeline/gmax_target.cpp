#include "lib/pipeline/gmax_target.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace graincal::pipeline {

namespace {
constexpr double kPa = 1e3;
constexpr double kReferencePressure_Pa = 1e5;
}  // namespace

double hardin_void_ratio_function(double B, double e) { return (B - e) * (B - e) / (1.0 + e); }

void GmaxTarget::validate() const {
  if (kind == Kind::hardin) {
    if (!(A > 0) || !std::isfinite(A))
      throw std::invalid_argument("target: Hardin A must be positive (kPa units), got " + std::to_string(A));
    if (!(n > 0 && n <= 1))
      throw std::invalid_argument("target: Hardin exponent n must lie in (0, 1], got " + std::to_string(n));
    if (!(B > 0)) throw std::invalid_argument("target: Hardin B of F(e) = (B - e)^2/(1 + e) must be positive");
    return;
  }
  if (points.size() < 2) throw std::invalid_argument("target: at least 2 (p', G_max) points are needed");
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (!(points[k].p_Pa > 0) || !(points[k].G_Pa > 0))
      throw std::invalid_argument("target: point " + std::to_string(k + 1) + " must have p' > 0 and G_max > 0");
    if (k > 0 && !(points[k].p_Pa > points[k - 1].p_Pa))
      throw std::invalid_argument("target: points must be sorted by increasing p' (point " + std::to_string(k + 1) +
                                  ")");
  }
}

double GmaxTarget::G_Pa(double p_Pa, double e) const {
  if (kind == Kind::hardin) {
    if (!(e < B))
      throw std::invalid_argument("target: void ratio " + std::to_string(e) + " is not below Hardin's B = " +
                                  std::to_string(B));
    return A * hardin_void_ratio_function(B, e) * std::pow(p_Pa / kPa, n) * kPa;
  }
  std::size_t k = 1;
  while (k + 1 < points.size() && points[k].p_Pa < p_Pa) ++k;
  const auto& a = points[k - 1];
  const auto& b = points[k];
  const double t = std::log(p_Pa / a.p_Pa) / std::log(b.p_Pa / a.p_Pa);
  return std::exp(std::log(a.G_Pa) + t * (std::log(b.G_Pa) - std::log(a.G_Pa)));
}

double GmaxTarget::exponent() const {
  if (kind == Kind::hardin) return n;
  std::vector<double> p, g;
  for (const auto& pt : points) p.push_back(pt.p_Pa), g.push_back(pt.G_Pa);
  return fit_power_law(p, g).n;
}

PowerLaw fit_power_law(const std::vector<double>& p_Pa, const std::vector<double>& G_Pa) {
  if (p_Pa.size() != G_Pa.size() || p_Pa.size() < 2)
    throw std::invalid_argument("power law: need >= 2 (p', G) pairs of equal length");
  const std::size_t m = p_Pa.size();
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < m; ++k) {
    if (!(p_Pa[k] > 0) || !(G_Pa[k] > 0)) throw std::invalid_argument("power law: p' and G must be positive");
    const double x = std::log(p_Pa[k] / kReferencePressure_Pa), y = std::log(G_Pa[k]);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double det = m * sxx - sx * sx;
  if (!(det > 1e-12 * m * m)) throw std::invalid_argument("power law: the pressures must not all be equal");
  PowerLaw r;
  r.n = (m * sxy - sx * sy) / det;
  const double lnA = (sy - r.n * sx) / m;
  r.A_Pa = std::exp(lnA);
  double ss = 0;
  for (std::size_t k = 0; k < m; ++k) {
    const double res = std::log(G_Pa[k]) - lnA - r.n * std::log(p_Pa[k] / kReferencePressure_Pa);
    ss += res * res;
  }
  r.rms_log_residual = std::sqrt(ss / m);
  return r;
}

double rms_log_error(const std::vector<double>& sim, const std::vector<double>& target) {
  if (sim.size() != target.size() || sim.empty()) throw std::invalid_argument("rms_log_error: sizes differ or empty");
  double ss = 0;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    if (!(sim[k] > 0) || !(target[k] > 0)) throw std::invalid_argument("rms_log_error: G must be positive");
    const double d = std::log(sim[k] / target[k]);
    ss += d * d;
  }
  return std::sqrt(ss / sim.size());
}

GmaxComparison compare_with_target(const GmaxTarget& target, const std::vector<double>& p_Pa,
                                   const std::vector<double>& void_ratio, const std::vector<double>& G_sim_Pa) {
  if (p_Pa.size() != G_sim_Pa.size() || p_Pa.size() != void_ratio.size())
    throw std::invalid_argument("compare_with_target: p', e and G arrays differ in length");
  GmaxComparison c;
  c.p_Pa = p_Pa;
  c.void_ratio = void_ratio;
  c.G_sim_Pa = G_sim_Pa;
  for (std::size_t k = 0; k < p_Pa.size(); ++k) c.G_target_Pa.push_back(target.G_Pa(p_Pa[k], void_ratio[k]));
  c.rms_log_error = rms_log_error(G_sim_Pa, c.G_target_Pa);
  c.n_target_nominal = target.exponent();
  c.n_target = c.n_target_nominal;
  if (p_Pa.size() >= 2) {
    // like for like: the target's slope at the samples' own void ratios
    c.n_target = fit_power_law(p_Pa, c.G_target_Pa).n;
    c.sim_fit = fit_power_law(p_Pa, G_sim_Pa);
    c.n_sim = c.sim_fit.n;
    c.n_error = c.n_sim - c.n_target;
  }
  return c;
}

}  // namespace graincal::pipeline
