// Phases from arm motion. Each arm's velocity is the least-squares slope of its
// displacement over a window of 2w+1 rows: a slope, not a difference of neighbours,
// because a slow arm (0.005 um per row) moves by less than the sensor's resolution
// (0.01 um) between samples. w grows until the noise of that slope is a small part of
// the arm's typical speed. An arm moves where |slope| exceeds both a noise threshold
// and a fraction of its typical speed; contact is the smoothed normal force above its
// baseline by more than the load cell's noise. Runs shorter than a few rows (a
// velocity crossing zero at a reversal, a noise spike) are merged into a neighbour.
#include "data_formats/log/phase_segmentation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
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
  std::vector<int> sign;  // +1 advancing, -1 retracting, 0 still
  std::size_t window = 4;
  bool moves = false;
};

ArmMotion arm_motion(const std::vector<double>& x, double resolution) {
  ArmMotion out;
  const std::size_t n = x.size();
  out.sign.assign(n, 0);
  if (n < 3) return out;
  // An arm whose whole travel is within a few resolution steps did not move.
  const auto [lowest, highest] = std::minmax_element(x.begin(), x.end());
  if (*highest - *lowest <= 10.0 * resolution) return out;
  const double noise = sample_noise(x, resolution);
  const std::size_t stride = std::max<std::size_t>(1, n / 100000);  // typical speed from a sample
  const std::size_t cap = std::max<std::size_t>(4, std::min<std::size_t>(64, n / 20));
  const SlopeSums sums(x);
  std::vector<double> slope, speed;
  double threshold = 0.0;
  for (std::size_t w = 4;; w = std::min(cap, w + w / 2)) {
    window_slope(sums, n, w, slope);
    const double m = static_cast<double>(2 * w + 1);
    const double slope_noise = noise / std::sqrt(m * (m * m - 1.0) / 12.0);
    speed.clear();
    for (std::size_t i = 0; i < slope.size(); i += stride) speed.push_back(std::abs(slope[i]));
    const double typical = quantile_in_place(speed, 0.9);
    const double noise_threshold = 5.0 * slope_noise;
    out.window = w;
    out.moves = typical > 2.0 * noise_threshold;
    threshold = std::max(noise_threshold, 0.3 * typical);
    if (noise_threshold <= 0.15 * typical || w >= cap) break;
  }
  if (!out.moves) return out;
  for (std::size_t i = 0; i < n; ++i) out.sign[i] = slope[i] > threshold ? 1 : slope[i] < -threshold ? -1 : 0;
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

double baseline_of(const std::vector<double>& force, double force_resolution) {
  const std::size_t head = std::min<std::size_t>(force.size(), std::max<std::size_t>(10, force.size() / 50));
  std::vector<double> first(force.begin(), force.begin() + static_cast<std::ptrdiff_t>(head));
  const double median = quantile(std::move(first), 0.5);
  // A log that starts far above the load cell's resolution starts in contact (a
  // tangential test under its normal force): the zero of the load cell is the baseline.
  return std::abs(median) < 10.0 * force_resolution ? median : 0.0;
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
  const std::size_t n = log.rows();
  if (n == 0) return {};
  const bool force_declared = log.metadata.count("force_resolution_N") > 0;
  const bool disp_declared = log.metadata.count("disp_resolution_um") > 0;
  const double force_resolution = effective_resolution(
      log.normal_force_N, metadata_number(log, "force_resolution_N", settings.force_resolution_N), force_declared);
  const double disp_default = metadata_number(log, "disp_resolution_um", settings.disp_resolution_m * 1e6) * 1e-6;

  const ArmMotion normal =
      arm_motion(log.normal_disp_m, effective_resolution(log.normal_disp_m, disp_default, disp_declared));
  const ArmMotion tangential =
      arm_motion(log.tangential_disp_m, effective_resolution(log.tangential_disp_m, disp_default, disp_declared));

  const double force_noise = sample_noise(log.normal_force_N, force_resolution);
  const double baseline = baseline_of(log.normal_force_N, force_resolution);
  const std::vector<double> smooth_force = moving_average(log.normal_force_N, std::max<std::size_t>(2, normal.window / 2));
  const double contact_threshold = baseline + std::max(3.0 * force_noise, 1.5 * force_resolution);

  std::vector<RowLabel> labels(n, RowLabel::idle);
  for (std::size_t i = 0; i < n; ++i) {
    const bool contact = smooth_force[i] > contact_threshold;
    if (tangential.sign[i] != 0) labels[i] = tangential.sign[i] > 0 ? RowLabel::shear_forward : RowLabel::shear_back;
    else if (normal.sign[i] > 0) labels[i] = contact ? RowLabel::load : RowLabel::approach;
    else if (normal.sign[i] < 0) labels[i] = RowLabel::unload;  // retraction, also past separation
    else if (contact) labels[i] = RowLabel::hold;
  }
  // Idle rows (still, out of contact) continue the phase before them; at the start, approach.
  for (std::size_t i = 0; i < n; ++i)
    if (labels[i] == RowLabel::idle) labels[i] = i == 0 ? RowLabel::approach : labels[i - 1];

  std::vector<Run> runs = runs_of(labels);
  const std::size_t window = std::max(normal.moves ? normal.window : 0, tangential.moves ? tangential.window : 0);
  merge_short_runs(runs, std::max(settings.min_phase_rows, window));

  std::vector<Phase> phases;
  phases.reserve(runs.size());
  for (const Run& r : runs)
    phases.push_back(Phase{kind_of(r.label), r.begin, r.end,
                           r.label == RowLabel::shear_forward ? 1 : r.label == RowLabel::shear_back ? -1 : 0});
  orient_shear_legs(phases);
  return phases;
}

std::vector<PhaseKind> phase_kind_per_row(const std::vector<Phase>& phases, std::size_t rows) {
  std::vector<PhaseKind> kinds(rows, PhaseKind::unclassified);
  for (const Phase& p : phases)
    for (std::size_t i = p.begin; i < std::min(p.end, rows); ++i) kinds[i] = p.kind;
  return kinds;
}

}  // namespace graincal
