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
// Starts, bounds and steps come from the log's own scales (the legs' travel, σ_T, σ_δ and the
// resolutions of lib/fit/log_scales.hpp): the same log in other units gives the same fit.
#include <optional>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"
#include "lib/fit/fit_problem.hpp"
#include "lib/fit/fit_summary.hpp"
#include "lib/fit/log_scales.hpp"
#include "lib/laws/mindlin_deresiewicz.hpp"

namespace graincal::fit {

struct TangentialFitSettings {
  // Sensor resolutions: nullopt = the log's (metadata force_resolution_N / disp_resolution_um,
  // else inferred from the readings' lattice, lib/fit/log_scales.hpp); a value here wins.
  std::optional<double> force_resolution_N;
  std::optional<double> disp_resolution_m;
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
  // The origin was read off noisy rows (a virgin leg after a hold at rest: its starting
  // force; a later leg: the reversal point, displacement and force): origin_disp_m and
  // origin_force_N are then only starting values, the fits estimate them (MindlinOriginsModel)
  // and ShearLegFit::leg carries the fitted ones.
  bool origin_fitted = false;
  // Rows that observe the origin force: the rows at rest (the hold) before a virgin leg; for
  // a later leg the last rows of the previous one (in full slip there, force = T_r), used only
  // when that leg is not fitted with it. Model value: the origin force.
  std::vector<Sample> rest_samples;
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
  LogScales scales;     // the log's own scales and the resolutions the fit used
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

// The model the tangential fits solve: MindlinLegModel's curve with the leg origins read
// off noisy rows as parameters, so their uncertainty reaches μ, δ_slip and k_t0.
// p = {mu, delta_slip_m, origin_shift_m, then per leg slot k < kMaxOriginLegs:
//      p[3 + 2k] = the leg's origin force T_o / T_r (N), p[4 + 2k] = shift of its reversal
//      displacement from the reading (m, Masing legs)}; slots of legs whose origin is not
// fitted are held at the readings. Rows of a leg: group = its index in `legs`; its rest rows
// (ShearLeg::rest_samples): group = kRestGroup + index, model value T_o.
//   virgin leg  T = T_o + f(δ − δ_o − shift)            (no further clamp: f ≤ μN already, so
//               the plateau is T_o + μN whatever the sign of T_o — T_o is the reading at rest)
//   Masing leg  T = T_r − 2 f((δ_r + shift_r − δ)/2), clamped to ±μN (Coulomb)
class MindlinOriginsBatch;
constexpr int kMaxOriginLegs = 6;
struct MindlinOriginsModel {
  static constexpr int kParameters = 3 + 2 * kMaxOriginLegs;
  static constexpr int kRestGroup = 1 << 20;
  using AnalyticBatch = MindlinOriginsBatch;
  std::vector<ShearLeg> legs;  // samples not needed
  std::vector<int> slot;       // per leg: its parameter slot k, or −1 (origin held at the readings)
  template <class T>
  T operator()(const T* p, const Sample& s) const {
    const bool rest = s.group >= kRestGroup;
    const std::size_t g = static_cast<std::size_t>(rest ? s.group - kRestGroup : s.group);
    const ShearLeg& leg = legs[g];
    const int k = slot[g];
    const T T0 = k >= 0 ? p[3 + 2 * k] : T(leg.origin_force_N);
    if (rest) return T0;
    const T N(leg.normal_force_N);
    if (leg.virgin) return T0 + laws::mindlin_virgin_force(T(s.x) - (T(leg.origin_disp_m) + p[2]), p[0], N, p[1]);
    const T reversal = k >= 0 ? T(leg.origin_disp_m) + p[4 + 2 * k] : T(leg.origin_disp_m);
    T force = laws::mindlin_masing_force(T(s.x), reversal, T0, p[0], N, p[1]);
    const T limit = p[0] * N;
    if (force > limit) force = limit;
    if (force < -limit) force = -limit;
    return force;
  }
};

class MindlinOriginsBatch {
 public:
  MindlinOriginsBatch(const MindlinOriginsModel& model, const std::vector<Sample>& samples);
  void evaluate(const double* p, double* value, double* dvalue_dp) const;

 private:
  struct Run {
    std::size_t begin, end;
    double origin_disp_m, origin_force_N, normal_force_N;
    bool virgin, rest;
    int slot;
  };
  std::vector<double> disp_m_;
  std::vector<Run> runs_;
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

