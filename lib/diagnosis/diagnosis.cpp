#include "lib/diagnosis/diagnosis.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "lib/diagnosis/log_rows.hpp"
#include "lib/diagnosis/residual_points.hpp"
#include "lib/diagnosis/stack_fit.hpp"
#include "lib/effects/effect_scales.hpp"
#include "lib/effects/registry.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::diagnosis {

namespace {

using effects::ErasedLayer;
using effects::kMaxParameters;
using effects::Layer;
using effects::Row;
using effects::RowKind;

std::string fmt(double v, int precision = 4) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

struct Stack {
  std::shared_ptr<const Layer> layer;
  std::vector<fit::FitParameterSpec> specs;
  std::vector<std::string> effects;
};

struct Evaluated {
  fit::FitSummary summary;
  std::vector<double> values;  // used parameters, physical
};

// A candidate that failed only for its size, as it was fitted on the stack of a step.
struct ImplausibleTrial {
  std::size_t step = 0, candidate = 0;
  std::string effect;
  Stack stack;
  Evaluated eval;
  std::vector<effects::EffectParameter> parameters;
};

Evaluated solve(const Stack& stack, const PreparedLog& prep, const StackFitOptions& options,
               const std::vector<fit::Sample>* samples = nullptr) {
  StackFit f = fit_stack(*stack.layer, stack.specs, *prep.data, samples ? *samples : prep.samples, options);
  return {std::move(f.summary), std::move(f.values)};
}

// Model prediction at row k with values p (double).
double predict(const Stack& stack, const PreparedLog& prep, const std::vector<double>& values, std::size_t k,
               double x_shift = 0) {
  double p[kMaxParameters] = {};
  for (std::size_t i = 0; i < values.size(); ++i) p[i] = values[i];
  const Row& r = prep.data->rows[k];
  const effects::Point<double> q{r.x + x_shift, r.carried + x_shift, 0.0, 0.0, &r, prep.data.get()};
  return stack.layer->eval(p, q);
}

// The central-difference step for a row's slope: a part in 1e3 of its reading, at least
// 1/200 of a load-cell step (1e-4 N on the bench) or a tenth of a displacement step on a
// shear row (1 nm), in the log's own units (lib/effects/effect_scales.hpp).
double slope_step(const Row& r, const effects::EffectScales& s) {
  if (r.kind == RowKind::shear) return 0.1 * s.disp_step_m;
  return std::max(5e-3 * s.force_step_N, 1e-3 * std::abs(r.x));
}

// Residuals in force units: displacement residuals × the model's tangent stiffness.
std::vector<double> force_residuals(const Stack& stack, const PreparedLog& prep, const Evaluated& e) {
  std::vector<double> out(prep.samples.size());
  const effects::EffectScales scales = effects::effect_scales(*prep.data);
  for (std::size_t k = 0; k < out.size(); ++k) {
    const double r = e.summary.residuals[k];
    const Row& row = prep.data->rows[k];
    if (row.kind != RowKind::contact) {
      out[k] = r;
      continue;
    }
    const double h = slope_step(row, scales);
    const double slope = (predict(stack, prep, e.values, k, h) - predict(stack, prep, e.values, k, -h)) / (2 * h);
    out[k] = slope > 0 ? r / slope : 0.0;
  }
  return out;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / double(v.size()));
}

// The residual tests on the points of lib/diagnosis/residual_points.hpp: quantised
// readings and errors in the regressor handled there, so that a hold or a tare is no
// structure.
ResidualVerdict verdict_of(const PreparedLog& prep, const Evaluated& e, const std::vector<double>& rF,
                           const ResidualTestSettings& settings) {
  const ResidualPoints pts = residual_points(prep, e.summary.residuals, rF);
  return test_residuals(pts.z, pts.r, pts.level, pts.time, settings);
}

std::string where_of(const ResidualVerdict& v, bool tangential) {
  std::ostringstream s;
  const char* xname = tangential ? "tangential displacement" : "force";
  const char* xunit = tangential ? " m" : " N";
  auto worst = [](const std::vector<BinMean>& bins) {
    const BinMean* w = nullptr;
    for (const auto& b : bins)
      if (!w || std::abs(b.mean_z) > std::abs(w->mean_z)) w = &b;
    return w;
  };
  bool any = false;
  for (const auto& t : v.tests) {
    if (t.p_value * double(v.tests.size()) > 0.01) continue;
    if (any) s << "; ";
    any = true;
    if (t.name == "trend_force") {
      if (const BinMean* b = worst(v.force_bins))
        s << "trend in " << xname << ": largest mean residual " << fmt(b->mean_r) << " N (" << fmt(b->mean_z, 3)
          << " sigma) for " << xname << " " << fmt(b->lo) << ".." << fmt(b->hi) << xunit;
    } else if (t.name == "trend_time") {
      if (const BinMean* b = worst(v.time_bins))
        s << "trend in time: largest mean residual " << fmt(b->mean_r) << " N (" << fmt(b->mean_z, 3) << " sigma) for t "
          << fmt(b->lo) << ".." << fmt(b->hi) << " s";
    } else if (t.name == "spectral") {
      s << "periodic component, period " << fmt(v.peak_period_s) << " s (" << t.detail << ")";
    } else {
      s << t.name << ": " << t.detail;
    }
    s << " [p = " << fmt(t.p_value, 3) << "]";
  }
  return s.str();
}

// The message of an implausible explanation: the first own parameter outside its range.
std::string implausible_message(const std::string& effect, const std::vector<fit::FittedParameter>& own,
                                const std::vector<effects::EffectParameter>& plausible) {
  for (std::size_t i = 0; i < own.size() && i < plausible.size(); ++i) {
    const auto& p = own[i];
    const auto& r = plausible[i];
    const double a = std::abs(p.value);
    if (a >= r.plausible_low && a <= r.plausible_high) continue;
    return effect + " of " + fmt(p.value) + " " + p.unit + " explains it - " +
           (a > r.plausible_high ? "larger than a real bench should have" : "smaller than a bench can resolve") +
           " (|" + p.name + "| " + fmt(r.plausible_low) + ".." + fmt(r.plausible_high) + " " + p.unit + ": " + r.why +
           "): check the apparatus";
  }
  return effect + " explains it at an implausible size: check the apparatus";
}

// With structure left at the end: the candidates tried on the final stack that failed only
// for their size, largest delta BIC first; the first whose residual is white.
template <class VerdictOf>
std::optional<ImplausibleExplanation> implausible_explanation(const DiagnosisResult& result,
                                                              const std::vector<ImplausibleTrial>& trials,
                                                              const VerdictOf& verdict_of_trial) {
  const std::size_t final_step = result.effects_found.size();
  std::vector<const ImplausibleTrial*> on_final;
  for (const auto& t : trials)
    if (t.step == final_step) on_final.push_back(&t);
  const auto delta_bic = [&](const ImplausibleTrial* t) { return result.steps[t->step].trials[t->candidate].delta_bic; };
  std::stable_sort(on_final.begin(), on_final.end(),
                   [&](const ImplausibleTrial* a, const ImplausibleTrial* b) { return delta_bic(a) > delta_bic(b); });
  for (const ImplausibleTrial* t : on_final) {
    ResidualVerdict v = verdict_of_trial(*t);
    if (!v.white) continue;
    ImplausibleExplanation x;
    x.effect = t->effect;
    x.own_parameters = result.steps[t->step].trials[t->candidate].own_parameters;
    x.plausible = t->parameters;
    x.with_effect = t->eval.summary;
    x.delta_bic = delta_bic(t);
    x.verdict = std::move(v);
    x.message = implausible_message(x.effect, x.own_parameters, x.plausible);
    return x;
  }
  return std::nullopt;
}

void set_verdict(DiagnosisResult& r) {
  std::string found;
  for (const auto& e : r.effects_found) found += (found.empty() ? "" : " + ") + e;
  if (r.implausible_explanation) {
    r.verdict = "implausible_explanation";
    r.verdict_text = "explained only by an implausible " + r.implausible_explanation->effect +
                     (found.empty() ? "" : " (after " + found + ")") + ": check the apparatus";
  } else if (r.unexplained_structure) {
    r.verdict = "unexplained";
    r.verdict_text = "unexplained structure" + (found.empty() ? "" : " (after " + found + ")");
  } else if (!found.empty()) {
    r.verdict = "explained";
    r.verdict_text = "explained by " + found;
  } else {
    r.verdict = "white";
    r.verdict_text = "white";
  }
}

// The grain's initial tangential stiffness k_t0 = 3 mu N / (2 delta_slip) at the log's mean
// normal force (laws::mindlin_initial_stiffness, the definition lib/fit/tangential_fit.cpp
// derives), with its delta-method interval (fit::add_derived_parameter) from the stack's
// covariance and the normal force's standard error folded in, as the fit does. mu and
// delta_slip are the base law's p[0], p[1]: the contact's own (a series compliance or sled
// friction above them is the apparatus'), at the first leg's start under slip hardening.
void add_initial_tangential_stiffness(fit::FitSummary& s, const effects::Data& data) {
  const auto* mu = s.find("mu");
  const auto* ds = s.find("delta_slip_m");
  if (!mu || !ds || data.legs.empty() || s.find("kt0_N_per_m")) return;
  double N = 0, N_var = 0;
  for (const auto& leg : data.legs) N += leg.normal_force_N, N_var += leg.normal_force_stderr_N * leg.normal_force_stderr_N;
  N /= double(data.legs.size());
  const double N_stderr = std::sqrt(N_var) / double(data.legs.size());
  const double kt0 = laws::mindlin_initial_stiffness(mu->value, N, ds->value);
  // covariance of the free parameters (correlation_names order) from correlation and errors
  const auto& names = s.correlation_names;
  const Eigen::Index p = Eigen::Index(names.size());
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(p, p, std::nan(""));
  Eigen::VectorXd grad = Eigen::VectorXd::Zero(p);
  if (s.correlation.rows() == p) {
    for (Eigen::Index a = 0; a < p; ++a) {
      const auto* pa = s.find(names[std::size_t(a)]);
      for (Eigen::Index b = 0; b < p; ++b) {
        const auto* pb = s.find(names[std::size_t(b)]);
        cov(a, b) = s.correlation(a, b) * pa->std_error * pb->std_error;
      }
      if (names[std::size_t(a)] == "mu") grad(a) = kt0 / mu->value;
      if (names[std::size_t(a)] == "delta_slip_m") grad(a) = -kt0 / ds->value;
    }
  }
  const double dof = double(s.goodness.n_points) - double(s.goodness.n_parameters);
  fit::add_derived_parameter(s, "kt0_N_per_m", "N/m", kt0, grad, cov, dof);
  fit::add_proportional_input_error(s.parameters.back(), N > 0 ? N_stderr / N : 0.0, dof);
}

}  // namespace

DiagnosisResult diagnose(const ApparatusLog& log, const DiagnosisSettings& settings) {
  DiagnosisResult result;
  const PreparedLog prep0 = prepare_log(log, settings.base_law);
  result.base_law = prep0.base_law;
  result.base_includes = prep0.base_includes;
  result.test = prep0.tangential ? "tangential" : "normal";
  result.residual_unit = prep0.tangential ? "N" : "m";
  const double k = 5.0;
  result.white_rule = "white = every one of the 5 residual tests (runs, ljung_box, trend_force, trend_time, spectral) "
                      "has p > " + fmt(settings.tests.alpha / k) + " (alpha " + fmt(settings.tests.alpha) +
                      " Bonferroni-corrected over 5 tests); p-value reported = min(1, 5 min p)";
  if (!prep0.message.empty()) {
    result.message = prep0.message;
    return result;
  }
  PreparedLog prep = prep0;
  Stack stack{prep.base_layer, prep.base_specs, {}};

  // Every stride-th sample: where candidates are screened (and the first, provisional
  // base fit that only sets the weights).
  const std::size_t stride = std::max<std::size_t>(1, settings.screen_stride);
  const auto subset = [&](const std::vector<fit::Sample>& all) {
    std::vector<fit::Sample> out;
    for (std::size_t i = 0; i < all.size(); i += stride) out.push_back(all[i]);
    return out;
  };
  StackFitOptions provisional = settings.fit;
  provisional.compute_covariance = false;
  // A screen only ranks: chi2 to a part in 1e-5 is plenty; a parameter crawling to its
  // bound (an absent compliance at 0) need not be followed for 50 iterations.
  provisional.max_iterations = std::min(provisional.max_iterations, 25);
  provisional.function_tolerance = std::max(provisional.function_tolerance, 1e-6);

  // Base fit, reweight with its slopes, refit: the weights are then held for every model.
  const std::vector<fit::Sample> first_weights = subset(prep.samples);
  Evaluated current = solve(stack, prep, provisional, &first_weights);
  for (std::size_t i = 0; i < stack.specs.size(); ++i) stack.specs[i].initial = current.values[i];
  const effects::EffectScales scales = effects::effect_scales(*prep.data);
  for (std::size_t j = 0; j < prep.samples.size(); ++j) {
    const Row& r = prep.data->rows[j];
    const double h = slope_step(r, scales);
    if (r.kind == RowKind::free) continue;
    const double slope = (predict(stack, prep, current.values, j, h) - predict(stack, prep, current.values, j, -h)) / (2 * h);
    const double sx = r.kind == RowKind::shear ? prep.data->disp_sigma_m : prep.data->force_sigma_N;
    const double sy = r.kind == RowKind::shear ? prep.data->force_sigma_N : prep.data->disp_sigma_m;
    prep.samples[j].sigma = std::sqrt(sy * sy + slope * slope * sx * sx);
  }
  current = solve(stack, prep, settings.fit);
  for (std::size_t i = 0; i < stack.specs.size(); ++i) stack.specs[i].initial = current.values[i];

  const auto residual_N = [&](const Stack& s, const Evaluated& e) { return force_residuals(s, prep, e); };
  std::vector<double> rF = residual_N(stack, current);
  DiagnosisStep base;
  base.fit = current.summary;
  base.verdict = verdict_of(prep, current, rF, settings.tests);
  base.rmse_N = rms(rF);
  result.steps.push_back(base);
  std::vector<std::vector<double>> kept_residuals = {rF};
  std::optional<fit::FitSummary> current_summary_override;
  std::optional<std::vector<double>> residual_override;
  result.before = current.summary;
  result.residual_before_N = rF;
  for (const Row& r : prep.data->rows) result.time_s.push_back(r.t), result.force_N.push_back(r.kind == RowKind::shear ? r.y : r.x);

  // Candidate effects.
  std::vector<const effects::EffectEntry*> pool;
  const auto kind = prep.tangential ? effects::EffectKind::tangential : effects::EffectKind::normal;
  if (!settings.candidates.empty()) {
    for (const auto& name : settings.candidates) pool.push_back(&effects::find_effect(name));
  } else {
    for (const auto& e : effects::effect_registry())
      if (e.kind == kind) pool.push_back(&e);
  }
  pool.erase(std::remove_if(pool.begin(), pool.end(),
                            [&](const effects::EffectEntry* e) {
                              return e->kind != kind || std::find(prep.base_includes.begin(), prep.base_includes.end(),
                                                                  e->name) != prep.base_includes.end();
                            }),
             pool.end());

  std::vector<ImplausibleTrial> implausible_trials;
  while (int(stack.effects.size()) < settings.max_effects && !pool.empty()) {
    struct Best {
      std::size_t index = 0;
      Stack stack;
      Evaluated eval;
      double delta_bic = -1e300;
      bool found = false;
    } best;
    std::vector<CandidateTrial> trials(pool.size());
    std::vector<effects::EffectInstance> instances(pool.size());
    std::vector<std::size_t> full;  // candidates that earn a fit on every row
    // Screening: each candidate fitted on every stride-th sample against the current stack
    // refitted on the same samples; its full-data delta BIC predicted as
    //   N ln(chi2_stack / chi2_candidate) - p_own ln N   (the log-likelihood gain scales with N).
    // Only those predicted above half the threshold are fitted on every row and judged.
    const std::vector<fit::Sample> screen = stride > 1 ? subset(prep.samples) : std::vector<fit::Sample>{};
    double chi2_screen_stack = 0;
    if (stride > 1) chi2_screen_stack = solve(stack, prep, provisional, &screen).summary.goodness.rss_weighted;
    const double N = double(prep.samples.size());
    std::vector<Stack> candidate_stacks(pool.size());
    std::vector<double> predicted_dbic(pool.size(), 0.0);
    std::vector<bool> screen_converged(pool.size(), false);
    const auto predicted_of = [&](std::size_t c) { return predicted_dbic[c]; };
    for (std::size_t c = 0; c < pool.size(); ++c) {
      CandidateTrial& trial = trials[c];
      trial.effect = pool[c]->name;
      instances[c] = pool[c]->factory(stack.layer, *prep.data);
      const effects::EffectInstance& inst = instances[c];
      if (!inst.not_applicable.empty()) {
        trial.rejected_because = "not applicable: " + inst.not_applicable;
        continue;
      }
      if (int(stack.specs.size() + inst.parameters.size()) > kMaxParameters) {
        trial.rejected_because = "stack would exceed " + std::to_string(kMaxParameters) + " parameters";
        continue;
      }
      Stack cand{inst.layer, stack.specs, stack.effects};
      for (const auto& ep : inst.parameters)
        cand.specs.push_back({ep.name, ep.unit, ep.initial, ep.lower, ep.upper, ep.scale, false});
      cand.effects.push_back(pool[c]->name);
      if (stride > 1) {
        const Evaluated sc = solve(cand, prep, provisional, &screen);  // warm: the current stack's values
        const double predicted = N * std::log(chi2_screen_stack / sc.summary.goodness.rss_weighted) -
                                 double(inst.parameters.size()) * std::log(N);
        predicted_dbic[c] = predicted;
        screen_converged[c] = sc.summary.converged;
        if (!(predicted > settings.screen_fraction * settings.delta_bic_threshold)) {
          trial.delta_bic = predicted;
          trial.bic = current.summary.goodness.bic - predicted;
          for (std::size_t i = stack.specs.size(); i < cand.specs.size(); ++i)
            trial.own_parameters.push_back(sc.summary.parameters[i]);
          trial.rejected_because = "screened on every " + std::to_string(stride) + "th row: predicted delta BIC " +
                                   fmt(predicted) + " <= " + fmt(settings.screen_fraction * settings.delta_bic_threshold);
          continue;
        }
        for (std::size_t i = 0; i < cand.specs.size(); ++i) cand.specs[i].initial = sc.values[i];  // warm start
      }
      candidate_stacks[c] = cand;
      trial.delta_bic = stride > 1 ? predicted_of(c) : 0.0;
      full.push_back(c);
    }
    // Most promising first; once an admissible one beats what the rest are predicted to
    // reach by a wide margin (2x + 10), the rest need no fit on every row. A screen that
    // did not converge predicts a lower bound only: always fitted on every row.
    std::stable_sort(full.begin(), full.end(), [&](std::size_t a, std::size_t b) { return trials[a].delta_bic > trials[b].delta_bic; });
    for (std::size_t c : full) {
      if (stride > 1 && screen_converged[c] && best.found &&
          best.delta_bic > 2 * trials[c].delta_bic + settings.delta_bic_threshold) {
        trials[c].rejected_because = "screened on every " + std::to_string(stride) + "th row: predicted delta BIC " +
                                     fmt(trials[c].delta_bic) + ", far below the best candidate's " + fmt(best.delta_bic);
        continue;
      }
      CandidateTrial& trial = trials[c];
      const effects::EffectInstance& inst = instances[c];
      Stack cand = candidate_stacks[c];
      Evaluated e = solve(cand, prep, settings.fit);
      if (!e.summary.converged || e.summary.correlation.size() == 0) {
        // Warm start failed (a degenerate corner of the previous fit): start the inner
        // parameters again from the data-driven values of the base.
        Stack fresh = cand;
        for (std::size_t i = 0; i < prep0.base_specs.size(); ++i) fresh.specs[i].initial = prep0.base_specs[i].initial;
        for (std::size_t i = stack.specs.size(); i < fresh.specs.size(); ++i)
          fresh.specs[i].initial = inst.parameters[i - stack.specs.size()].initial;
        Evaluated e2 = solve(fresh, prep, settings.fit);
        if (e2.summary.correlation.size() > 0 && (e.summary.correlation.size() == 0 || e2.summary.goodness.bic < e.summary.goodness.bic))
          e = e2, cand = fresh;
      }
      trial.bic = e.summary.goodness.bic;
      trial.delta_bic = current.summary.goodness.bic - e.summary.goodness.bic;
      const std::size_t own0 = stack.specs.size();
      std::string why, implausible;
      for (std::size_t i = own0; i < cand.specs.size(); ++i) {
        const auto& fp = e.summary.parameters[i];
        trial.own_parameters.push_back(fp);
        const auto& ep = inst.parameters[i - own0];
        if (fp.at_bound && why.empty()) why = fp.name + " on its fit bound (not a finding)";
        const double a = std::abs(fp.value);
        if (implausible.empty() && (a < ep.plausible_low || a > ep.plausible_high))
          implausible = fp.name + " = " + fmt(fp.value) + " " + fp.unit + " outside the plausible " +
                        fmt(ep.plausible_low) + ".." + fmt(ep.plausible_high) + " (" + ep.why + ")";
      }
      // Correlation of the new parameters with every other free one.
      const auto& names = e.summary.correlation_names;
      const auto& C = e.summary.correlation;
      double rho = 0;
      for (std::size_t a = 0; a < names.size(); ++a) {
        bool own = false;
        for (std::size_t i = own0; i < cand.specs.size(); ++i) own = own || names[a] == cand.specs[i].name;
        if (!own) continue;
        for (std::size_t b = 0; b < names.size(); ++b) {
          bool other_own = false;
          for (std::size_t i = own0; i < cand.specs.size(); ++i) other_own = other_own || names[b] == cand.specs[i].name;
          if (!other_own && std::isfinite(C(a, b))) rho = std::max(rho, std::abs(C(a, b)));
        }
      }
      trial.max_correlation = rho;
      if (!e.summary.converged && why.empty()) why = "fit did not converge: " + e.summary.message;
      if (C.size() == 0 && why.empty()) why = "covariance not available (not identifiable)";
      if (why.empty() && rho >= settings.max_correlation)
        why = "not identifiable: |correlation| " + fmt(rho) + " >= " + fmt(settings.max_correlation);
      if (why.empty() && !(trial.delta_bic > settings.delta_bic_threshold))
        why = "delta BIC " + fmt(trial.delta_bic) + " <= " + fmt(settings.delta_bic_threshold);
      // An effect that pays for itself at a size no bench could have is not a finding, but
      // is kept aside: it may be the only thing that explains the residual (see the end).
      trial.implausible_only = why.empty() && !implausible.empty();
      if (trial.implausible_only)
        implausible_trials.push_back({result.steps.size() - 1, c, pool[c]->name, cand, e, inst.parameters});
      trial.rejected_because = why.empty() ? implausible : why;
      trial.admissible = trial.rejected_because.empty();
      if (trial.admissible && trial.delta_bic > best.delta_bic) {
        best.found = true;
        best.index = c;
        best.stack = cand;
        best.eval = e;
        best.delta_bic = trial.delta_bic;
      }
    }
    result.steps.back().trials = trials;
    if (!best.found) break;
    stack = best.stack;
    for (std::size_t i = 0; i < stack.specs.size(); ++i) stack.specs[i].initial = best.eval.values[i];
    current = best.eval;
    rF = residual_N(stack, current);
    DiagnosisStep step;
    step.effect_added = pool[best.index]->name;
    step.fit = current.summary;
    step.verdict = verdict_of(prep, current, rF, settings.tests);
    step.delta_bic = best.delta_bic;
    step.rmse_N = rms(rF);
    result.steps.push_back(step);
    kept_residuals.push_back(rF);
    result.effects_found.push_back(step.effect_added);
    pool.erase(pool.begin() + std::ptrdiff_t(best.index));
  }

  // A structured residual at the end: keep only the effects that explained a real share
  // of the excess chi2 (chi2 - dof) left before it; smaller gains may be an effect bending itself
  // around a disturbance no effect models (a step, a ripple) and are not findings.
  if (!result.steps.back().verdict.white && result.steps.size() > 1) {
    std::size_t keep = 1;
    while (keep < result.steps.size()) {
      const auto& g0 = result.steps[keep - 1].fit.goodness;
      const double excess = g0.rss_weighted - (double(g0.n_points) - double(g0.n_parameters));
      const double gain = g0.rss_weighted - result.steps[keep].fit.goodness.rss_weighted;
      // chi2 - dof is the excess only where sigma is right; the residual tests are scale-free
      // (signs, autocorrelation, F ratios, periodogram shares) and can call a residual
      // structured at chi2 < dof (tangential logs: sigma_T carries the load cell's
      // quantisation, a right model gives chi2 ~ 0.4 dof). So a step is also kept when it
      // removed at least that share of the evidence against whiteness, -log p of the verdict
      // (p before it not underflowed).
      const double p0 = result.steps[keep - 1].verdict.p_value, p1 = result.steps[keep].verdict.p_value;
      const bool evidence_removed = p0 > 0 && p1 > 0 && std::log(p1) >= (1 - settings.min_share_of_excess) * std::log(p0);
      if (evidence_removed) {
        ++keep;
        continue;
      }
      if (!(excess > 0) || gain < settings.min_share_of_excess * excess) break;
      ++keep;
    }
    for (std::size_t s = keep; s < result.steps.size(); ++s) {
      result.steps[s].kept = false;
      result.steps[s].note = "structure remains and this effect removed less than " +
                             fmt(100 * settings.min_share_of_excess) + " % of the excess chi2 left before it: not a finding";
    }
    if (keep < result.steps.size()) {
      result.effects_found.resize(keep - 1);
      current_summary_override = result.steps[keep - 1].fit;
      residual_override = kept_residuals[keep - 1];
    }
  }
  result.after = current_summary_override ? *current_summary_override : current.summary;
  result.residual_after_N = residual_override ? *residual_override : rF;
  const double Fmax = std::max(prep.data->max_force_N, 1e-12);
  const DiagnosisStep& last = result.steps[result.effects_found.size()];
  result.error_before = {result.steps.front().rmse_N, 100.0 * result.steps.front().rmse_N / Fmax};
  result.error_after = {last.rmse_N, 100.0 * last.rmse_N / Fmax};
  const ResidualVerdict& final_v = last.verdict;
  result.unexplained_structure = !final_v.white;
  if (result.unexplained_structure) {
    result.unexplained_where = "no registered effect explains it: " + where_of(final_v, prep.tangential);
    result.implausible_explanation = implausible_explanation(result, implausible_trials, [&](const ImplausibleTrial& t) {
      return verdict_of(prep, t.eval, residual_N(t.stack, t.eval), settings.tests);
    });
  }
  set_verdict(result);
  if (prep.tangential) {
    add_initial_tangential_stiffness(result.before, *prep.data);
    add_initial_tangential_stiffness(result.after, *prep.data);
    if (result.implausible_explanation) add_initial_tangential_stiffness(result.implausible_explanation->with_effect, *prep.data);
  }
  result.usable = true;
  return result;
}

}  // namespace graincal::diagnosis
