// Phases from arm motion. Each arm's velocity is the least-squares slope of its
// displacement over a window of 2w+1 rows: a slope, not a difference of neighbours,
// because a slow arm (0.005 um per row) moves by less than the sensor's resolution
// (0.01 um) between samples. w grows until the noise of that slope is a small part of
// the arm's typical speed. An arm moves where |slope| exceeds both a noise threshold
// and a fraction of its typical speed; contact is the smoothed normal force above its
// baseline band (noise plus any slow ripple, measured before contact) for good. Runs
// shorter than a few rows (a velocity crossing zero at a reversal, a noise spike) are
// merged into a neighbour, and the boundaries between load, hold and unload are then
// moved to where the force and the arm bend (the windows lag a change by part of their
// length). Every scale is the log's own: noise, resolution, peak force, typical speed.
#include "data_formats/log/phase_segmentation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

namespace graincal {
namespace {

double metadata_number(const ApparatusLog& log, const char* key, double fallback) {
  const auto it = log.metadata.find(key);
  if (it == log.metadata.end()) return fallback;
  char* end = nullptr;
  const double value = std::strtod(it->second.c_str(), &end);
  return (end != it->second.c_str() && std::isfinite(value) && value > 0.0) ? value : fallback;
}

// The k-th smallest of values (what std::nth_element puts at k), for long arrays without
// partitioning all of them: a sorted-order estimate from a strided sample gives a band
// [lo, hi] that should hold the k-th value; one branch-free pass counts the values below lo
// and copies those in the band, and only the band is partitioned. When the k-th value is
// not in the band (or a NaN spoils the counts), the whole array is partitioned instead, so
// the result is always exactly the k-th smallest. The data's own order stays as it was.
double kth_smallest(std::vector<double>& values, std::size_t k) {
  const std::size_t n = values.size();
  constexpr std::size_t kSample = 127, kMargin = 10;
  if (n >= 8 * kSample) {
    std::array<double, kSample> sample;
    const std::size_t stride = n / kSample;
    for (std::size_t i = 0; i < kSample; ++i) sample[i] = values[i * stride];
    const auto at = static_cast<std::size_t>(static_cast<double>(k) / static_cast<double>(n - 1) * (kSample - 1));
    const std::size_t lo_at = at > kMargin ? at - kMargin : 0, hi_at = std::min(kSample - 1, at + kMargin + 1);
    std::nth_element(sample.begin(), sample.begin() + lo_at, sample.end());
    const double lo = sample[lo_at];
    std::nth_element(sample.begin() + lo_at, sample.begin() + hi_at, sample.end());
    const double hi = sample[hi_at];
    thread_local std::vector<double> band;
    band.resize(n);
    std::size_t below = 0, above = 0, in_band = 0;
    for (const double x : values) {
      below += x < lo;
      above += x > hi;
      band[in_band] = x;
      in_band += (x >= lo) & (x <= hi);
    }
    if (below + above + in_band == n && k >= below && k < below + in_band) {
      const auto target = band.begin() + static_cast<std::ptrdiff_t>(k - below);
      std::nth_element(band.begin(), target, band.begin() + static_cast<std::ptrdiff_t>(in_band));
      return *target;
    }
  }
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

// The q-quantile of values (the element at rank ⌊q (n − 1)⌋; values may be reordered).
double quantile_in_place(std::vector<double>& values, double q) {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(values.size() - 1));
  return kth_smallest(values, k);
}

double quantile(std::vector<double> values, double q) { return quantile_in_place(values, q); }

// Per-sample noise from second differences (blind to steady motion), never below
// half the resolution (a quantised, still signal has second differences of zero).
double sample_noise(const std::vector<double>& x, double resolution) {
  if (x.size() < 3) return resolution;
  std::vector<double> d2;
  const std::size_t stride = std::max<std::size_t>(1, x.size() / 200000);  // bounded cost on huge logs
  d2.reserve(x.size() / stride);
  for (std::size_t i = 1; i + 1 < x.size(); i += stride) d2.push_back(std::abs(x[i + 1] - 2.0 * x[i] + x[i - 1]));
  const double sigma = 1.4826 * quantile(std::move(d2), 0.5) / std::sqrt(6.0);
  return std::max(sigma, 0.5 * resolution);
}

// Prefix sums of x (measured from x[0]) and of x·i, each as a double plus the running sum of
// its rounding errors (Knuth's TwoSum): a window's sum is the difference of two prefixes, and
// the compensation keeps it accurate to rounding of the WINDOW's value however long the log
// (a plain double prefix would carry ε·|s| per row, which on a 10⁶-row log reaches a window's
// noise-level slope). Double pairs instead of long double: the slopes vectorise. Computed once
// per arm, shared by every window size.
struct SlopeSums {
  std::vector<double> s0, c0, s1, c1;  // value and compensation
  explicit SlopeSums(const std::vector<double>& x)
      : s0(x.size() + 1, 0.0), c0(x.size() + 1, 0.0), s1(x.size() + 1, 0.0), c1(x.size() + 1, 0.0) {
    const double origin = x.empty() ? 0.0 : x[0];
    auto add = [](double sum, double v, double& out_sum) {  // returns the rounding error
      out_sum = sum + v;
      const double bb = out_sum - sum;
      return (sum - (out_sum - bb)) + (v - bb);
    };
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double v = x[i] - origin;
      c0[i + 1] = c0[i] + add(s0[i], v, s0[i + 1]);
      c1[i + 1] = c1[i] + add(s1[i], v * static_cast<double>(i), s1[i + 1]);
    }
  }
};

// Least-squares slope (per row) of x over [i-w, i+w] clipped to the log, from prefix sums.
// The rows whose window lies inside the log (all but w at each end) share one window length,
// so they run as a separate branch-free loop that vectorises; every row gets the same
// arithmetic as the clipped rows at the ends (the interior's mean index (a + b)/2 is i).
void window_slope(const SlopeSums& sums, std::size_t n, std::size_t w, std::vector<double>& slope) {
  slope.resize(n);
  auto clipped = [&](std::size_t i) {
    const std::size_t a = i > w ? i - w : 0;
    const std::size_t b = std::min(n - 1, i + w);
    if (b <= a) return 0.0;
    const double m = static_cast<double>(b - a + 1);
    const double mean_index = 0.5 * static_cast<double>(a + b);
    const double sum = (sums.s0[b + 1] - sums.s0[a]) + (sums.c0[b + 1] - sums.c0[a]);
    const double sum_ix = (sums.s1[b + 1] - sums.s1[a]) + (sums.c1[b + 1] - sums.c1[a]);
    const double sxx = m * (m * m - 1.0) / 12.0;
    return (sum_ix - mean_index * sum) / sxx;
  };
  const std::size_t interior_begin = std::min(n, w), interior_end = n > w ? std::max(interior_begin, n - w) : interior_begin;
  for (std::size_t i = 0; i < interior_begin; ++i) slope[i] = clipped(i);
  {
    const double m = static_cast<double>(2 * w + 1);
    const double sxx = m * (m * m - 1.0) / 12.0;
    const double* s0 = sums.s0.data() + 1 + w;  // s0[i + w + 1]
    const double* c0 = sums.c0.data() + 1 + w;
    const double* s1 = sums.s1.data() + 1 + w;
    const double* c1 = sums.c1.data() + 1 + w;
    const double* s0a = sums.s0.data();  // s0[i - w], offset by w below
    const double* c0a = sums.c0.data();
    const double* s1a = sums.s1.data();
    const double* c1a = sums.c1.data();
    double* out = slope.data();
    double mean_index = static_cast<double>(interior_begin);  // = i, exact (i < 2^53)
    for (std::size_t i = interior_begin; i < interior_end; ++i, mean_index += 1.0) {
      const double sum = (s0[i] - s0a[i - w]) + (c0[i] - c0a[i - w]);
      const double sum_ix = (s1[i] - s1a[i - w]) + (c1[i] - c1a[i - w]);
      out[i] = (sum_ix - mean_index * sum) / sxx;
    }
  }
  for (std::size_t i = interior_end; i < n; ++i) slope[i] = clipped(i);
}

struct ArmMotion {
  std::vector<int> sign;    // +1 advancing, -1 retracting, 0 still
  std::vector<char> slow;   // |speed| below half the arm's typical speed (creeping, not driven)
  std::size_t window = 4;
  bool moves = false;
  double noise = 0.0;       // per-sample noise of the signal
};

ArmMotion arm_motion(const std::vector<double>& x, double resolution) {
  ArmMotion out;
  const std::size_t n = x.size();
  out.sign.assign(n, 0);
  out.slow.assign(n, 1);
  out.noise = resolution;
  if (n < 3) return out;
  // An arm whose whole travel is within a few resolution steps did not move.
  const auto [lowest, highest] = std::minmax_element(x.begin(), x.end());
  if (*highest - *lowest <= 10.0 * resolution) return out;
  const double noise = sample_noise(x, resolution);
  out.noise = noise;
  const std::size_t stride = std::max<std::size_t>(1, n / 100000);  // typical speed from a sample
  const std::size_t cap = std::max<std::size_t>(4, std::min<std::size_t>(64, n / 20));
  const SlopeSums sums(x);
  std::vector<double> slope, speed;
  double threshold = 0.0, typical = 0.0;
  for (std::size_t w = 4;; w = std::min(cap, w + w / 2)) {
    window_slope(sums, n, w, slope);
    const double m = static_cast<double>(2 * w + 1);
    const double slope_noise = noise / std::sqrt(m * (m * m - 1.0) / 12.0);
    speed.clear();
    for (std::size_t i = 0; i < slope.size(); i += stride) speed.push_back(std::abs(slope[i]));
    typical = quantile_in_place(speed, 0.9);
    const double noise_threshold = 5.0 * slope_noise;
    out.window = w;
    out.moves = typical > 2.0 * noise_threshold;
    threshold = std::max(noise_threshold, 0.3 * typical);
    if (noise_threshold <= 0.15 * typical || w >= cap) break;
  }
  if (!out.moves) return out;
  for (std::size_t i = 0; i < n; ++i) {
    out.sign[i] = slope[i] > threshold ? 1 : slope[i] < -threshold ? -1 : 0;
    out.slow[i] = std::abs(slope[i]) < 0.5 * typical;
  }
  return out;
}

// A row's label before runs are formed; `idle` = no arm moves and out of contact,
// which takes the label of the phase before it.
enum class RowLabel { approach, load, hold, unload, shear_forward, shear_back, idle };

PhaseKind kind_of(RowLabel label) {
  switch (label) {
    case RowLabel::approach: return PhaseKind::approach;
    case RowLabel::load: return PhaseKind::load;
    case RowLabel::hold: return PhaseKind::hold;
    case RowLabel::unload: return PhaseKind::unload;
    case RowLabel::shear_forward:
    case RowLabel::shear_back: return PhaseKind::shear;
    case RowLabel::idle: return PhaseKind::unclassified;
  }
  return PhaseKind::unclassified;
}

struct Run {
  RowLabel label;
  std::size_t begin, end;
  std::size_t size() const { return end - begin; }
};

std::vector<Run> runs_of(const std::vector<RowLabel>& labels) {
  std::vector<Run> runs;
  for (std::size_t i = 0; i < labels.size();) {
    std::size_t j = i + 1;
    while (j < labels.size() && labels[j] == labels[i]) ++j;
    runs.push_back({labels[i], i, j});
    i = j;
  }
  return runs;
}

void coalesce(std::vector<Run>& runs) {
  std::vector<Run> out;
  for (const Run& r : runs) {
    if (!out.empty() && out.back().label == r.label) out.back().end = r.end;
    else out.push_back(r);
  }
  runs.swap(out);
}

// Merges every run shorter than min_rows into a neighbour, shortest first: into the
// neighbours when both carry one label, else into the longer neighbour.
void merge_short_runs(std::vector<Run>& runs, std::size_t min_rows) {
  coalesce(runs);
  while (runs.size() > 1) {
    std::size_t shortest = 0;
    for (std::size_t i = 1; i < runs.size(); ++i)
      if (runs[i].size() < runs[shortest].size()) shortest = i;
    if (runs[shortest].size() >= min_rows) break;
    const bool has_left = shortest > 0, has_right = shortest + 1 < runs.size();
    if (has_left && has_right && runs[shortest - 1].label != runs[shortest + 1].label) {
      // Between two different phases (a velocity crossing zero at a turnaround): the
      // boundary goes to the middle of the short run.
      const std::size_t middle = runs[shortest].begin + runs[shortest].size() / 2;
      runs[shortest - 1].end = middle;
      runs[shortest + 1].begin = middle;
      runs.erase(runs.begin() + static_cast<std::ptrdiff_t>(shortest));
    } else {
      runs[shortest].label = runs[has_left ? shortest - 1 : 1].label;
    }
    coalesce(runs);
  }
}

std::vector<double> moving_average(const std::vector<double>& x, std::size_t w) {
  const std::size_t n = x.size();
  std::vector<double> prefix(n + 1, 0.0), out(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + x[i];
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i > w ? i - w : 0, b = std::min(n - 1, i + w);
    out[i] = (prefix[b + 1] - prefix[a]) / static_cast<double>(b - a + 1);
  }
  return out;
}

// The resolution to judge a signal by: the metadata's, else the sensor default, but
// never coarser than the smallest step the signal actually takes (a foreign
// instrument with a finer sensor writes steps far below the bench's 0.02 N).
double effective_resolution(const std::vector<double>& x, double declared, bool from_metadata) {
  if (from_metadata) return declared;
  double smallest = declared;
  for (std::size_t i = 1; i < x.size(); ++i) {
    const double step = std::abs(x[i] - x[i - 1]);
    if (step > 0.0 && step < smallest) smallest = step;
  }
  return smallest;
}

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// Time that goes backwards (an export that restarts its clock in each segment) is made
// monotone: each restart continues one median sample interval after the row before it.
// The phases do not use time; the fits that do get the monotone copy from the report.
void make_time_monotone(const std::vector<double>& time, SegmentationReport& report) {
  report.monotone_time_s = time;
  std::vector<double> steps;
  for (std::size_t i = 1; i < time.size(); ++i)
    if (time[i] > time[i - 1]) steps.push_back(time[i] - time[i - 1]);
  const double dt = steps.empty() ? 1.0 : quantile(std::move(steps), 0.5);
  double offset = 0.0;
  std::size_t first = 0;
  for (std::size_t i = 1; i < time.size(); ++i) {
    if (time[i] < time[i - 1]) {
      if (report.time_restarts++ == 0) first = i;
      offset = report.monotone_time_s[i - 1] + dt - time[i];
    }
    report.monotone_time_s[i] = time[i] + offset;
  }
  if (report.time_restarts > 0)
    report.warnings.push_back("time goes back " + std::to_string(report.time_restarts) + " time(s), first at data row " +
                              std::to_string(first + 1) + " (" + number_text(time[first - 1]) + " s, then " +
                              number_text(time[first]) + " s), as in a record whose clock restarts in each segment; "
                              "phases were found from the arms and the force, and a monotone time continues each "
                              "restart one median sample interval (" + number_text(dt) + " s) later");
}

// The normal displacement as compression-positive: in contact, more force goes with more
// compression, so a column that falls as the load rises (a tip position, a gap) is read
// with its sign reversed. Judged only where the force rises well above its noise: a held
// normal force (a tangential test) says nothing about the sign.
std::vector<double> oriented_normal_disp(const ApparatusLog& log, double force_resolution, SegmentationReport& report) {
  std::vector<double> x = log.normal_disp_m;
  const std::vector<double>& f = log.normal_force_N;
  if (x.size() < 8) return x;
  const double low = quantile(f, 0.05), peak = quantile(f, 0.995);
  if (!(peak - low > 20.0 * force_resolution)) return x;
  const double floor = low + 0.2 * (peak - low);
  double sf = 0, sx = 0, m = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (f[i] > floor) sf += f[i], sx += x[i], ++m;
  if (m < 8) return x;
  const double mf = sf / m, mx = sx / m;
  double cov = 0, vf = 0, vx = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (f[i] > floor) {
      cov += (f[i] - mf) * (x[i] - mx);
      vf += (f[i] - mf) * (f[i] - mf);
      vx += (x[i] - mx) * (x[i] - mx);
    }
  const double r = vf > 0 && vx > 0 ? cov / std::sqrt(vf * vx) : 0.0;
  if (r < -0.5) {
    for (double& v : x) v = -v;
    report.normal_disp_reversed = true;
    report.warnings.push_back("the normal displacement falls as the load rises (correlation " + number_text(r) +
                              " over " + std::to_string(static_cast<std::size_t>(m)) +
                              " rows above a fifth of the peak force): phases were found with its sign reversed "
                              "(compression positive); the column itself is as read");
  }
  return x;
}

// Where the force leaves its out-of-contact level for good. The level and the band around
// it come from the rows before the force is a tenth of the way to its peak (their first
// half, clear of the contact's foot): the band holds the sample noise and any slow
// fluctuation (a ripple, a servo oscillation) that second differences do not see. The
// contact row is where the smoothed force last enters the band above, walking back from
// half-way up the loading, so an excursion of the ripple before contact is not a touch.
struct ContactBand {
  double baseline = 0.0, half_width = 0.0;
  std::size_t contact_row = 0;
};

ContactBand contact_band(const std::vector<double>& force, const std::vector<double>& smooth, std::size_t smooth_rows,
                         double resolution, double noise, bool arm_moves, SegmentationReport& report) {
  const std::size_t n = force.size();
  const std::size_t head = std::min<std::size_t>(n, std::max<std::size_t>(10, n / 50));
  const double head_median = quantile(std::vector<double>(force.begin(), force.begin() + static_cast<std::ptrdiff_t>(head)), 0.5);
  const double floor_band = std::max(3.0 * noise, 1.5 * resolution);
  ContactBand band{head_median, floor_band, 0};
  auto starts_in_contact = [&](double first_force) {
    band.baseline = 0.0;
    band.contact_row = 0;
    report.starts_in_contact = true;
    report.baseline_source = "not measured: the log starts in contact; the load cell's zero (0 N) is taken";
    if (arm_moves)
      report.warnings.push_back(
          "the log starts in contact (" + number_text(first_force) + " N over its first rows, against a noise of " +
          number_text(noise) + " N): there are no approach rows, so the force baseline is not measured and the load "
          "cell's zero (0 N) is taken; an offset of the load cell cannot be told from contact force, and the contact "
          "point lies before the first row: it is extrapolated from the loading curve");
  };
  // A log whose first rows carry a compressive force far above the load cell's resolution
  // and noise, and a fair part of its peak, starts in contact (a tangential test under its
  // normal force, a record cut after the touch); a smaller level is a load-cell offset.
  const double peak_force = *std::max_element(smooth.begin(), smooth.end());
  if (head_median >= 10.0 * std::max(resolution, noise) && head_median >= 0.02 * peak_force) {
    starts_in_contact(head_median);
    band.half_width = floor_band;
    report.force_baseline_N = 0.0;
    report.force_band_N = floor_band;
    return band;
  }
  const double peak = *std::max_element(smooth.begin(), smooth.end());
  std::size_t half = 0;
  while (half < n && smooth[half] <= head_median + 0.5 * (peak - head_median)) ++half;
  // The quiet rows and the contact row settle each other: the band from the rows before the
  // contact (its last fifth left out: a soft contact's foot), the contact from the band.
  std::size_t quiet = head, c = half;
  double slow = 0.0;
  for (int pass = 0; pass < 4; ++pass) {
    band.baseline = quantile(std::vector<double>(force.begin(), force.begin() + static_cast<std::ptrdiff_t>(quiet)), 0.5);
    std::vector<double> deviation(quiet);
    for (std::size_t i = 0; i < quiet; ++i) deviation[i] = std::abs(smooth[i] - band.baseline);
    slow = 1.25 * quantile(std::move(deviation), 0.9);  // a sine's |value| is above 0.99 of its amplitude a tenth of the time
    band.half_width = std::max(floor_band, slow);
    if (!(peak - band.baseline > 2.0 * band.half_width)) {  // the force never leaves its band: no contact to see
      band.contact_row = n;
      report.force_baseline_N = band.baseline;
      report.force_band_N = band.half_width;
      report.baseline_source = "median of data rows 1-" + std::to_string(quiet) + " (no contact seen)";
      return band;
    }
    c = half;
    while (c > 0 && smooth[c - 1] > band.baseline + band.half_width) --c;
    const std::size_t next = std::min(n, std::max(head, c - c / 5));
    if (next == quiet) break;
    quiet = next;
  }
  band.contact_row = c;
  report.force_baseline_N = band.baseline;
  report.force_band_N = band.half_width;
  report.baseline_source = "median of data rows 1-" + std::to_string(quiet) + ", before contact";
  if (c == 0) starts_in_contact(smooth[0]);
  // Reported when the smoothed force strays further than its averaged noise can take it
  // (four of its sigmas, plus half a resolution step: a reading that flips between two
  // levels averages to anything between them).
  const double averaged_noise = noise / std::sqrt(static_cast<double>(smooth_rows));
  if (slow / 1.25 > 4.0 * averaged_noise + 0.5 * resolution)
    report.warnings.push_back(
        "the force before contact fluctuates by +-" + number_text(slow / 1.25) + " N, more than its sample noise (" +
        number_text(noise) + " N): a ripple or servo oscillation; contact is taken where the force leaves that band "
        "for good (data row " + std::to_string(c + 1) + "), so the first rows of a soft contact may count as approach");
  return band;
}

// The residual sum of squares of a continuous two-line fit of y over rows [a, b) with its
// corner at each row k in [a + 2, b - 2) (level + slope before + slope after), in order.
std::vector<double> hinge_sse(const std::vector<double>& y, std::size_t a, std::size_t b) {
  std::vector<double> out;
  const double origin = y[a];
  for (std::size_t k = a + 2; k + 2 < b; ++k) {
    double s1 = 0, su = 0, sv = 0, suu = 0, svv = 0, sy = 0, suy = 0, svy = 0, syy = 0;
    for (std::size_t i = a; i < b; ++i) {
      const double t = static_cast<double>(i) - static_cast<double>(k);
      const double u = std::min(t, 0.0), v = std::max(t, 0.0), yi = y[i] - origin;
      s1 += 1, su += u, sv += v, suu += u * u, svv += v * v;
      sy += yi, suy += u * yi, svy += v * yi, syy += yi * yi;
    }
    // Normal equations [[s1 su sv] [su suu 0] [sv 0 svv]] beta = [sy suy svy] (u v = 0).
    const double det = s1 * suu * svv - su * su * svv - sv * sv * suu;
    double sse = syy;
    if (std::abs(det) > 0) {
      const double b0 = (sy * suu * svv - su * suy * svv - sv * svy * suu) / det;
      const double bu = (suy - su * b0) / suu, bv = (svy - sv * b0) / svv;
      sse = syy - (b0 * sy + bu * suy + bv * svy);
    }
    out.push_back(std::max(sse, 0.0));
  }
  return out;
}

// The corner both signals share: the row that maximises their joint likelihood with each
// signal's noise unknown, i.e. minimises the sum of log SSE. No weights to choose: a
// signal whose bend stands out against its own scatter (a displacement-controlled arm
// where the force carries a ripple, a load-controlled force where the displacement
// creeps) dominates by itself. A floor of the sensor's own noise keeps a noiseless
// signal from taking log 0.
std::size_t shared_corner(const std::vector<double>& force, const std::vector<double>& disp, std::size_t a,
                          std::size_t b, double force_floor, double disp_floor) {
  const std::vector<double> f = hinge_sse(force, a, b), x = hinge_sse(disp, a, b);
  const double m = static_cast<double>(b - a);
  std::size_t best = 0;
  double best_score = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < f.size(); ++k) {
    const double score = std::log(f[k] + m * force_floor * force_floor) + std::log(x[k] + m * disp_floor * disp_floor);
    if (score < best_score) best_score = score, best = k;
  }
  return a + 2 + best;
}

bool is_normal_contact(RowLabel label) {
  return label == RowLabel::load || label == RowLabel::hold || label == RowLabel::unload;
}

// A hold is a force that stays within its band; a "hold" whose force goes on rising (or
// falling) by several bands from its start to its end is a slow loading (unloading): the
// early, slow part of a load-controlled indenter's ramp that the relative speed
// threshold calls still.
void relabel_moving_holds(std::vector<Run>& runs, const std::vector<double>& smooth_force, double band) {
  for (Run& r : runs) {
    if (r.label != RowLabel::hold || r.size() < 4) continue;
    const std::size_t k = std::max<std::size_t>(2, r.size() / 10);
    const double start = quantile(std::vector<double>(smooth_force.begin() + static_cast<std::ptrdiff_t>(r.begin),
                                                      smooth_force.begin() + static_cast<std::ptrdiff_t>(r.begin + k)), 0.5);
    const double end = quantile(std::vector<double>(smooth_force.begin() + static_cast<std::ptrdiff_t>(r.end - k),
                                                    smooth_force.begin() + static_cast<std::ptrdiff_t>(r.end)), 0.5);
    if (std::abs(end - start) > 4.0 * band) r.label = end > start ? RowLabel::load : RowLabel::unload;
  }
  coalesce(runs);
}

// Moves each boundary between loading, holding and unloading to where the force and the
// normal displacement bend (shared_corner): the windowed slopes that found the phases lag
// a change of motion by a part of their window, a corner does not. The fit spans from the
// middle of the phase before to the middle of the phase after (at most four windows each
// side), so the phases' other ends stay out of it; the corner row is the last of the phase
// before (a new motion shows in the sample after it).
void refine_normal_boundaries(std::vector<Run>& runs, const std::vector<double>& force,
                              const std::vector<double>& disp, std::size_t window, double force_noise,
                              double disp_noise) {
  const std::size_t reach = 4 * window;
  for (std::size_t j = 1; j < runs.size(); ++j) {
    Run& before = runs[j - 1];
    Run& after = runs[j];
    if (!is_normal_contact(before.label) || !is_normal_contact(after.label)) continue;
    const std::size_t boundary = after.begin;
    const std::size_t a = std::max(before.begin + before.size() / 2, boundary > reach ? boundary - reach : 0);
    const std::size_t b = std::min(after.begin + (after.size() + 1) / 2, boundary + reach);
    if (b < a + 8) continue;
    const std::size_t corner = shared_corner(force, disp, a, b, 0.1 * force_noise, 0.1 * disp_noise);
    const std::size_t moved = std::clamp(corner + 1, before.begin + 1, after.end - 1);
    before.end = after.begin = moved;
  }
}

// Pop-ins: inside a loading phase, a run of rows whose displacement step stands far out of
// the steps around it (by four times a step's noise, from the sensor's own noise) and stays
// (the readings after it stand above those before) while the
// force rises by much less than the loading's stiffness would give for that step.
void find_pop_ins(SegmentationReport& report, const std::vector<double>& disp, const std::vector<double>& force,
                  double disp_noise) {
  for (const Phase& p : report.phases) {
    if (p.kind != PhaseKind::load || p.end < p.begin + 16) continue;
    const double travel = disp[p.end - 1] - disp[p.begin];
    if (!(travel > 0)) continue;
    const double stiffness = (force[p.end - 1] - force[p.begin]) / travel;
    std::vector<double> steps;
    for (std::size_t i = p.begin + 1; i < p.end; ++i) steps.push_back(disp[i] - disp[i - 1]);
    // the steps around each row (a load-controlled indenter's steps change along the loading)
    const std::size_t half = 15;
    std::vector<double> typical(steps.size());
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const std::size_t lo = i > half ? i - half : 0, hi = std::min(steps.size(), i + half + 1);
      typical[i] = quantile(std::vector<double>(steps.begin() + static_cast<std::ptrdiff_t>(lo),
                                                steps.begin() + static_cast<std::ptrdiff_t>(hi)), 0.5);
    }
    const double spread = std::sqrt(2.0) * disp_noise;  // of one step, from the sensor's noise
    auto local = [&](std::size_t r) { return typical[r - p.begin - 1]; };
    for (std::size_t i = p.begin + 1; i < p.end; ++i) {
      auto bursts = [&](std::size_t r) {
        const double dx = disp[r] - disp[r - 1];
        if (!(dx - local(r) > 4.0 * spread) || !(force[r] - force[r - 1] < 0.25 * stiffness * dx)) return false;
        // and it stays: the four readings after stand above the four before by more than
        // the advance (a noise spike comes back); the means' noise is a step's / sqrt(4).
        if (r < p.begin + 4 || r + 4 > p.end) return true;
        double before = 0.0, after = 0.0;
        for (std::size_t k = 0; k < 4; ++k) before += disp[r - 1 - k], after += disp[r + k];
        return (after - before) / 4.0 - 4.0 * local(r) > 6.0 * spread / 2.0;
      };
      if (!bursts(i)) continue;
      PopIn pop{i, i, 0.0, force[i - 1]};
      while (pop.end < p.end && bursts(pop.end)) {
        pop.size_m += disp[pop.end] - disp[pop.end - 1] - local(pop.end);
        ++pop.end;
      }
      report.pop_ins.push_back(pop);
      i = pop.end;
    }
  }
  if (!report.pop_ins.empty()) {
    std::string list;
    for (const PopIn& pop : report.pop_ins)
      list += (list.empty() ? "" : ", ") + number_text(pop.size_m * 1e6) + " um at " + number_text(pop.force_N) +
              " N (data row " + std::to_string(pop.begin + 1) + ")";
    report.warnings.push_back(std::to_string(report.pop_ins.size()) +
                              " pop-in(s), displacement bursts at about constant load, kept inside their loading "
                              "phase: " + list);
  }
}

}  // namespace

std::vector<Phase> split_shear_legs(const ApparatusLog& log, std::size_t begin, std::size_t end,
                                    const SegmentationSettings& settings) {
  end = std::min(end, log.rows());
  if (begin >= end) return {};
  const std::vector<double> x(log.tangential_disp_m.begin() + static_cast<std::ptrdiff_t>(begin),
                              log.tangential_disp_m.begin() + static_cast<std::ptrdiff_t>(end));
  const double disp_resolution = effective_resolution(
      x, metadata_number(log, "disp_resolution_um", settings.disp_resolution_m * 1e6) * 1e-6,
      log.metadata.count("disp_resolution_um") > 0);
  const ArmMotion motion = arm_motion(x, disp_resolution);
  std::vector<RowLabel> labels(x.size(), RowLabel::idle);
  for (std::size_t i = 0; i < x.size(); ++i)
    if (motion.sign[i] != 0) labels[i] = motion.sign[i] > 0 ? RowLabel::shear_forward : RowLabel::shear_back;
  // A still row belongs to the leg around it.
  for (std::size_t i = 1; i < labels.size(); ++i)
    if (labels[i] == RowLabel::idle) labels[i] = labels[i - 1];
  for (std::size_t i = labels.size(); i-- > 1;)
    if (labels[i - 1] == RowLabel::idle) labels[i - 1] = labels[i];
  std::vector<Run> runs = runs_of(labels);
  merge_short_runs(runs, std::max(settings.min_phase_rows, motion.window));
  std::vector<Phase> legs;
  for (const Run& r : runs)
    legs.push_back(Phase{PhaseKind::shear, begin + r.begin, begin + r.end,
                         r.label == RowLabel::shear_back ? -1 : r.label == RowLabel::shear_forward ? 1 : 0});
  if (legs.size() == 1 && legs[0].direction == 0) legs[0].direction = 1;
  return legs;
}

void orient_shear_legs(std::vector<Phase>& phases) {
  int first = 0;
  for (const Phase& p : phases)
    if (p.kind == PhaseKind::shear && p.direction != 0) {
      first = p.direction;
      break;
    }
  if (first == 0) return;
  for (Phase& p : phases)
    if (p.kind == PhaseKind::shear) p.direction *= first;
}

std::vector<Phase> segment_phases(const ApparatusLog& log, const SegmentationSettings& settings) {
  return segment_phases_with_report(log, settings).phases;
}

SegmentationReport segment_phases_with_report(const ApparatusLog& log, const SegmentationSettings& settings) {
  SegmentationReport report;
  const std::size_t n = log.rows();
  if (n == 0) return report;
  make_time_monotone(log.time_s, report);
  const bool force_declared = log.metadata.count("force_resolution_N") > 0;
  const bool disp_declared = log.metadata.count("disp_resolution_um") > 0;
  const double force_resolution = effective_resolution(
      log.normal_force_N, metadata_number(log, "force_resolution_N", settings.force_resolution_N), force_declared);
  const double disp_default = metadata_number(log, "disp_resolution_um", settings.disp_resolution_m * 1e6) * 1e-6;

  const std::vector<double> normal_disp = oriented_normal_disp(log, force_resolution, report);
  const ArmMotion normal = arm_motion(normal_disp, effective_resolution(normal_disp, disp_default, disp_declared));
  const ArmMotion tangential =
      arm_motion(log.tangential_disp_m, effective_resolution(log.tangential_disp_m, disp_default, disp_declared));
  const ArmMotion force_motion = arm_motion(log.normal_force_N, force_resolution);

  report.force_noise_N = sample_noise(log.normal_force_N, force_resolution);
  const std::size_t smooth_half = std::max<std::size_t>(2, normal.window / 2);
  const std::vector<double> smooth_force = moving_average(log.normal_force_N, smooth_half);
  const ContactBand band = contact_band(log.normal_force_N, smooth_force, 2 * smooth_half + 1, force_resolution,
                                        report.force_noise_N, normal.moves, report);
  report.contact_row = band.contact_row;
  const double contact_threshold = band.baseline + band.half_width;

  auto force_swing = [&](std::size_t i) {
    const std::size_t w = force_motion.window, a = i > w ? i - w : 0, b = std::min(n - 1, i + w);
    return std::abs(smooth_force[b] - smooth_force[a]);
  };
  std::vector<RowLabel> labels(n, RowLabel::idle);
  for (std::size_t i = 0; i < n; ++i) {
    const bool touched = i >= band.contact_row;  // the force has left its baseline band for good
    const bool contact = touched && smooth_force[i] > contact_threshold;
    // A force-controlled hold: the force stays within its band while the arm creeps at
    // most (a slow advance that is not loading: the force does not rise with it).
    const bool force_held = contact && force_motion.moves && force_motion.sign[i] == 0 && normal.sign[i] >= 0 &&
                            normal.slow[i];
    if (tangential.sign[i] != 0) labels[i] = tangential.sign[i] > 0 ? RowLabel::shear_forward : RowLabel::shear_back;
    else if (!touched) labels[i] = RowLabel::approach;  // whichever way the arm moves before the first touch
    else if (force_held) labels[i] = RowLabel::hold;
    else if (normal.sign[i] > 0) labels[i] = RowLabel::load;
    else if (normal.sign[i] < 0) labels[i] = RowLabel::unload;  // retraction, also past separation
    // A still arm under a moving force: a load-controlled instrument (an indenter's tip
    // barely moves while a plastic contact unloads); the force says which way, when it
    // moves across a window by more than its band (a ripple's swing) can take it.
    else if (contact && force_motion.moves && force_motion.sign[i] != 0 && force_swing(i) > 2.0 * band.half_width)
      labels[i] = force_motion.sign[i] > 0 ? RowLabel::load : RowLabel::unload;
    else if (contact) labels[i] = RowLabel::hold;
  }
  // Idle rows (still, out of contact) continue the phase before them; at the start, approach.
  for (std::size_t i = 0; i < n; ++i)
    if (labels[i] == RowLabel::idle) labels[i] = i == 0 ? RowLabel::approach : labels[i - 1];

  std::vector<Run> runs = runs_of(labels);
  const std::size_t window = std::max(normal.moves ? normal.window : 0, tangential.moves ? tangential.window : 0);
  merge_short_runs(runs, std::max(settings.min_phase_rows, window));
  relabel_moving_holds(runs, smooth_force, band.half_width);
  merge_short_runs(runs, std::max(settings.min_phase_rows, window));
  refine_normal_boundaries(runs, log.normal_force_N, normal_disp, std::max<std::size_t>(window, 4), report.force_noise_N,
                           normal.noise);

  report.phases.reserve(runs.size());
  for (const Run& r : runs)
    report.phases.push_back(Phase{kind_of(r.label), r.begin, r.end,
                                  r.label == RowLabel::shear_forward ? 1 : r.label == RowLabel::shear_back ? -1 : 0});
  orient_shear_legs(report.phases);
  find_pop_ins(report, normal_disp, log.normal_force_N, normal.noise);
  return report;
}

std::vector<PhaseKind> phase_kind_per_row(const std::vector<Phase>& phases, std::size_t rows) {
  std::vector<PhaseKind> kinds(rows, PhaseKind::unclassified);
  for (const Phase& p : phases)
    for (std::size_t i = p.begin; i < std::min(p.end, rows); ++i) kinds[i] = p.kind;
  return kinds;
}

}  // namespace graincal
