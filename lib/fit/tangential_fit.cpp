#include "lib/fit/tangential_fit.hpp"

#include <gsl/gsl_fit.h>
#include <gsl/gsl_statistics_double.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

#include "lib/fit/log_access.hpp"
#include "lib/fit/noise_floor.hpp"

namespace graincal::fit {

namespace {

// As an ostream with precision 4 writes it (printf "%.4g"), without building a stream.
std::string fmt(double v) {
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, v, std::chars_format::general, 4);
  return std::string(text, written.ptr);
}

void append(std::string& message, const std::string& more) {
  message += (message.empty() ? "" : "; ") + more;
}

// The displacement span of a leg's rows: the scale of its δ_slip and origin shifts.
double leg_travel(const ShearLeg& leg) {
  double lo = 0, hi = 0;
  for (std::size_t i = 0; i < leg.samples.size(); ++i) {
    const double x = leg.samples[i].x;
    lo = i ? std::min(lo, x) : x, hi = i ? std::max(hi, x) : x;
  }
  return hi - lo;
}

// μ from the force over the last fifth of the leg, δ_slip from the initial slope.
std::pair<double, double> initial_guess(const ShearLeg& leg) {
  const auto& s = leg.samples;
  const double travel = leg_travel(leg);
  const std::size_t n = s.size();
  double plateau = 0;
  std::size_t m = 0;
  for (std::size_t i = n - std::max<std::size_t>(1, n / 5); i < n; ++i) plateau += std::abs(s[i].y), ++m;
  plateau /= double(m);
  // Masing legs swing from −μN to +μN: half their force span is μN.
  double mu = leg.virgin ? plateau / leg.normal_force_N
                         : 0.5 * std::abs(s.back().y - leg.origin_force_N) / leg.normal_force_N;
  mu = std::clamp(mu, 2e-3, 2.9);
  // initial slope: rows whose force change is below 40 % of the swing
  std::vector<double> x, y;
  const double swing = leg.virgin ? mu * leg.normal_force_N : 2 * mu * leg.normal_force_N;
  for (const Sample& p : s)
    if (std::abs(p.y - leg.origin_force_N) < 0.4 * swing) x.push_back(p.x), y.push_back(p.y);
  double delta_slip = 0.1 * travel;
  if (x.size() >= 3) {
    double c0, c1, cov00, cov01, cov11, sumsq;
    gsl_fit_linear(x.data(), 1, y.data(), 1, x.size(), &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
    const double k = std::abs(c1) * (leg.virgin ? 1.0 : 0.5);  // Masing branch is twice as long
    if (k > 0) delta_slip = 3 * mu * leg.normal_force_N / (2 * k);
  }
  return {mu, std::clamp(delta_slip, 1e-4 * travel, 10.0 * travel)};
}

void set_weights(std::vector<Sample>& samples, const MindlinOriginsModel& model, const double* p,
                 double force_sigma, double disp_sigma) {
  for (Sample& s : samples) {
    if (s.group >= MindlinOriginsModel::kRestGroup) {  // a row at rest: the force reading alone
      s.sigma = force_sigma;
      continue;
    }
    Sample a = s, b = s;
    const double h = 1e-3 * p[1];  // δ_slip > 0 (bounded by the fit)
    a.x -= h, b.x += h;
    const double slope = (model(p, b) - model(p, a)) / (2 * h);
    s.sigma = std::sqrt(force_sigma * force_sigma + slope * slope * disp_sigma * disp_sigma);
  }
}

// Fits μ, δ_slip over the given legs (shared), adds kt0 at normal force N.
// `fitted_legs` (if given) receives the legs with their fitted origins.
FitSummary fit_legs(const std::vector<ShearLeg>& legs, double N, double N_stderr, const TangentialFitSettings& settings,
                    double force_resolution, double force_sigma, double disp_sigma,
                    std::vector<ShearLeg>* fitted_legs = nullptr) {
  constexpr int kP = MindlinOriginsModel::kParameters;
  MindlinOriginsModel model;
  model.legs = legs;
  // The model reads only each leg's origin, N and virgin flag; not a second copy of its rows
  // (FitProblem copies the model on every pass).
  for (ShearLeg& leg : model.legs) leg.samples = {}, leg.rest_samples = {};
  std::vector<Sample> samples;
  double mu0 = 0, ds0 = 0;
  for (std::size_t k = 0; k < legs.size(); ++k) {
    for (Sample s : legs[k].samples) s.group = int(k), samples.push_back(s);
    const auto [m, d] = initial_guess(legs[k]);
    mu0 += m / double(legs.size());
    ds0 += d * std::pow(N / legs[k].normal_force_N, 2.0 / 3.0) / double(legs.size());
  }
  // The rest rows after every leg's rows (the residuals of a leg's rows keep their places).
  // A Masing leg's reversal rows only when the previous leg is not in this fit (else they
  // are its rows already).
  for (std::size_t k = 0; k < legs.size(); ++k) {
    bool previous_in_fit = false;
    for (const ShearLeg& other : legs) previous_in_fit = previous_in_fit || other.index + 1 == legs[k].index;
    if (!legs[k].virgin && previous_in_fit) continue;
    for (Sample s : legs[k].rest_samples) s.group = MindlinOriginsModel::kRestGroup + int(k), samples.push_back(s);
  }
  // The legs' scales: their longest travel (δ_slip and the origin shifts are read against
  // it) and their force span (a floor for σ where the readings are exact).
  double travel = 0, force_span = 0;
  for (const ShearLeg& leg : legs) {
    travel = std::max(travel, leg_travel(leg));
    for (const Sample& s : leg.samples) force_span = std::max(force_span, std::abs(s.y - leg.origin_force_N));
  }
  const double shift_room = std::max(0.015 * travel, 30.0 * disp_sigma);
  const double shift_scale = 5e-4 * travel;
  const auto& desc = laws::mindlin_deresiewicz_parameters();
  // μ is dimensionless: its range is the law's; δ_slip from 1e-5 to 100 times the travel.
  std::vector<FitParameterSpec> specs = {
      {"mu", "1", mu0, desc[0].lower, desc[0].upper, 0.1, false},
      {"delta_slip_m", "m", ds0, 1e-5 * travel, 100.0 * travel, 0.05 * travel, false},
      {"origin_shift_m", "m", 0.0, -shift_room, shift_room, shift_scale, false},
  };
  bool any_virgin = false;
  for (const auto& leg : legs) any_virgin = any_virgin || leg.virgin;
  specs[2].fixed = !any_virgin;
  // Per leg slot: the origin force and the reversal displacement, started at the readings,
  // bounded by the log's own scales: the force noise σ_F and the leg's force and
  // displacement spans (a reading is off by a few σ, or by a step of the leg at most).
  model.slot.assign(legs.size(), -1);
  for (int k = 0; k < kMaxOriginLegs; ++k) {
    const std::string tag = "leg" + std::to_string(k);
    specs.push_back({tag + "_origin_force_N", "N", 0.0, -1.0, 1.0, 1.0, true});
    specs.push_back({tag + "_reversal_shift_m", "m", 0.0, -travel, travel, shift_scale, true});
    if (std::size_t(k) >= legs.size()) continue;
    const ShearLeg& leg = legs[std::size_t(k)];
    model.slot[std::size_t(k)] = k;
    specs[specs.size() - 2].name = "leg" + std::to_string(leg.index) + "_origin_force_N";
    specs.back().name = "leg" + std::to_string(leg.index) + "_reversal_shift_m";
    auto& f = specs[specs.size() - 2];
    auto& d = specs.back();
    f.initial = leg.origin_force_N;
    f.lower = f.upper = f.initial;
    if (!leg.origin_fitted) continue;
    double f_lo = 1e300, f_hi = -1e300, d_lo = 1e300, d_hi = -1e300;
    for (const Sample& s : leg.samples)
      f_lo = std::min(f_lo, s.y), f_hi = std::max(f_hi, s.y), d_lo = std::min(d_lo, s.x), d_hi = std::max(d_hi, s.x);
    const double f_room = std::max(20.0 * force_sigma, 0.02 * (f_hi - f_lo));
    const double d_room = std::max(20.0 * disp_sigma, 0.02 * (d_hi - d_lo));
    f.fixed = false;
    f.lower = f.initial - f_room, f.upper = f.initial + f_room;
    f.scale = std::max(force_sigma, 1e-9 * force_span);
    if (!leg.virgin) {
      d.fixed = false;
      d.lower = -d_room, d.upper = d_room;
      d.scale = std::max(disp_sigma, 1e-9 * travel);
    }
  }
  FitSummary summary;
  Eigen::MatrixXd cov;
  std::vector<int> free_index;
  auto current = [&] {
    std::array<double, kP> p{};
    for (int i = 0; i < kP; ++i) p[i] = specs[i].initial;
    return p;
  };
  // Pass 1 weights from the noise estimate. Pass 2 and 3: the rise (before full slip), the
  // plateau and the rows at rest get their own σ, the RMS of their pass-1 residuals: a
  // quantised load cell reading a constant plateau force returns the same step row after
  // row, so the plateau scatter says nothing about the noise on the rise, where δ_slip is
  // decided.
  // One problem for every pass: only the weights and the starting values change.
  FitProblem<MindlinOriginsModel> problem(model, specs, samples);
  for (int pass = 0; pass < 3; ++pass) {
    if (pass == 0) {
      set_weights(samples, model, current().data(), force_sigma, disp_sigma);
    } else {
      const double ds = specs[1].initial;
      double ss[3] = {0, 0, 0};
      std::size_t n[3] = {0, 0, 0};
      std::vector<int> region(samples.size());
      for (std::size_t i = 0; i < samples.size(); ++i) {
        if (samples[i].group >= MindlinOriginsModel::kRestGroup) {
          region[i] = 2;
        } else {
          const ShearLeg& leg = legs[static_cast<std::size_t>(samples[i].group)];
          const double reach = leg.virgin ? ds : 2 * ds;
          region[i] = std::abs(samples[i].x - leg.origin_disp_m) > reach ? 1 : 0;
        }
        ss[region[i]] += summary.residuals[i] * summary.residuals[i];
        ++n[region[i]];
      }
      const double floor = std::max(0.1 * force_resolution / std::sqrt(12.0), 1e-9 * force_span);
      double sigma[3];
      for (int r = 0; r < 3; ++r) sigma[r] = n[r] > 5 ? std::max(std::sqrt(ss[r] / double(n[r])), floor) : force_sigma;
      for (std::size_t i = 0; i < samples.size(); ++i) samples[i].sigma = sigma[region[i]];
    }
    for (std::size_t k = 0; k < samples.size(); ++k) problem.set_sigma(k, samples[k].sigma);
    problem.set_specs(specs);
    summary = problem.solve(lean_pass_options(settings.options, pass == 2), &cov, &free_index);
    for (int k = 0; k < kP; ++k) specs[k].initial = summary.parameters[k].value;
  }
  // Goodness against the a-priori noise (not the re-estimated region σ's, which make χ² ≈ N−p
  // by construction): reduced χ² = Σ (r_i/σ_i)² / (N − p), σ_i² = σ_T² + (dT/dδ)² σ_δ².
  {
    set_weights(samples, model, current().data(), force_sigma, disp_sigma);
    double chi2 = 0;
    for (std::size_t i = 0; i < samples.size(); ++i) chi2 += std::pow(summary.residuals[i] / samples[i].sigma, 2);
    auto& g = summary.goodness;
    const double n = double(g.n_points);
    g.rss_weighted = chi2;
    g.reduced_chi2 = chi2 / (n - double(g.n_parameters));
    g.aic = n * std::log(chi2 / n) + 2.0 * double(g.n_parameters);
    g.bic = n * std::log(chi2 / n) + double(g.n_parameters) * std::log(n);
  }
  if (fitted_legs) {
    *fitted_legs = legs;
    for (std::size_t k = 0; k < legs.size() && k < std::size_t(kMaxOriginLegs); ++k) {
      ShearLeg& leg = (*fitted_legs)[k];
      leg.origin_force_N = specs[3 + 2 * k].initial;
      leg.origin_disp_m += specs[4 + 2 * k].initial;
    }
  }
  // Slots held at their readings are no parameters of this fit: not reported. The free ones
  // (origin forces, reversal shifts) stay, with their intervals.
  {
    std::vector<FittedParameter> kept;
    for (int i = 0; i < kP; ++i)
      if (i < 3 || !specs[i].fixed) kept.push_back(summary.parameters[i]);
    summary.parameters = std::move(kept);
  }
  summary.law = "mindlin_deresiewicz";
  const double mu = summary.parameters[0].value, ds = summary.parameters[1].value;
  const double kt0 = laws::mindlin_initial_stiffness(mu, N, ds);
  Eigen::VectorXd grad = Eigen::VectorXd::Zero(cov.rows());
  grad(0) = kt0 / mu;  // free parameters start with mu, delta_slip_m
  grad(1) = -kt0 / ds;
  const double dof = double(summary.goodness.n_points) - double(summary.goodness.n_parameters);
  add_derived_parameter(summary, "kt0_N_per_m", "N/m", kt0, grad, cov, dof);
  add_proportional_input_error(summary.parameters.back(), N_stderr / N, dof);
  summary.goodness.residual_unit = "N";
  summary.goodness.noise_sigma = force_sigma;
  summary.goodness.noise_source =
      "sigma_T = " + fmt(force_sigma) + " N, scatter of the servo-held normal force over the shear legs (same load "
      "cell type), sigma_disp = " + fmt(disp_sigma) + " m, scatter of tangential displacement about a line in time; "
      "both floored at resolution/sqrt(12); reduced chi2 = sum(r_i/sigma_i)^2/(N-p) with sigma_i^2 = sigma_T^2 + "
      "(dT/d delta)^2 sigma_disp^2; the fit itself (and s^2) weights the rise and the plateau by their own residual RMS";
  note_structured_residual(summary);
  return summary;
}

// Rows beyond the slip displacement: the plateau that fixes μ.
std::size_t plateau_points(const ShearLeg& leg, double delta_slip) {
  std::size_t n = 0;
  const double reach = leg.virgin ? delta_slip : 2 * delta_slip;
  for (const Sample& s : leg.samples) n += std::abs(s.x - leg.origin_disp_m) > reach ? 1 : 0;
  return n;
}

}  // namespace

MindlinLegBatch::MindlinLegBatch(const MindlinLegModel& model, const std::vector<Sample>& samples) {
  disp_m_.reserve(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const Sample& s = samples[k];
    if (runs_.empty() || s.group != samples[k - 1].group) {
      const ShearLeg& leg = model.legs[static_cast<std::size_t>(s.group)];
      runs_.push_back({k, k, leg.origin_disp_m, leg.origin_force_N, leg.normal_force_N, leg.virgin});
    }
    disp_m_.push_back(s.x);
    runs_.back().end = k + 1;
  }
}

namespace {

// One leg's rows [begin, end): T = T_origin + gain · f(u), f the virgin curve (Mindlin–
// Deresiewicz) of u, capped by Coulomb; the leg's constants are hoisted, `virgin` is a
// template parameter so the loop has no per-row test of it. The arithmetic per row is the
// reference's (laws::mindlin_leg_force), written out with its derivatives.
template <bool kVirgin>
void evaluate_leg(const double* disp_m, std::size_t begin, std::size_t end, double origin_disp_m,
                  double origin_force_N, double normal_force_N, double mu, double delta_slip, double shift,
                  double* value, double* dvalue_dp) {
  const double inv_slip = 1.0 / delta_slip;
  const double muN = mu * normal_force_N;
  const double origin = kVirgin ? origin_disp_m + shift : origin_disp_m;
  constexpr double gain = kVirgin ? 1.0 : -2.0;
  for (std::size_t k = begin; k < end; ++k) {
    // u: the virgin curve's argument.
    const double u = kVirgin ? disp_m[k] - origin : 0.5 * (origin - disp_m[k]);
    const auto [f, df_dmu, df_dslip, df_du] = laws::mindlin_virgin_with_derivatives(u, mu, normal_force_N, inv_slip);
    double T = origin_force_N + gain * f;
    double dT[3] = {gain * df_dmu, gain * df_dslip, kVirgin ? -df_du : 0.0};
    if (T > muN || T < -muN) {  // Coulomb
      const double side = T > muN ? 1.0 : -1.0;
      T = side * muN;
      dT[0] = side * normal_force_N, dT[1] = 0.0, dT[2] = 0.0;
    }
    value[k] = T;
    if (dvalue_dp) dvalue_dp[3 * k] = dT[0], dvalue_dp[3 * k + 1] = dT[1], dvalue_dp[3 * k + 2] = dT[2];
  }
}

}  // namespace

void MindlinLegBatch::evaluate(const double* p, double* value, double* dvalue_dp) const {
  const double mu = p[0], delta_slip = p[1], shift = p[2];
  for (const Run& run : runs_) {
    if (run.virgin)
      evaluate_leg<true>(disp_m_.data(), run.begin, run.end, run.origin_disp_m, run.origin_force_N,
                         run.normal_force_N, mu, delta_slip, shift, value, dvalue_dp);
    else
      evaluate_leg<false>(disp_m_.data(), run.begin, run.end, run.origin_disp_m, run.origin_force_N,
                          run.normal_force_N, mu, delta_slip, shift, value, dvalue_dp);
  }
}

MindlinOriginsBatch::MindlinOriginsBatch(const MindlinOriginsModel& model, const std::vector<Sample>& samples) {
  disp_m_.reserve(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const Sample& s = samples[k];
    if (runs_.empty() || s.group != samples[k - 1].group) {
      const bool rest = s.group >= MindlinOriginsModel::kRestGroup;
      const std::size_t g = static_cast<std::size_t>(rest ? s.group - MindlinOriginsModel::kRestGroup : s.group);
      const ShearLeg& leg = model.legs[g];
      runs_.push_back({k, k, leg.origin_disp_m, leg.origin_force_N, leg.normal_force_N, leg.virgin, rest, model.slot[g]});
    }
    disp_m_.push_back(s.x);
    runs_.back().end = k + 1;
  }
}

// The reference's arithmetic (MindlinOriginsModel::operator()) with its derivatives.
void MindlinOriginsBatch::evaluate(const double* p, double* value, double* dvalue_dp) const {
  constexpr int kP = MindlinOriginsModel::kParameters;
  const double mu = p[0], delta_slip = p[1], shift = p[2];
  const double inv_slip = 1.0 / delta_slip;
  for (const Run& run : runs_) {
    const int fi = run.slot >= 0 ? 3 + 2 * run.slot : -1, di = run.slot >= 0 ? 4 + 2 * run.slot : -1;
    const double T0 = fi >= 0 ? p[fi] : run.origin_force_N;
    const double N = run.normal_force_N, muN = mu * N;
    const double origin = run.virgin ? run.origin_disp_m + shift : run.origin_disp_m + (di >= 0 ? p[di] : 0.0);
    for (std::size_t k = run.begin; k < run.end; ++k) {
      double* d = dvalue_dp ? dvalue_dp + std::size_t(kP) * k : nullptr;
      if (d) std::fill(d, d + kP, 0.0);
      if (run.rest) {
        value[k] = T0;
        if (d && fi >= 0) d[fi] = 1.0;
        continue;
      }
      const double u = run.virgin ? disp_m_[k] - origin : 0.5 * (origin - disp_m_[k]);
      const auto [f, df_dmu, df_dslip, df_du] = laws::mindlin_virgin_with_derivatives(u, mu, N, inv_slip);
      if (run.virgin) {  // T = T_o + f(δ − origin): no clamp beyond f's own
        value[k] = T0 + f;
        if (d) {
          d[0] = df_dmu, d[1] = df_dslip, d[2] = -df_du;
          if (fi >= 0) d[fi] = 1.0;
        }
        continue;
      }
      double T = T0 - 2.0 * f;  // Masing, u = (δ_r − δ)/2
      if (T > muN || T < -muN) {  // Coulomb
        const double side = T > muN ? 1.0 : -1.0;
        value[k] = side * muN;
        if (d) d[0] = side * N;
        continue;
      }
      value[k] = T;
      if (d) {
        d[0] = -2.0 * df_dmu, d[1] = -2.0 * df_dslip;
        if (fi >= 0) d[fi] = 1.0;
        if (di >= 0) d[di] = -df_du;
      }
    }
  }
}

std::vector<ShearLeg> extract_shear_legs(const ApparatusLog& log, const TangentialFitSettings& settings,
                                         double* force_sigma_N, double* disp_sigma_m) {
  const LogScales scales = log_scales(log, settings.force_resolution_N, settings.disp_resolution_m);
  const double res_T = scales.tangential_force_resolution.step, res_d = scales.tangential_disp_resolution.step;
  const auto phases = phases_of(log, scales.force_resolution.step, scales.disp_resolution.step);
  const auto& D = log.tangential_disp_m;
  const auto& F = log.tangential_force_N;
  const auto& N = log.normal_force_N;
  std::vector<ShearLeg> legs;
  double pooled = 0, disp_var = 0;
  std::size_t pooled_n = 0, disp_legs = 0;
  for (const Phase& ph : phases) {
    if (ph.kind != PhaseKind::shear || ph.end <= ph.begin + 2) continue;
    ShearLeg leg;
    leg.index = legs.size();
    leg.begin = ph.begin;
    leg.end = ph.end;
    leg.direction = ph.direction != 0 ? ph.direction : 1;
    leg.virgin = legs.empty();
    if (leg.virgin) {
      // From rest. With idle rows before the leg (a hold), the origin is their mean.
      // Otherwise the force origin is the load cell's zero and the displacement origin is
      // where a straight line through the first rise (|T| < 15 % of the leg's peak)
      // meets it: the first sample is already past the origin and using it would shift
      // the whole curve by one resolution step.
      const std::size_t b = ph.begin;
      const std::size_t from = b >= 10 ? b - 10 : 0;
      if (b >= from + 3) {
        // Readings: starting values; the fit estimates the force at rest from these rows.
        leg.origin_disp_m = gsl_stats_mean(D.data() + from, 1, b - from);
        leg.origin_force_N = gsl_stats_mean(F.data() + from, 1, b - from);
        leg.origin_fitted = true;
        for (std::size_t i = from; i < b; ++i) {
          Sample s;
          s.x = D[i], s.y = F[i], s.t = log.time_s[i];
          leg.rest_samples.push_back(s);
        }
      } else {
        double peak = 0;
        for (std::size_t i = ph.begin; i < ph.end; ++i) peak = std::max(peak, std::abs(F[i]));
        std::vector<double> x, y;
        for (std::size_t i = ph.begin; i < ph.end && std::abs(F[i]) < 0.15 * peak; ++i)
          x.push_back(D[i]), y.push_back(F[i]);
        leg.origin_force_N = 0.0;
        leg.origin_disp_m = D[b];
        if (x.size() >= 3) {
          double c0, c1, cov00, cov01, cov11, sumsq;
          gsl_fit_linear(x.data(), 1, y.data(), 1, x.size(), &c0, &c1, &cov00, &cov01, &cov11, &sumsq);
          if (c1 != 0 && std::isfinite(c1)) leg.origin_disp_m = -c0 / c1;
        }
      }
    } else {
      // reversal point: the end of the previous leg
      const ShearLeg& prev = legs.back();
      const std::size_t e = prev.end;
      const std::size_t from = e >= prev.begin + 5 ? e - 5 : prev.begin;
      leg.origin_disp_m = D[e - 1];
      leg.origin_force_N = gsl_stats_mean(F.data() + from, 1, e - from);
      leg.origin_fitted = true;  // readings: starting values of the fitted reversal point
      // The rows the force reading came from: when the leg is fitted without the previous
      // one they observe T_r (the previous leg is then in full slip there, force = T_r);
      // without them a lone Masing leg cannot tell where on its curve it started.
      for (std::size_t i = from; i < e; ++i) {
        Sample s;
        s.x = D[i], s.y = F[i], s.t = log.time_s[i];
        leg.rest_samples.push_back(s);
      }
    }
    const std::size_t n = ph.end - ph.begin;
    leg.normal_force_N = gsl_stats_mean(N.data() + ph.begin, 1, n);
    const double sdN = gsl_stats_sd_m(N.data() + ph.begin, 1, n, leg.normal_force_N);
    pooled += sdN * sdN * double(n - 1);
    pooled_n += n - 1;
    leg.normal_force_stderr_N = std::max(sdN, res_T / std::sqrt(12.0)) / std::sqrt(double(n));
    const NoiseFloor nf = estimate_noise_floor(log.time_s, D, F, ph.begin, ph.end, res_T, res_d);
    disp_var += nf.disp_sigma_m * nf.disp_sigma_m, ++disp_legs;
    for (std::size_t i = ph.begin; i < ph.end; ++i) {
      Sample s;
      s.x = D[i];
      s.y = F[i];
      s.t = log.time_s[i];
      s.group = int(leg.index);
      leg.samples.push_back(s);
    }
    legs.push_back(std::move(leg));
  }
  const double q = 1.0 / std::sqrt(12.0);
  // Floors far below anything the log resolves for channels with neither lattice nor
  // scatter, so the weights stay finite.
  if (force_sigma_N)
    *force_sigma_N = std::max({pooled_n ? std::sqrt(pooled / double(pooled_n)) : 0.0, res_T * q,
                               1e-9 * scales.tangential_force_span_N});
  if (disp_sigma_m)
    *disp_sigma_m = std::max({disp_legs ? std::sqrt(disp_var / double(disp_legs)) : 0.0, res_d * q,
                              1e-9 * scales.tangential_disp_span_m});
  return legs;
}

TangentialFitResult fit_tangential_test(const ApparatusLog& log, const TangentialFitSettings& settings_in) {
  const TangentialFitSettings& settings = settings_in;
  TangentialFitResult result;
  result.combined.law = "mindlin_deresiewicz";
  result.scales = log_scales(log, settings.force_resolution_N, settings.disp_resolution_m);
  const double res_T = result.scales.tangential_force_resolution.step;
  std::vector<ShearLeg> legs = extract_shear_legs(log, settings, &result.force_sigma_N, &result.disp_sigma_m);
  if (legs.empty()) {
    result.message = "no shear legs in this log (the tangential arm never moves at a held normal force): nothing to "
                     "fit; check the tangential columns (--column tangential_disp=NAME:UNIT) or the test kind (--test)";
    result.combined.message = result.message;
    return result;
  }
  std::vector<ShearLeg> fitted;
  std::size_t last_fitted = 0;  // index in result.legs of the last leg kept
  double N_sum = 0, N_var = 0;
  for (const ShearLeg& leg : legs) {
    ShearLegFit lf;
    lf.leg = leg;
    lf.summary.law = "mindlin_deresiewicz";
    lf.summary.window.rows = {{leg.begin, leg.end}};
    lf.summary.window.n_points = leg.samples.size();
    lf.summary.window.rule = "shear leg " + std::to_string(leg.index) + " (direction " + std::to_string(leg.direction) +
                             "), rows " + std::to_string(leg.begin) + ".." + std::to_string(leg.end - 1) +
                             ", every row of the leg; origin " + (leg.virgin ? "at rest before the leg" : "at the reversal point");
    if (!(leg.normal_force_N > 0)) {
      lf.summary.message = "shear leg " + std::to_string(leg.index) + ": normal force " + fmt(leg.normal_force_N) +
                           " N is not compressive; no fit";
    } else if (leg.samples.size() < settings.min_points) {
      lf.summary.message = "shear leg " + std::to_string(leg.index) + ": too few points (" +
                           std::to_string(leg.samples.size()) + ", need " + std::to_string(settings.min_points) + ")";
    } else {
      const auto window = lf.summary.window;
      std::vector<ShearLeg> with_origin;
      lf.summary = fit_legs({leg}, leg.normal_force_N, leg.normal_force_stderr_N, settings, res_T,
                            result.force_sigma_N, result.disp_sigma_m, &with_origin);
      // The leg as fitted: its origin the fitted one (samples and the rest rows unchanged).
      lf.leg.origin_force_N = with_origin[0].origin_force_N;
      lf.leg.origin_disp_m = with_origin[0].origin_disp_m;
      lf.summary.window = window;
      const std::size_t plateau = plateau_points(leg, lf.summary.parameters[1].value);
      lf.reached_plateau = plateau >= settings.min_plateau_points;
      if (!lf.reached_plateau) {
        lf.summary.usable = false;
        lf.summary.point_estimate = false;  // μ and δ_slip mean nothing without a plateau
        append(lf.summary.message, "shear leg " + std::to_string(leg.index) +
                                       " never reached a plateau (" + std::to_string(plateau) +
                                       " rows beyond the slip displacement, need " +
                                       std::to_string(settings.min_plateau_points) + "): mu and delta_slip not identifiable");
      }
      if (lf.reached_plateau && lf.summary.converged) {
        fitted.push_back(leg);
        last_fitted = result.legs.size();
        N_sum += leg.normal_force_N;
        N_var += leg.normal_force_stderr_N * leg.normal_force_stderr_N;
      }
    }
    result.legs.push_back(std::move(lf));
  }
  if (fitted.empty()) {
    result.message = "no shear leg could be fitted (see the legs' messages)";
    result.combined.message = result.message;
    for (const auto& lf : result.legs) append(result.combined.message, lf.summary.message);
    return result;
  }
  // Re-index the legs kept so Sample.group matches the model's leg vector.
  for (std::size_t k = 0; k < fitted.size(); ++k)
    for (Sample& s : fitted[k].samples) s.group = int(k);
  const double N = N_sum / double(fitted.size());
  result.normal_force_N = N;
  // One leg kept: the combined fit is that leg's fit (same samples, weights, N and N error),
  // so it is reused rather than solved again.
  result.combined = fitted.size() == 1 ? result.legs[last_fitted].summary
                                       : fit_legs(fitted, N, std::sqrt(N_var) / double(fitted.size()), settings,
                                                  res_T, result.force_sigma_N, result.disp_sigma_m);
  auto& w = result.combined.window;
  w.rule = "every row of the " + std::to_string(fitted.size()) +
           " shear leg(s) that reached a plateau, one mu and delta_slip shared; legs start at rest (first) or at the "
           "reversal point (Masing); holds and rows outside shear legs excluded";
  w.rows.clear();
  w.n_points = 0;
  for (const auto& leg : fitted) w.rows.push_back({leg.begin, leg.end}), w.n_points += leg.samples.size();
  return result;
}

}  // namespace graincal::fit
