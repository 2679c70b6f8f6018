#pragma once
// Fit of a tangential test to Mindlin–Deresiewicz (lib/laws/mindlin_deresiewicz.hpp).
// Per shear leg: μ and δ_slip (bounded), k_t0 = 3μN/(2δ_slip) derived with its standard
// error by the delta method (N's uncertainty included). N = mean measured normal force
// over the leg. The leg's origin comes from the data: the first leg starts from rest at its
// first row (displacement and force there); a later leg starts at the reversal point, the
// last row of the previous leg (Masing's rule). Window: every row of the leg (the plateau
// fixes μ, the rise fixes δ_slip); rows outside shear legs (holds) are excluded.
// σ_T: tangential-force noise = scatter of the (servo-held) normal force over the legs,
// floored at resolution/√12; weights σ_i² = σ_T² + (dT/dδ)² σ_δ².
// Also a whole-log fit with one μ and one δ_slip shared by every leg (the log's result).
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/fit/fit_problem.hpp"
#include "lib/fit/fit_summary.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"

namespace graincal::fit {

struct TangentialFitSettings {
  double force_resolution_N = 0.02;
  double disp_resolution_m = 0.01e-6;
  std::size_t min_points = 20;
  // A leg must travel past δ_slip: at least this many window rows beyond the fitted δ_slip,
  // else "never reached a plateau" and μ is not reported as usable.
  std::size_t min_plateau_points = 10;
  FitOptions options;
};

// One leg's data, as the joint fits use it.
struct ShearLeg {
  std::size_t index = 0;  // 0-based leg number in the log
  std::size_t begin = 0, end = 0;  // rows
  int direction = 1;
  bool virgin = true;
  double origin_disp_m = 0, origin_force_N = 0;
  double normal_force_N = 0, normal_force_stderr_N = 0;
  std::vector<Sample> samples;  // x = tangential displacement (m), y = force (N), group = index
};

struct ShearLegFit {
  ShearLeg leg;
  FitSummary summary;  // mu, delta_slip_m, origin_shift_m, kt0_N_per_m (derived)
  bool reached_plateau = false;
};

struct TangentialFitResult {
  std::vector<ShearLegFit> legs;
  FitSummary combined;  // one μ, δ_slip for all legs of the log (+ kt0 at the mean N)
  double normal_force_N = 0;
  double force_sigma_N = 0, disp_sigma_m = 0;
  std::string message;  // log-level problem (no shear legs, ...)
};

// The legs of a log, origins and N from the data. Empty when there are none.
std::vector<ShearLeg> extract_shear_legs(const ApparatusLog& log, const TangentialFitSettings& settings,
                                         double* force_sigma_N = nullptr, double* disp_sigma_m = nullptr);

TangentialFitResult fit_tangential_test(const ApparatusLog& log, const TangentialFitSettings& settings = {});

// Model over legs: p = {mu, delta_slip_m, origin_shift_m}; legs give origin, N, virgin by
// Sample.group. origin_shift_m moves the virgin leg's rest origin (estimated from the first
// rows, so uncertain by about a sensor step) and is fitted, so its uncertainty reaches
// δ_slip; reversal points are read from the data.
// operator() is the reference kernel (Jets); AnalyticBatch is the same curve with its
// derivatives written out (lib/fit/fit_problem.hpp). With f(u) = s μN (1 − r^{3/2}),
// s = sign u, r = 1 − |u|/δ_slip (|u| < δ_slip; s μN beyond):
//   ∂f/∂μ = s N (1 − r^{3/2}),  ∂f/∂δ_slip = −(3/2) s μN √r |u|/δ_slip²,  ∂f/∂u = (3/2) μN √r/δ_slip
// virgin leg T = T_o + f(δ − δ_o − shift); Masing leg T = T_r − 2 f((δ_r − δ)/2);
// clamped to ±μN (then ∂T/∂μ = ±N and nothing else).
class MindlinLegBatch;
struct MindlinLegModel {
  static constexpr int kParameters = 3;
  using AnalyticBatch = MindlinLegBatch;
  std::vector<ShearLeg> legs;  // indexed by Sample.group (samples not needed here)
  template <class T>
  T operator()(const T* p, const Sample& s) const {
    const ShearLeg& leg = legs[static_cast<std::size_t>(s.group)];
    const T origin = leg.virgin ? T(leg.origin_disp_m) + p[2] : T(leg.origin_disp_m);
    return laws::mindlin_leg_force(T(s.x), origin, T(leg.origin_force_N), leg.virgin, p[0], T(leg.normal_force_N),
                                   p[1]);
  }
};

class MindlinLegBatch {
 public:
  MindlinLegBatch(const MindlinLegModel& model, const std::vector<Sample>& samples);
  void evaluate(const double* p, double* value, double* dvalue_dp) const;

 private:
  // Consecutive samples of one leg share its constants (the fits list each leg's rows
  // together; a leg that comes back later simply starts another run).
  struct Run {
    std::size_t begin, end;
    double origin_disp_m, origin_force_N, normal_force_N;
    bool virgin;
  };
  std::vector<double> disp_m_;
  std::vector<Run> runs_;
};

}  // namespace graincal::fit

