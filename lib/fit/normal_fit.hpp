#pragma once
// Fit of a normal test (loading branch) to Hertz with an initial plastic offset
// (lib/laws/hertz_plastic_offset.hpp), in its explicit displacement-at-force form:
//   δ_i ≈ δc + δ0 (1 − e^{−F_i'/F_y}) + (3F_i'/(4E*√R*))^{2/3},   F_i' = F_i − F_b
// Free, bounded parameters: E_Pa, plastic_offset_m (δ0), contact_disp_m (δc, started
// where force leaves the noise floor, bounded around it), soft_start_force_N (F_y).
// The force baseline F_b comes from the approach phase and is held.
// Window: rows of the first loading branch (the first load phase that carries the force
// to half the log's peak, with the load and hold phases just before it: an instrument that
// slows its loading shows as holds inside one branch; lib/fit/log_access.hpp) from where F' first exceeds the lower bound (force_lower_N =
// max(2·resolution, 3σ_F) above baseline, to get past the resolution) up to the peak
// force; approach, the hold at the top, unloading and later cycles excluded.
// Every start, bound and threshold comes from the log's own scales (lib/fit/log_scales.hpp):
// the same log in other units gives the same fit in those units.
// Residual weights: σ_i² = σ_δ² + (dδ/dF)² σ_F² (effective variance: both sensors are noisy),
// σ's from the rows out of contact before the branch (approach phases, else every row before
// the branch), or for a log that starts in contact from the scatter along the branch
// (lib/fit/noise_floor.hpp).
#include <optional>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/fit/fit_problem.hpp"
#include "lib/fit/fit_summary.hpp"
#include "lib/fit/loading_verdict.hpp"
#include "lib/fit/log_scales.hpp"
#include "lib/fit/noise_floor.hpp"
#include "lib/fit/tangent_stiffness.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz_plastic_offset.hpp"

namespace graincal::fit {

struct NormalFitSettings {
  // Sensor resolutions: nullopt = the log's (metadata force_resolution_N / disp_resolution_um,
  // else inferred from the readings' lattice, lib/fit/log_scales.hpp); a value here wins.
  std::optional<double> force_resolution_N;
  std::optional<double> disp_resolution_m;
  double force_lower_N = -1;          // < 0: automatic, max(2·resolution, 3σ_F)
  std::size_t min_points = 20;        // fewer points in the window: no fit
  FitOptions options;
};

struct NormalFitResult {
  FitSummary summary;  // parameters E_Pa, plastic_offset_m, contact_disp_m, soft_start_force_N
  NoiseFloor noise;
  LogScales scales;  // the log's own scales and the resolutions the fit used
  double contact_disp_initial_m = 0;  // where force left the noise floor
  std::size_t contact_row = 0;
  double E_star_Pa = 0, R_star_m = 0, poisson = 0;
  std::vector<Sample> samples;  // the window: x = F − F_b (N), y = δ (m)
  TangentStiffnessCurve stiffness;  // data dF/dδ vs law 2E*a
  // The loading's shape (lib/fit/loading_verdict.hpp): pop-ins on the window; the share of
  // the travel recovered on unloading (below one half: a verdict, no numbers).
  std::vector<PopIn> pop_ins;
  std::optional<double> unloading_recovery;
};

// Never throws for bad data: a log that cannot be fitted gives summary.usable = false and
// summary.message saying why (no contact, too few points, force never above the floor...).
// Throws std::invalid_argument only for missing geometry (radii, Poisson's ratio).
NormalFitResult fit_normal_test(const ApparatusLog& log, const NormalFitSettings& settings = {});

// The model, public so effects can wrap it. p = {E_Pa, plastic_offset_m, contact_disp_m,
// soft_start_force_N}; Sample.x = force above baseline (N); returns δ (m).
// operator() is the reference kernel (Jets); AnalyticBatch is the same curve with its
// derivatives written out, for the fit's speed (lib/fit/fit_problem.hpp):
//   δ = δc + δ0 (1 − e) + h,  e = exp(−F/F_y),  h = c_F · E^{−2/3}, c_F = (3F·2(1−ν²)/(4√R*))^{2/3}
//   ∂δ/∂E = −(2/3) h/E,  ∂δ/∂δ0 = 1 − e,  ∂δ/∂δc = 1,  ∂δ/∂F_y = −δ0 e F/F_y²
// c_F depends only on the data, so it is computed once per fit (one cbrt per sample).
class HertzPlasticOffsetBatch;
struct HertzPlasticOffsetModel {
  static constexpr int kParameters = 4;
  using AnalyticBatch = HertzPlasticOffsetBatch;
  double poisson = 0.12, R_star_m = 1e-3;
  template <class T>
  T operator()(const T* p, const Sample& s) const;
};

class HertzPlasticOffsetBatch {
 public:
  HertzPlasticOffsetBatch(const HertzPlasticOffsetModel& model, const std::vector<Sample>& samples);
  void evaluate(const double* p, double* value, double* dvalue_dp) const;

 private:
  std::vector<double> force_N_;       // F (≤ 0: the contact point, δ = δc)
  std::vector<double> hertz_factor_;  // c_F: Hertz overlap h = c_F E^{−2/3}
};

}  // namespace graincal::fit

template <class T>
T graincal::fit::HertzPlasticOffsetModel::operator()(const T* p, const Sample& s) const {
  const T E_star = effective_modulus(p[0], T(poisson));
  return laws::hertz_plastic_offset_displacement(T(s.x), E_star, T(R_star_m), p[2], p[1], p[3]);
}
