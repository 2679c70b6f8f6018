#include "lib/fit/log_scales.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "lib/fit/log_access.hpp"

namespace graincal::fit {

namespace {

double span_of(const std::vector<double>& x) {
  if (x.empty()) return 0;
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  return *hi - *lo;
}

// v to 6 significant digits, through its decimal text (so 0.019999999999999997 is 0.02).
double six_digits(double v) {
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, v, std::chars_format::scientific, 5);
  double out = v;
  std::from_chars(text, written.ptr, out);
  return out;
}

SensorResolution resolution_of(const ApparatusLog& log, std::optional<double> caller, const std::string& key,
                               double key_to_si, const std::vector<double>& readings) {
  SensorResolution r;
  r.metadata_key = key;
  std::optional<double> declared = caller;
  if (!declared)
    if (auto v = metadata_number(log, key)) declared = *v * key_to_si;
  if (declared && *declared > 0 && std::isfinite(*declared)) {
    r.step = *declared;
    r.source = SensorResolution::Source::declared;
  } else if (auto step = infer_lattice_step(readings)) {
    r.step = *step;
    r.source = SensorResolution::Source::inferred;
  }
  return r;
}

}  // namespace

std::optional<double> infer_lattice_step(const std::vector<double>& readings) {
  const double span = span_of(readings);
  if (!(span > 0) || !std::isfinite(span)) return std::nullopt;
  std::vector<double> changes;
  changes.reserve(readings.size());
  for (std::size_t i = 1; i < readings.size(); ++i) {
    const double d = std::abs(readings[i] - readings[i - 1]);
    if (d > 1e-9 * span) changes.push_back(d);
  }
  if (changes.size() < 10) return std::nullopt;
  const double smallest = *std::min_element(changes.begin(), changes.end());
  // The step: the smallest change, or a whole fraction of it (a signal whose changes are
  // all several steps, 6 and 7 steps say, has a smallest change of 6 steps), the first of
  // smallest/1 ... smallest/20 that 95 % of the changes are whole multiples of, to 1 % of
  // a step. Refined as the median of change / multiple over those changes (a decimal step
  // read back through a unit conversion differs from it in the last bits). Continuous
  // readings fit no candidate: a random change lands within 1 % of a multiple 2 % of the time.
  for (int divisor = 1; divisor <= 20; ++divisor) {
    const double candidate = smallest / divisor;
    std::vector<double> estimates;
    estimates.reserve(changes.size());
    for (const double d : changes) {
      const double multiple = std::round(d / candidate);
      if (multiple >= 1 && std::abs(d / candidate - multiple) <= 0.01) estimates.push_back(d / multiple);
    }
    if (double(estimates.size()) < 0.95 * double(changes.size())) continue;
    std::nth_element(estimates.begin(), estimates.begin() + std::ptrdiff_t(estimates.size() / 2), estimates.end());
    return six_digits(estimates[estimates.size() / 2]);
  }
  return std::nullopt;
}

LogScales log_scales(const ApparatusLog& log, std::optional<double> caller_force_N, std::optional<double> caller_disp_m) {
  LogScales s;
  s.force_span_N = span_of(log.normal_force_N);
  s.disp_span_m = span_of(log.normal_disp_m);
  s.tangential_force_span_N = span_of(log.tangential_force_N);
  s.tangential_disp_span_m = span_of(log.tangential_disp_m);
  s.duration_s = log.time_s.empty() ? 0.0 : log.time_s.back() - log.time_s.front();
  s.force_resolution = resolution_of(log, caller_force_N, "force_resolution_N", 1.0, log.normal_force_N);
  s.disp_resolution = resolution_of(log, caller_disp_m, "disp_resolution_um", 1e-6, log.normal_disp_m);
  s.tangential_force_resolution = resolution_of(log, caller_force_N, "force_resolution_N", 1.0, log.tangential_force_N);
  s.tangential_disp_resolution = resolution_of(log, caller_disp_m, "disp_resolution_um", 1e-6, log.tangential_disp_m);
  return s;
}

std::string describe(const SensorResolution& r, const char* unit) {
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, r.step, std::chars_format::general, 4);
  const std::string value(text, written.ptr);
  switch (r.source) {
    case SensorResolution::Source::declared: return value + " " + unit + " (declared, " + r.metadata_key + ")";
    case SensorResolution::Source::inferred:
      return value + " " + unit + " (inferred from the readings' lattice; declare " + r.metadata_key + " to override)";
    case SensorResolution::Source::continuous: break;
  }
  return "continuous (the readings show no lattice; declare " + r.metadata_key + " if the sensor has one)";
}

}  // namespace graincal::fit
