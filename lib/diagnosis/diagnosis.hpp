#pragma once
// The diagnosis search: from a base law's fit of the whole log to the apparatus effects
// its residual calls for.
//   1. fit the base law (Ceres, lib/fit/fit_problem.hpp) and test its residual
//      (lib/diagnosis/residual_tests.hpp);
//   2. for every registered effect of the log's kind (lib/effects/registry.hpp) not yet in
//      the stack, fit stack+effect and judge it:
//        - applicable (the data can identify it: holds for creep, approach for force_offset…)
//        - converged; its own parameters not on a fit bound (a bound is not a finding)
//        - identifiable: |correlation| of its parameters with every existing one < 0.999
//        - plausible: |value| within the magnitude a real bench could have (effect header)
//        - ΔBIC = BIC(stack) − BIC(stack+effect) > 10 (Kass & Raftery 1995: "very strong")
//      Screening (speed, screen_stride = k > 1): each candidate is first fitted on every
//      k-th row, warm-started from the current stack, against the stack refitted on the
//      same rows; its full-data ΔBIC is predicted as N ln(χ²_stack/χ²_cand) − p ln N. Only
//      candidates predicted above screen_fraction × the threshold are fitted on every row
//      and judged as above, most promising first; once one is admissible, those whose
//      (converged) screen predicts less than half its ΔBIC minus 5 are not refitted. The
//      trials say "screened ..." with the predicted ΔBIC for those not refitted.
//   3. accept the admissible one with the largest ΔBIC; repeat from 2 until none is.
//      The search does not stop at a white residual: an effect absorbed by correlated
//      parameters can leave the residual white and the parameters biased; ΔBIC > 10
//      still asks for the effect to pay for itself.
//   4. verdict on the final residual: white, or "unexplained structure", located in force
//      level and time (the bin with the largest mean residual) and sized, plus a spectral
//      peak. With structure left, the candidates tried on the final stack that failed only
//      for an implausible size are tested, largest delta BIC first: the first whose
//      residual is white is reported as an implausible explanation (its size, the
//      plausible range and its source, both parameter sets), not as a finding.
//   5. tangential logs: the grain's initial tangential stiffness kt0_N_per_m =
//      3 mu N/(2 delta_slip) at the log's mean normal force, derived in parameters_before
//      and parameters_after as lib/fit/tangential_fit.cpp derives it.
//      When structure remains, effects whose step removed less than 50 % of the excess χ²
//      (χ² − dof) left before it, and less than 50 % of −log p of the verdict before it, are rolled back, with every later one (kept = false): an effect bending itself round
//      a disturbance no effect models is not a finding.
// The points the residual tests see (quantised readings, holds and tares, the force
// level a trend is binned on): lib/diagnosis/residual_points.hpp.
#include <optional>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/diagnosis/residual_tests.hpp"
#include "lib/diagnosis/stack_fit.hpp"
#include "lib/effects/effect_parameter.hpp"
#include "lib/fit/fit_problem.hpp"
#include "lib/fit/fit_summary.hpp"

namespace graincal::diagnosis {

struct DiagnosisSettings {
  std::string base_law;  // "" = by test kind (hertz_plastic_offset / mindlin_deresiewicz)
  double delta_bic_threshold = 10.0;
  double max_correlation = 0.999;  // |rho| of an effect's parameter with an existing one
  double min_share_of_excess = 0.5;  // of the excess chi2 left before the step (structure left at the end)
  int max_effects = 4;
  // Candidates are screened on every screen_stride-th row (1: no screening); only those
  // whose predicted full-data delta BIC exceeds screen_fraction x the threshold are
  // fitted on every row and judged (see the note in diagnosis.cpp).
  std::size_t screen_stride = 4;
  double screen_fraction = 0.5;
  std::vector<std::string> candidates;  // empty: every registered effect of the log's kind
  ResidualTestSettings tests;
  StackFitOptions fit;  // the solver of every stack fit (lib/diagnosis/stack_fit.hpp)
};

struct CandidateTrial {
  std::string effect;
  bool admissible = false;
  bool implausible_only = false;  // admissible but for a size outside the plausible range
  std::string rejected_because;  // empty when admissible
  double bic = 0, delta_bic = 0;
  double max_correlation = 0;
  std::vector<fit::FittedParameter> own_parameters;
};

struct DiagnosisStep {
  std::string effect_added;  // "" for the base fit
  fit::FitSummary fit;       // the whole stack after this step
  ResidualVerdict verdict;
  double delta_bic = 0;      // against the previous step
  double rmse_N = 0;
  std::vector<CandidateTrial> trials;  // the candidates tried after this step
  bool kept = true;   // false: rolled back (see note)
  std::string note;
};

struct ErrorMeasure {
  double rmse_N = 0;           // RMS force error over the rows used (displacement residuals × tangent stiffness)
  double rmse_pct_of_max = 0;  // of the largest force of the log
};

// The best effect that removes the structure left at the end although its size is outside
// what a real bench could have (not a finding: it stays out of effects_found and
// parameters_after), with both parameter sets, so that the user can check the apparatus.
struct ImplausibleExplanation {
  std::string effect;
  std::vector<fit::FittedParameter> own_parameters;
  std::vector<effects::EffectParameter> plausible;  // the effect's ranges and where they come from
  fit::FitSummary with_effect;  // the whole stack with it; DiagnosisResult::after is without
  double delta_bic = 0;
  ResidualVerdict verdict;      // white
  std::string message;          // "tangential_compliance of 1.4e-06 m/N explains it - larger than ..."
};

struct DiagnosisResult {
  std::string test;  // normal | tangential
  std::string base_law;
  std::vector<std::string> base_includes;
  bool usable = false;
  std::string message;
  std::vector<DiagnosisStep> steps;
  std::vector<std::string> effects_found;
  bool unexplained_structure = false;  // no plausible registered effect leaves a white residual
  std::string unexplained_where;
  std::optional<ImplausibleExplanation> implausible_explanation;  // only with unexplained_structure
  // One word for the log: "white" (nothing found, white), "explained" (effects found,
  // white), "implausible_explanation" (white only with an implausible effect), "unexplained".
  std::string verdict;
  std::string verdict_text;  // "explained by force_offset", "unexplained structure", ...
  ErrorMeasure error_before, error_after;
  fit::FitSummary before, after;
  std::string white_rule;
  // per data row, for plots: time, the force, residual in force units before / after
  std::vector<double> time_s, force_N, residual_before_N, residual_after_N;
  std::string residual_unit;  // of the fit residuals (m for normal, N for tangential)
};

// Never throws for data it cannot diagnose (usable = false, message says why); throws
// std::invalid_argument for missing geometry, an unknown base law or effect.
DiagnosisResult diagnose(const ApparatusLog& log, const DiagnosisSettings& settings = {});

}  // namespace graincal::diagnosis
