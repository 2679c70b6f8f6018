#pragma once
// The units an effect's start, fit bounds, numeric scale and plausible range are written
// in: the log's own sensor steps, so that the same log in other units (force × 10^k,
// displacement × 10^m) is searched and judged the same, its parameters scaled.
//
// The plausible ranges in the effect headers (and docs/methods.md) are statements about
// real benches, in SI, for the bench the sources describe: a load cell that reads in
// 0.02 N steps and a displacement sensor in 0.01 µm steps (the LBS logs of tests/data/bench).
// No range in newtons or metres can be scale-free: a 0.5 N zero error is huge on a
// nanoindenter that reads in µN. So each range is kept as the bench's number and carried
// over by the ratio of the log's sensor steps to the bench's: a 0.5 N offset on a 0.02 N
// cell is 25 load-cell steps, and 25 steps is what is plausible on any instrument (a cell's
// step is a fixed share of its full scale, 1/1000..1/2500, so "a few % of full scale" is a
// number of steps). On the bench's own logs every range is the documented number exactly.
// Displacement ranges scale with the displacement step, compliances with their ratio,
// velocities with the displacement step (time is in seconds on every instrument and is
// not rescaled).
//
// A channel with no step (continuous readings) uses the step a quantiser with its noise
// would have (√12 σ); a log without noise either uses the bench's share of the log's
// peak force (0.02 N of 10 N) or displacement span (0.01 µm of 5.8 µm contact travel).
#include <algorithm>
#include <cmath>

#include "lib/effects/effect_model.hpp"

namespace graincal::effects {

// The bench the documented ranges are stated for.
inline constexpr double kBenchForceStep_N = 0.02;
inline constexpr double kBenchDispStep_m = 0.01e-6;
inline constexpr double kBenchPeakForce_N = 10.0;
inline constexpr double kBenchDispSpan_m = 5.8e-6;

struct EffectScales {
  double force_step_N = kBenchForceStep_N;  // the log's load-cell step (or its stand-in)
  double disp_step_m = kBenchDispStep_m;    // the log's displacement step (or its stand-in)
  // A bench quantity in the log's units: multiply by these.
  double force() const { return force_step_N / kBenchForceStep_N; }
  double disp() const { return disp_step_m / kBenchDispStep_m; }
  double compliance() const { return disp() / force(); }
};

namespace detail {

// The displacement span of the rows the effects see (contact rows: y; shear rows: x).
inline double displacement_span(const Data& data) {
  double lo = 1e300, hi = -1e300;
  for (const Row& r : data.rows) {
    if (r.kind == RowKind::free) continue;
    const double d = r.kind == RowKind::shear ? r.x : r.y;
    lo = std::min(lo, d), hi = std::max(hi, d);
  }
  return hi > lo ? hi - lo : 0.0;
}

inline double step_or_stand_in(double step, double sigma, double share_of_scale) {
  if (step > 0) return step;
  if (sigma > 0) return std::sqrt(12.0) * sigma;
  return share_of_scale;
}

}  // namespace detail

inline EffectScales effect_scales(const Data& data) {
  EffectScales s;
  const double force_share = data.max_force_N * (kBenchForceStep_N / kBenchPeakForce_N);
  const double disp_share = detail::displacement_span(data) * (kBenchDispStep_m / kBenchDispSpan_m);
  s.force_step_N = detail::step_or_stand_in(data.force_resolution_N, data.force_sigma_N, force_share);
  s.disp_step_m = detail::step_or_stand_in(data.disp_resolution_m, data.disp_sigma_m, disp_share);
  // Nothing in the data gives a scale (a hand-built Data in a test): the bench's.
  if (!(s.force_step_N > 0)) s.force_step_N = kBenchForceStep_N;
  if (!(s.disp_step_m > 0)) s.disp_step_m = kBenchDispStep_m;
  return s;
}

}  // namespace graincal::effects
