#include "lib/fit/normal_fit.hpp"

#include <gsl/gsl_fit.h>

#include <algorithm>
#include <charconv>
#include <cmath>

#include "lib/fit/loading_verdict.hpp"
#include "lib/fit/log_access.hpp"

namespace graincal::fit {

namespace {

// As an ostream with precision 4 writes it (printf "%.4g"), without building a stream.
std::string fmt(double v) {
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, v, std::chars_format::general, 4);
  return std::string(text, written.ptr);
}

NormalFitResult failed(NormalFitResult r, const std::string& why) {
  r.summary.law = "hertz_plastic_offset";
  r.summary.usable = false;
  r.summary.converged = false;
  r.summary.message = why;
  return r;
}

// Per-sample σ of the displacement residual: both sensors' noise (effective variance).
void set_weights(std::vector<Sample>& samples, const HertzPlasticOffsetModel& model, const double* p,
                 const NoiseFloor& noise) {
  const double E_star = effective_modulus(p[0], model.poisson);
  for (Sample& s : samples) {
    // dδ/dF (hertz_plastic_offset_compliance's expression; every window force is > 0, so
    // its absolute floor at 1e-12 N, which a log in µN would reach, is not needed).
    const double h = laws::hertz_overlap_at_force(s.x, E_star, model.R_star_m);
    const double c = s.x > 0 ? p[1] / p[3] * std::exp(-s.x / p[3]) + 2.0 / 3.0 * h / s.x
                             : laws::hertz_plastic_offset_compliance(s.x, E_star, model.R_star_m, p[1], p[3]);
    s.sigma = std::sqrt(noise.disp_sigma_m * noise.disp_sigma_m + c * c * noise.force_sigma_N * noise.force_sigma_N);
  }
}

// What the log's shape says of Hertz (lib/fit/loading_verdict.hpp): a loading that is
// mostly plastic gets a verdict instead of numbers; pop-ins on an elastic one a note.
void judge_loading(NormalFitResult& result, const ApparatusLog& log, const std::vector<Phase>& phases,
                   std::size_t window_begin, std::size_t peak) {
  result.pop_ins = find_pop_ins(log.normal_disp_m, log.normal_force_N, window_begin, peak + 1);
  result.unloading_recovery =
      unloading_recovery(log, phases, peak, result.contact_disp_initial_m, result.noise.baseline_force_N);
  FitSummary& s = result.summary;
  if (result.unloading_recovery && *result.unloading_recovery < kMostlyPlasticRecovery) {
    std::string verdict = "loading is mostly plastic: only " + fmt(100.0 * *result.unloading_recovery) +
                          " % of the travel from the contact to the peak that an elastic contact gives back comes back "
                          "on unloading (Hertz returns all but its plastic offset), so Hertz does not describe it";
    if (!result.pop_ins.empty()) verdict += "; " + describe_pop_ins(result.pop_ins);
    s.message = verdict;  // the fit's own trouble (a bound, no covariance) follows from it
    s.usable = false;
    s.point_estimate = false;
    return;
  }
  if (!result.pop_ins.empty())
    s.notes.push_back(describe_pop_ins(result.pop_ins) +
                      ": steps the law does not have; run graincal diagnose to see what they do to the fit");
}

}  // namespace

HertzPlasticOffsetBatch::HertzPlasticOffsetBatch(const HertzPlasticOffsetModel& model,
                                                 const std::vector<Sample>& samples) {
  // h = (3F/(4E*√R*))^{2/3} with E* = E/(2(1−ν²)): h = (k F)^{2/3} E^{−2/3}.
  const double k = 3.0 * 2.0 * (1.0 - model.poisson * model.poisson) / (4.0 * std::sqrt(model.R_star_m));
  force_N_.reserve(samples.size());
  hertz_factor_.reserve(samples.size());
  for (const Sample& s : samples) {
    force_N_.push_back(s.x);
    const double x = k * s.x;
    hertz_factor_.push_back(s.x > 0 ? std::cbrt(x * x) : 0.0);
  }
}

void HertzPlasticOffsetBatch::evaluate(const double* p, double* value, double* dvalue_dp) const {
  const double E = p[0], delta0 = p[1], contact = p[2], Fy = p[3];
  const double E_factor = 1.0 / std::cbrt(E * E);  // E^{−2/3}
  const double inv_Fy = 1.0 / Fy;
  const std::size_t n = force_N_.size();
  for (std::size_t k = 0; k < n; ++k) {
    const double F = force_N_[k];
    double* g = dvalue_dp ? dvalue_dp + 4 * k : nullptr;
    if (!(F > 0)) {
      value[k] = contact;
      if (g) g[0] = 0, g[1] = 0, g[2] = 1, g[3] = 0;
      continue;
    }
    const double e = std::exp(-F * inv_Fy);
    const double h = hertz_factor_[k] * E_factor;
    value[k] = contact + delta0 * (1.0 - e) + h;
    if (g) {
      g[0] = -2.0 / 3.0 * h / E;
      g[1] = 1.0 - e;
      g[2] = 1.0;
      g[3] = -delta0 * e * F * inv_Fy * inv_Fy;
    }
  }
}

NormalFitResult fit_normal_test(const ApparatusLog& log, const NormalFitSettings& settings) {
  NormalFitResult result;
  const ContactGeometry geometry = geometry_of(log);
  result.R_star_m = geometry.R_star();
  result.poisson = geometry.nu;
  result.summary.law = "hertz_plastic_offset";
  result.scales = log_scales(log, settings.force_resolution_N, settings.disp_resolution_m);
  const LogScales& scales = result.scales;
  const double res_F = scales.force_resolution.step, res_d = scales.disp_resolution.step;

  const std::vector<double>& F = log.normal_force_N;
  const std::vector<double>& D = log.normal_disp_m;
  if (!(scales.force_span_N > 0) || !(scales.disp_span_m > 0))
    return failed(result, std::string("the normal ") + (scales.force_span_N > 0 ? "displacement" : "force") +
                              " never changes in this log: no loading to fit (check the column mapping, --column)");
  const auto phases = phases_of(log, res_F, res_d);
  const LoadingBranch branch = first_loading_branch(phases, F);
  if (!branch.found)
    return failed(result, "no loading branch in this log (no 'load' phase that carries the force to half its peak): "
                          "nothing to fit; a log with a phase column names it 'load'");

  // Noise floor and baseline from the rows out of contact before the loading branch
  // (lib/fit/log_access.hpp: branch_noise_floor).
  std::size_t approach_begin = branch.begin, approach_end = branch.begin;
  result.noise = branch_noise_floor(log, phases, branch, scales, &approach_begin, &approach_end);
  const NoiseFloor& noise = result.noise;

  // Loading branch up to its peak force.
  std::size_t peak = branch.begin;
  for (std::size_t i = branch.begin; i < branch.end; ++i)
    if (F[i] > F[peak]) peak = i;
  const double Fmax = F[peak] - noise.baseline_force_N;
  const double contact_threshold = 3.0 * noise.force_sigma_N;
  const double F_lo = settings.force_lower_N >= 0 ? settings.force_lower_N : std::max(2.0 * res_F, contact_threshold);
  if (!(Fmax > F_lo))
    return failed(result, "force never rises above the noise floor: peak " + fmt(Fmax) + " N above the baseline " +
                              fmt(noise.baseline_force_N) + " N, the window needs more than " + fmt(F_lo) +
                              " N (2 x resolution or 3 sigma_F); if the load cell is finer than " +
                              describe(scales.force_resolution, "N") + ", declare force_resolution_N");

  // Contact point: first row from which force stays above 3σ_F for 5 rows.
  const std::size_t persist = 5;
  std::size_t contact = peak;
  for (std::size_t i = approach_begin; i + persist <= peak + 1; ++i) {
    bool above = true;
    for (std::size_t j = i; j < i + persist && above; ++j) above = F[j] - noise.baseline_force_N > contact_threshold;
    if (above) { contact = i; break; }
  }
  result.contact_row = contact;
  result.contact_disp_initial_m = D[contact];

  // Window: loading rows from the contact on, force above F_lo, up to the peak.
  std::size_t wbegin = std::max(contact, branch.begin);
  while (wbegin < peak && F[wbegin] - noise.baseline_force_N < F_lo) ++wbegin;
  std::vector<Sample> samples;
  for (std::size_t i = wbegin; i <= peak; ++i) {
    const double Fp = F[i] - noise.baseline_force_N;
    if (Fp < F_lo) continue;
    Sample s;
    s.x = Fp;
    s.y = D[i];
    s.t = log.time_s[i];
    samples.push_back(s);
  }
  auto& window = result.summary.window;
  window.rows = {{wbegin, peak + 1}};
  window.n_points = samples.size();
  window.force_lower_N = F_lo;
  window.force_upper_N = Fmax;
  window.rule = "first loading branch, rows " + std::to_string(wbegin) + ".." + std::to_string(peak) +
                " (from where force leaves the noise floor up to the peak force), force above baseline >= " + fmt(F_lo) +
                " N = max(2 x resolution, 3 sigma_F); approach, holds, unloading and later cycles excluded; baseline " +
                fmt(noise.baseline_force_N) + " N (" + noise.source + "); force resolution " +
                describe(scales.force_resolution, "N") + ", displacement resolution " + describe(scales.disp_resolution, "m");
  if (samples.size() < settings.min_points)
    return failed(result, "too few points in contact: " + std::to_string(samples.size()) + " rows above " + fmt(F_lo) +
                              " N on the loading branch, need at least " + std::to_string(settings.min_points) +
                              "; a log sampled faster, or a finer declared force_resolution_N, gives more");

  // The log's scales for the parameters: the travel from the contact to the peak, the peak
  // force, and the modulus a Hertz contact needs to carry that force over that travel.
  const double dc0 = result.contact_disp_initial_m;
  const double travel = D[peak] - dc0 > 0 ? D[peak] - dc0 : scales.disp_span_m;
  const double hertz_factor = 2.0 * (1.0 - geometry.nu * geometry.nu) * 3.0 / (4.0 * std::sqrt(result.R_star_m));
  const double E_scale = hertz_factor * Fmax / std::pow(travel, 1.5);

  // Initial values: F'^{2/3} is linear in δ on the Hertzian part (upper half of the window).
  std::vector<double> xs, ys;
  for (const Sample& s : samples)
    if (s.x >= 0.5 * Fmax) xs.push_back(s.y), ys.push_back(std::cbrt(s.x * s.x));
  double E0 = E_scale, origin = result.contact_disp_initial_m;
  if (xs.size() >= 3) {
    double c0, c1, cov00, cov01, cov11, sumsq;
    gsl_fit_linear(xs.data(), 1, ys.data(), 1, xs.size(), &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
    if (c1 > 0) {
      const double K = std::pow(c1, 1.5);
      const double E_star = 3.0 * K / (4.0 * std::sqrt(result.R_star_m));
      E0 = 2.0 * (1.0 - geometry.nu * geometry.nu) * E_star;
      origin = -c0 / c1;
    }
  }
  double delta0 = std::clamp(origin - dc0, 1e-3 * travel, 0.9 * travel);
  // F_y: the force at which the offset reaches 63 % of δ0.
  double Fy0 = 0.05 * Fmax;
  {
    const double E_star = effective_modulus(E0, geometry.nu);
    for (const Sample& s : samples) {
      const double offset = s.y - dc0 - laws::hertz_overlap_at_force(s.x, E_star, result.R_star_m);
      if (offset >= 0.63 * delta0) { Fy0 = std::max(s.x, 1e-4 * Fmax); break; }
    }
  }
  // Bounds: six decades of modulus about the log's scale either way; the offset within the
  // travel; the contact point within half the travel before the reading and a few σ after
  // the first window row; F_y from 1e-5 of the peak force (a sharp step) to the peak.
  const double Fy_lower = 1e-5 * Fmax;
  std::vector<FitParameterSpec> specs = {
      {"E_Pa", "Pa", std::clamp(E0, 1e-3 * E_scale, 1e3 * E_scale), 1e-6 * E_scale, 1e6 * E_scale, E_scale, false},
      {"plastic_offset_m", "m", delta0, 0.0, travel, travel, false},
      {"contact_disp_m", "m", dc0, dc0 - std::max(0.5 * travel, 200.0 * noise.disp_sigma_m),
       samples.front().y + 5 * noise.disp_sigma_m, travel, false},
      {"soft_start_force_N", "N", std::clamp(Fy0, 1e-4 * Fmax, Fmax), Fy_lower, Fmax, Fmax, false},
  };
  HertzPlasticOffsetModel model;
  model.poisson = geometry.nu;
  model.R_star_m = result.R_star_m;

  // Two passes: weights from the initial values, then from the first solution.
  // One problem for every pass: only the weights and the starting values change.
  FitSummary summary;
  FitProblem<HertzPlasticOffsetModel> problem(model, specs, samples);
  for (int pass = 0; pass < 2; ++pass) {
    double p[4];
    for (int i = 0; i < 4; ++i) p[i] = specs[i].initial;
    set_weights(samples, model, p, noise);
    for (std::size_t k = 0; k < samples.size(); ++k) problem.set_sigma(k, samples[k].sigma);
    problem.set_specs(specs);
    summary = problem.solve(lean_pass_options(settings.options, pass == 1));
    for (int i = 0; i < 4; ++i) specs[i].initial = summary.parameters[i].value;
  }
  // No plastic offset in these data: δ0 sits at 0 and F_y means nothing; or the layer gives
  // way at the smallest force allowed, so δ0 only moves the contact point. Hold both.
  const bool no_offset = summary.parameters[1].at_bound && summary.parameters[1].value <= 1e-6 * travel;
  const bool no_soft_start = summary.parameters[3].at_bound && summary.parameters[3].value <= specs[3].lower * (1 + 1e-6);
  if (no_offset || no_soft_start) {
    specs[1].initial = 0, specs[1].fixed = true;
    specs[3].fixed = true;
    problem.set_specs(specs);
    summary = problem.solve(lean_pass_options(settings.options, true));
    summary.notes.push_back("no plastic offset detected: plastic_offset_m held at 0, pure Hertz from the contact point");
  }
  summary.law = "hertz_plastic_offset";
  summary.window = window;
  summary.goodness.residual_unit = "m";
  summary.goodness.noise_sigma = noise.disp_sigma_m;
  summary.goodness.noise_source =
      noise.source + ": sigma_disp = " + fmt(noise.disp_sigma_m) + " m, sigma_F = " + fmt(noise.force_sigma_N) +
      " N (both floored at resolution/sqrt(12)); residuals in displacement weighted by "
      "sigma_i^2 = sigma_disp^2 + (d delta/dF)^2 sigma_F^2; reduced chi2 = sum(r_i/sigma_i)^2/(N-p)";
  note_structured_residual(summary);
  result.summary = summary;
  result.samples = samples;
  result.E_star_Pa = effective_modulus(summary.parameters[0].value, geometry.nu);

  // Tangent stiffness: data (smoothed dF/dδ) against the law (1/(dδ/dF)) and 2E*a.
  {
    std::vector<double> d, f;
    for (const Sample& s : samples) d.push_back(s.y), f.push_back(s.x);
    const std::size_t hw = std::max<std::size_t>(5, samples.size() / 40);
    auto& k = result.stiffness;
    k.disp_m = d;
    k.data_N_per_m = smoothed_derivative(d, f, hw);
    const double d0 = summary.parameters[1].value, Fy = summary.parameters[3].value;
    k.law_N_per_m.reserve(samples.size());
    k.hertz_2Ea_N_per_m.reserve(samples.size());
    for (const Sample& s : samples) {
      // The Hertz overlap once per sample for both curves. Every window force is above
      // F_lo > 0, where the compliance is δ0/F_y e^{−F/F_y} + (2/3) h(F)/F on this same h(F)
      // (hertz_plastic_offset_compliance's expression, without its absolute floor at 1e-12 N,
      // which a log in µN would reach).
      const double dh = laws::hertz_overlap_at_force(s.x, result.E_star_Pa, result.R_star_m);
      const double compliance = d0 / Fy * std::exp(-s.x / Fy) + 2.0 / 3.0 * dh / s.x;
      k.law_N_per_m.push_back(1.0 / compliance);
      k.hertz_2Ea_N_per_m.push_back(laws::hertz_tangent_stiffness(dh, result.E_star_Pa, result.R_star_m));
    }
  }
  judge_loading(result, log, phases, wbegin, peak);
  return result;
}

}  // namespace graincal::fit
