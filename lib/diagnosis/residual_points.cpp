#include "lib/diagnosis/residual_points.hpp"

#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace graincal::diagnosis {

using effects::Row;
using effects::RowKind;

double quantile_residual(double y, double m, double sd, double resolution, double v) {
  const double lo = (y - 0.5 * resolution - m) / sd, hi = (y + 0.5 * resolution - m) / sd;
  if (lo + hi > 0) {  // upper tail: work with Q for accuracy
    const double qa = gsl_cdf_ugaussian_Q(lo), qb = gsl_cdf_ugaussian_Q(hi);
    const double q = std::max(qb + (qa - qb) * (1 - v), 1e-300);
    return gsl_cdf_ugaussian_Qinv(q);
  }
  const double pa = gsl_cdf_ugaussian_P(lo), pb = gsl_cdf_ugaussian_P(hi);
  const double p = std::max(pa + (pb - pa) * v, 1e-300);
  return gsl_cdf_ugaussian_Pinv(p);
}

namespace {

double uniform_of(std::uint64_t key) {  // splitmix64 -> (0, 1): a fixed draw per row, reproducible
  std::uint64_t x = key + 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return (double(x >> 11) + 0.5) / 9007199254740992.0;
}

struct Range {
  std::size_t begin = 0, end = 0;
};

// Maximal stretches of rows of one kind and leg taken from consecutive log rows.
std::vector<Range> segments_of(const std::vector<Row>& rows) {
  std::vector<Range> out;
  std::size_t b = 0;
  for (std::size_t i = 1; i <= rows.size(); ++i) {
    const bool breaks = i == rows.size() || rows[i].kind != rows[i - 1].kind || rows[i].leg != rows[i - 1].leg ||
                        rows[i].log_row != rows[i - 1].log_row + 1;
    if (breaks) out.push_back({b, i}), b = i;
  }
  return out;
}

// Mean reading of the rows within w of [b, e) inside the segment, [b, e) left out.
double level_about(const std::vector<Row>& rows, Range seg, std::size_t b, std::size_t e, std::size_t w) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = b > seg.begin + w ? b - w : seg.begin; i < b; ++i) sum += rows[i].x, ++n;
  for (std::size_t i = e; i < std::min(seg.end, e + w); ++i) sum += rows[i].x, ++n;
  if (n == 0)  // the point is its whole segment: nothing else reads its level
    for (std::size_t i = b; i < e; ++i) sum += rows[i].x, ++n;
  return sum / double(n);
}

// Runs of one reading within a segment.
std::vector<Range> runs_of(const std::vector<Row>& rows, Range seg) {
  std::vector<Range> out;
  std::size_t b = seg.begin;
  for (std::size_t i = seg.begin + 1; i <= seg.end; ++i)
    if (i == seg.end || rows[i].x != rows[b].x) out.push_back({b, i}), b = i;
  return out;
}

// Does the reading move through the run (a ramp) rather than flicker about a constant (a
// hold)? The mean readings of the w rows before and after it differ by a step or more. A
// run at a segment's end has one side only: taken as moving (a ramp ends in it).
bool reading_moves(const std::vector<Row>& rows, Range seg, Range run, std::size_t w, double step) {
  if (run.begin == seg.begin || run.end == seg.end) return true;
  double before = 0, after = 0;
  std::size_t nb = 0, na = 0;
  for (std::size_t i = run.begin > seg.begin + w ? run.begin - w : seg.begin; i < run.begin; ++i) before += rows[i].x, ++nb;
  for (std::size_t i = run.end; i < std::min(seg.end, run.end + w); ++i) after += rows[i].x, ++na;
  return std::abs(after / double(na) - before / double(nb)) >= step;
}

}  // namespace

ResidualPoints residual_points(const PreparedLog& prep, const std::vector<double>& residuals,
                               const std::vector<double>& residual_N, const ResidualPointSettings& settings) {
  ResidualPoints out;
  const auto& rows = prep.data->rows;
  const double res = prep.data->force_resolution_N, sT = prep.data->force_sigma_N;
  const double res_d = prep.data->disp_resolution_m, sD = prep.data->disp_sigma_m;
  const auto add = [&](double z, double r, double level, double t) {
    out.z.push_back(z), out.r.push_back(r), out.level.push_back(level), out.time.push_back(t);
  };
  // The randomised quantile residual of row i, whose reading y is quantised to `step` and
  // whose noise floor `floor` (the share of the row's sigma the quantised sensor carries)
  // was estimated from quantised readings: that share's Sheppard correction taken out,
  // floored at a quarter step (an estimate that is all quantisation).
  const auto quantile_z = [&](std::size_t i, double step, double floor) {
    const double m = rows[i].y - residuals[i];
    const double si = prep.samples[i].sigma;
    const double pre2 = std::max(floor * floor - step * step / 12.0, 0.0625 * step * step);
    const double sd = std::sqrt(std::max(si * si - floor * floor, 0.0) + pre2);
    return step > 0 ? quantile_residual(rows[i].y, m, sd, step, uniform_of(rows[i].log_row)) : (rows[i].y - m) / sd;
  };
  for (const Range seg : segments_of(rows)) {
    const RowKind kind = rows[seg.begin].kind;
    if (kind != RowKind::contact) {
      for (std::size_t i = seg.begin; i < seg.end; ++i)
        add(quantile_z(i, res, sT), residual_N[i], level_about(rows, seg, i, i + 1, settings.window_rows), rows[i].t);
      continue;
    }
    const std::vector<Range> runs = runs_of(rows, seg);
    for (std::size_t j = 0; j < runs.size(); ++j) {
      const Range run = runs[j];
      if (!reading_moves(rows, seg, run, settings.window_rows, res)) {
        for (std::size_t i = run.begin; i < run.end; ++i)
          add(quantile_z(i, res_d, sD), residual_N[i], level_about(rows, seg, i, i + 1, settings.window_rows), rows[i].t);
        continue;
      }
      double sz = 0, sr = 0, st = 0;
      for (std::size_t i = run.begin; i < run.end; ++i) {
        sz += quantile_z(i, res_d, sD);
        sr += residual_N[i];
        st += rows[i].t;
      }
      const double n = double(run.end - run.begin);
      add(sz / std::sqrt(n), sr / n, level_about(rows, seg, run.begin, run.end, settings.window_rows), st / n);
    }
  }
  return out;
}

}  // namespace graincal::diagnosis
