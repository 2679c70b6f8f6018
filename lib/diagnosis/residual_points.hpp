#pragma once
// The points the residual tests see (lib/diagnosis/residual_tests.hpp), from a stack's
// residuals over the rows of a prepared log. Two things must not become "structure":
//
// 1. The quantisation of the readings.
//    - An independent variable read in steps (the force of a contact row) while it moves
//      (a ramp: the mean readings of the w rows before and after a run differ by a step or
//      more): a run of rows on one reading has a quantisation error that is a sawtooth in
//      the true force, not noise. The run is collapsed to its mean, scaled by sqrt(n). A
//      run where the reading stands still (a hold or a tare: it flickers about a constant)
//      is left as rows: their errors are independent, and collapsing them makes neighbours
//      alternate (each collapsed run differs from the next by construction: lag-1
//      autocorrelation -0.2 on a tared approach).
//    - A quantised observable (the displacement of a contact row, the force of an approach
//      row, the tangential force): each row is tested by its randomised quantile residual
//      (Dunn & Smyth 1996, J. Comput. Graph. Stat. 5, 236) under the pre-quantisation
//      noise, exactly iid N(0, 1) under a right model however coarse the steps (a hold's
//      displacement sits on one or two 0.01 um levels: the signs of y - model were 2:1).
// 2. Errors in the regressor. A trend "in force" binned on each point's own force reading
//    selects on that reading's noise: where many rows share one force (a hold at 10 N, a
//    tare of 0.03 N) the top reading's bin holds the rows whose noise was positive, and
//    their residual is biased by it (regression to the mean: -0.5 sigma at 10.02..10.04 N
//    on a clean 200 s hold). Each point's covariate is therefore the force level about it:
//    the mean reading of the rows within `window_rows` on either side in the same
//    contiguous segment, its own rows left out, which is independent of its own noise and
//    follows the true force along a ramp. (The model's prediction at the point is a
//    monotone function of the same reading and selects on it just as much.)
#include <cstddef>
#include <vector>

#include "lib/diagnosis/log_rows.hpp"
#include "lib/diagnosis/residual_tests.hpp"

namespace graincal::diagnosis {

struct ResidualPoints {
  std::vector<double> z;      // standardised residual of each point
  std::vector<double> r;      // residual in force units (mean over a collapsed run)
  std::vector<double> level;  // force level (normal) or displacement level (tangential) about it
  std::vector<double> time;
};

struct ResidualPointSettings {
  std::size_t window_rows = 10;  // rows on either side whose mean reading is a point's level
};

// residuals: y − model per row (prep.samples order); residual_N: the same in force units.
ResidualPoints residual_points(const PreparedLog& prep, const std::vector<double>& residuals,
                               const std::vector<double>& residual_N, const ResidualPointSettings& settings = {});

// Randomised quantile residual of a reading y quantised to steps of `resolution` whose
// model is m with pre-quantisation noise N(0, sd²); v in (0, 1) the uniform draw.
double quantile_residual(double y, double m, double sd, double resolution, double v);

}  // namespace graincal::diagnosis
