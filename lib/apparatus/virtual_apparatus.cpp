// The virtual apparatus run: a protocol state machine over samples, the contact models
// of asperity_layer.hpp and masing_memory.hpp, then the apparatus effects, disturbances,
// noise and quantisation of the readings (in that order, as on a bench).
#include "lib/apparatus/virtual_apparatus.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <stdexcept>

#include "lib/apparatus/apparatus_truth.hpp"
#include "lib/apparatus/asperity_layer.hpp"
#include "lib/apparatus/masing_memory.hpp"
#include "lib/apparatus/sensor_model.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::apparatus {

double slip_displacement_m(const Config& c, double normal_force_N) {
  const ContactGeometry geometry(c.pair.radius1_m, c.pair.radius2_m, c.pair.poisson);
  const double E_star = effective_modulus(c.pair.E_Pa, c.pair.poisson);
  const double G_star = effective_shear_modulus(c.pair.E_Pa, c.pair.poisson);
  const double R_star = geometry.R_star();
  const double a = laws::hertz_contact_radius(laws::hertz_overlap_at_force(normal_force_N, E_star, R_star), R_star);
  return c.grain.slip_factor * laws::mindlin_slip_displacement(c.grain.mu, normal_force_N, G_star, a);
}

double initial_tangential_stiffness_N_per_m(const Config& c, double normal_force_N) {
  return laws::mindlin_initial_stiffness(c.grain.mu, normal_force_N, slip_displacement_m(c, normal_force_N));
}

std::vector<Phase> phase_ranges(const std::vector<PhaseKind>& kinds, const std::vector<int>& directions) {
  std::vector<Phase> phases;
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    const int dir = i < directions.size() ? directions[i] : 0;
    if (phases.empty() || phases.back().kind != kinds[i] || phases.back().direction != dir)
      phases.push_back(Phase{kinds[i], i, i, dir});
    phases.back().end = i + 1;
  }
  return phases;
}

namespace {

enum class ActiveArm { normal, tangential };

class Simulator {
 public:
  explicit Simulator(const Config& c)
      : c_(c),
        dt_(1.0 / c.sample_rate_Hz),
        E_star_(effective_modulus(c.pair.E_Pa, c.pair.poisson)),
        G_star_(effective_shear_modulus(c.pair.E_Pa, c.pair.poisson)),
        R_star_(ContactGeometry(c.pair.radius1_m, c.pair.radius2_m, c.pair.poisson).R_star()),
        normal_(E_star_, R_star_, c.normal.approach_m, c.grain.plastic_offset_m, c.grain.asperity_crush_force_N),
        sensors_(c.noise),
        rng_(c.seed) {}

  VirtualRun run() {
    switch (c_.test) {
      case TestKind::normal: run_normal(); break;
      case TestKind::tangential: run_tangential(); break;
      case TestKind::combined: run_combined(); break;
    }
    apply_recording();
    finish();
    return std::move(out_);
  }

 private:
  // ---- one sample -------------------------------------------------------------
  double time_now() const { return static_cast<double>(k_) / c_.sample_rate_Hz; }

  void begin_sample() {
    if (time_now() > c_.max_duration_s)
      throw std::runtime_error("virtual apparatus: the protocol has not ended after max_duration_s = " +
                               std::to_string(c_.max_duration_s) + " s (is max_force_N reachable?)");
    for (double& g : draws_) g = gauss_(rng_);
  }

  double wobble(double t) const {
    const auto& e = c_.effects;
    return e.servo_wobble_amplitude_N * std::sin(2.0 * std::numbers::pi * e.servo_wobble_frequency_Hz * t);
  }

  bool step_triggered(double force_N, double t) const {
    const auto& d = c_.disturbances;
    if (step_done_ || !(d.step_m > 0)) return false;
    return (d.step_at_force_N && force_N >= *d.step_at_force_N) || (d.step_at_time_s && t >= *d.step_at_time_s);
  }

  // Displacement control: the arm stands at arm_m; the force follows.
  void normal_at_arm(double arm_m) {
    const double C = c_.effects.normal_compliance_m_per_N;
    F_ = normal_.force_at_arm(arm_m, C);
    if (step_triggered(F_, time_now())) {
      break_asperity();
      F_ = normal_.force_at_arm(arm_m, C);
    }
    normal_.carry(F_);
    arm_n_ = arm_m;
    x_c_ = arm_m - C * F_;
  }

  // Force control: the servo holds setpoint (+ wobble + its own error); the arm follows.
  void normal_at_force(double setpoint_N) {
    const double t = time_now();
    F_ = std::max(setpoint_N + wobble(t) + c_.noise.held_force_sigma_N * draws_[0], 1e-6 * setpoint_N);
    if (step_triggered(F_, t)) break_asperity();
    normal_.carry(F_);
    x_c_ = normal_.contact_disp_at_force(F_);
    arm_n_ = x_c_ + c_.effects.normal_compliance_m_per_N * F_;
  }

  void break_asperity() {
    normal_.add_permanent_offset(c_.disturbances.step_m);
    step_done_ = true;
    step_row_ = static_cast<long>(k_);
  }

  // Creep of the contact while a hold lasts, as increments of a permanent offset.
  void creep(double hold_start_s) {
    const auto& e = c_.effects;
    if (e.creep_law == CreepLaw::none || !(e.creep_amplitude_m > 0)) return;
    auto law = [&](double t) {
      const double x = std::max(t - hold_start_s, 0.0) / e.creep_time_s;
      return e.creep_law == CreepLaw::logarithmic ? e.creep_amplitude_m * std::log1p(x)
                                                  : -e.creep_amplitude_m * std::expm1(-x);
    };
    const double t = time_now();
    const double increment = law(t) - law(t - dt_);
    normal_.add_permanent_offset(increment);
    creep_total_m_ += increment;
  }

  double slip_displacement_now(double N) const {
    const double a = laws::hertz_contact_radius(laws::hertz_overlap_at_force(N, E_star_, R_star_), R_star_);
    return c_.grain.slip_factor * laws::mindlin_slip_displacement(mu_now(), N, G_star_, a);
  }
  double mu_now() const { return c_.grain.mu + c_.effects.slip_hardening_per_m * slip_accumulated_m_; }

  // The tangential arm stands at u_m with the current normal force F_: solve
  // u = s + C_t·T(s) on the Masing memory (h(s) is increasing) and move the state there.
  void tangential_at_arm(double u_m) {
    u_t_ = u_m;
    if (c_.test == TestKind::normal) return;  // the horizontal arm takes no part
    const double C = c_.effects.tangential_compliance_m_per_N;
    if (!(F_ > 1e-9)) {  // no normal force: the contact carries no shear
      T_ = 0.0;
      s_ = u_m;
      return;
    }
    const double mu = mu_now();
    const double ds = slip_displacement_now(F_);
    const double limit = mu * F_;
    double s = u_m;
    if (C > 0) {
      double lo = u_m - C * limit, hi = u_m + C * limit;
      for (int i = 0; i < 200 && hi - lo > 1e-16 * std::abs(hi) + 1e-30; ++i) {
        const double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        (mid + C * limit * memory_.ratio(mid, ds) - u_m < 0.0 ? lo : hi) = mid;
      }
      s = 0.5 * (lo + hi);
    }
    const double tau = memory_.ratio(s, ds);
    memory_.commit(s);
    // Sliding this step hardens the contact at once (μ counts the slip up to this sample).
    if (std::abs(tau) >= 1.0 - 1e-12) slip_accumulated_m_ += std::abs(s - s_);
    s_ = s;
    T_ = mu_now() * F_ * tau;
  }

  void reverse_shear(int new_direction) {
    if (shear_dir_ != 0 && new_direction != shear_dir_ && F_ > 1e-9) memory_.reverse(s_, slip_displacement_now(F_));
    shear_dir_ = new_direction;
  }

  void record(PhaseKind phase, int direction, ActiveArm active, bool tangential_moving) {
    const double t = time_now();
    const auto& e = c_.effects;
    const auto& d = c_.disturbances;
    const double ripple =
        d.ripple_amplitude_N > 0 ? d.ripple_amplitude_N * std::sin(2.0 * std::numbers::pi * t / d.ripple_period_s) : 0.0;
    ApparatusLog& log = out_.log;
    log.time_s.push_back(t);
    log.normal_disp_m.push_back(sensors_.displacement(arm_n_ + e.normal_drift_m_per_s * t, draws_[1]));
    log.normal_force_N.push_back(sensors_.force(
        F_ + e.normal_force_baseline_N + (active == ActiveArm::normal ? ripple : 0.0), draws_[2]));
    if (c_.test == TestKind::normal) {  // the idle horizontal arm records nothing, as on the bench
      log.tangential_disp_m.push_back(0.0);
      log.tangential_force_N.push_back(0.0);
    } else {
      const double sled = tangential_moving ? e.sled_friction_N * shear_dir_ : 0.0;
      log.tangential_disp_m.push_back(sensors_.displacement(u_t_ + e.tangential_drift_m_per_s * t, draws_[3]));
      log.tangential_force_N.push_back(sensors_.force(
          T_ + sled + e.tangential_force_baseline_N + (active == ActiveArm::tangential ? ripple : 0.0), draws_[4]));
    }
    out_.true_phase.push_back(phase);
    out_.true_direction.push_back(direction);
    TrueSignals& sig = out_.signals;
    sig.normal_contact_disp_m.push_back(x_c_);
    sig.normal_force_N.push_back(F_);
    sig.tangential_contact_disp_m.push_back(s_);
    sig.tangential_force_N.push_back(T_);
    sig.normal_arm_m.push_back(arm_n_);
    sig.tangential_arm_m.push_back(u_t_);
    ++k_;
  }

  // ---- protocol pieces --------------------------------------------------------
  void approach(double& arm) {
    for (;;) {
      begin_sample();
      normal_at_arm(arm);
      tangential_at_arm(u_t_);
      record(PhaseKind::approach, 0, ActiveArm::normal, false);
      arm += c_.normal.rate_m_per_s * dt_;
      if (arm > c_.normal.approach_m) return;
    }
  }

  // A pop-in: the contact gives way by popin_m at the load it carries; the arm follows
  // (a load-controlled indenter's does), so the displacement steps and the force stays.
  void pop_in_if_due(double& arm) {
    const auto& d = c_.disturbances;
    if (!(d.popin_m > 0) || next_popin_ >= d.popin_at_force_N.size() || F_ < d.popin_at_force_N[next_popin_]) return;
    ++next_popin_;
    normal_.add_permanent_offset(d.popin_m);
    arm += d.popin_m;
    arm_n_ = arm;
    x_c_ = arm - c_.effects.normal_compliance_m_per_N * F_;
    popin_rows_.push_back(static_cast<long>(k_));
  }

  // Loads until the force reaches target_N; returns with the arm where it stopped.
  void load(double& arm, double target_N) {
    for (;;) {
      begin_sample();
      normal_at_arm(arm);
      pop_in_if_due(arm);
      tangential_at_arm(u_t_);
      record(PhaseKind::load, 0, ActiveArm::normal, false);
      if (F_ >= target_N) return;
      arm += c_.normal.rate_m_per_s * dt_;
    }
  }

  void hold(double& arm, double setpoint_N, double duration_s) {
    const long n = std::lround(duration_s * c_.sample_rate_Hz);
    const double start = time_now();
    for (long i = 0; i < n; ++i) {
      begin_sample();
      creep(start);
      normal_at_force(setpoint_N);
      tangential_at_arm(u_t_);
      record(PhaseKind::hold, 0, ActiveArm::normal, false);
    }
    arm = arm_n_;
  }

  // Unloads down to floor_N (> 0), or, with floor_N = 0, until the arm is
  // retract_past_separation_m beyond the point where the force first reads zero.
  void unload(double& arm, double floor_N) {
    std::optional<double> separation_arm;
    for (;;) {
      arm -= c_.normal.unload_rate_m_per_s * dt_;
      begin_sample();
      normal_at_arm(arm);
      tangential_at_arm(u_t_);
      record(PhaseKind::unload, 0, ActiveArm::normal, false);
      if (floor_N > 0) {
        if (F_ <= floor_N) return;
      } else {
        if (!separation_arm && F_ <= 0.0) separation_arm = arm;
        if (separation_arm && arm <= *separation_arm - c_.normal.retract_past_separation_m) return;
      }
    }
  }

  void shear_legs(double setpoint_N) {
    const auto& tp = c_.tangential;
    double u = 0.0;
    shear_dir_ = 1;
    auto sample = [&] {
      begin_sample();
      normal_at_force(setpoint_N);
      tangential_at_arm(u);
      record(PhaseKind::shear, shear_dir_, ActiveArm::tangential, true);
    };
    sample();  // the first reading, at the start of the first leg
    for (double target : tp.legs_m) {
      reverse_shear(target > u ? 1 : -1);
      while (u != target) {
        const double step = tp.shear_rate_m_per_s * dt_;
        u = shear_dir_ > 0 ? std::min(u + step, target) : std::max(u - step, target);
        sample();
      }
    }
  }

  void run_normal() {
    const auto& np = c_.normal;
    double arm = 0.0;
    approach(arm);
    for (int cycle = 1; cycle <= np.cycles; ++cycle) {
      if (cycle == 1)
        for (const double step : np.step_forces_N) {  // stepped loading: short holds on the way up
          load(arm, step);
          hold(arm, step, np.step_hold_s);
          arm += np.rate_m_per_s * dt_;
        }
      load(arm, np.max_force_N);
      if (np.hold_top_s > 0) hold(arm, np.max_force_N, np.hold_top_s);
      const bool last = cycle == np.cycles;
      unload(arm, last ? 0.0 : std::max(np.cycle_unload_force_N, 1e-9));
      if (!last && np.hold_bottom_s > 0) hold(arm, np.cycle_unload_force_N, np.hold_bottom_s);
      if (!last) arm += np.rate_m_per_s * dt_;
    }
  }

  void run_tangential() {
    const double N = c_.tangential.normal_force_N;
    normal_.carry(N);  // the pair was loaded to N before the record starts
    double arm = 0.0;
    if (c_.tangential.hold_before_shear_s > 0) hold(arm, N, c_.tangential.hold_before_shear_s);
    shear_legs(N);
  }

  void run_combined() {
    const double N = c_.tangential.normal_force_N;
    double arm = 0.0;
    approach(arm);
    load(arm, N);
    if (c_.tangential.hold_before_shear_s > 0) hold(arm, N, c_.tangential.hold_before_shear_s);
    shear_legs(N);
    arm = arm_n_;
    shear_dir_ = 0;
    unload(arm, 0.0);
  }

  // How the record is written (Config::recording), on the finished rows.
  void apply_recording() {
    const Recording& rec = c_.recording;
    ApparatusLog& log = out_.log;
    if (rec.start_at_force_N) {  // the record starts in contact: the rows before are not written
      std::size_t first = 0;
      while (first < log.rows() && out_.signals.normal_force_N[first] < *rec.start_at_force_N) ++first;
      drop_first_rows(first);
    }
    if (rec.disp_zero_before_contact) {  // an indentation column: measured from the contact point
      std::size_t touch = 0;
      while (touch < log.rows() && !(out_.signals.normal_force_N[touch] > 0.0)) ++touch;
      for (std::size_t i = 0; i < log.rows(); ++i)
        log.normal_disp_m[i] =
            i < touch ? 0.0 : quantise(log.normal_disp_m[i] - c_.normal.approach_m, c_.noise.disp_resolution_m);
    }
    if (rec.normal_disp_sign < 0)
      for (double& x : log.normal_disp_m) x = x == 0.0 ? 0.0 : -x;
    if (rec.time_restarts_each_phase) {
      double start = 0.0;
      const std::vector<double> t = log.time_s;
      for (std::size_t i = 0; i < t.size(); ++i) {
        if (i == 0 || out_.true_phase[i] != out_.true_phase[i - 1] || out_.true_direction[i] != out_.true_direction[i - 1])
          start = t[i];
        log.time_s[i] = t[i] - start;
      }
    }
  }

  void drop_first_rows(std::size_t first) {
    auto drop = [first](auto& v) { v.erase(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(std::min(first, v.size()))); };
    ApparatusLog& log = out_.log;
    drop(log.time_s);
    drop(log.normal_disp_m);
    drop(log.normal_force_N);
    drop(log.tangential_disp_m);
    drop(log.tangential_force_N);
    drop(out_.true_phase);
    drop(out_.true_direction);
    TrueSignals& sig = out_.signals;
    drop(sig.normal_contact_disp_m);
    drop(sig.normal_force_N);
    drop(sig.tangential_contact_disp_m);
    drop(sig.tangential_force_N);
    drop(sig.normal_arm_m);
    drop(sig.tangential_arm_m);
    const long shift = static_cast<long>(first);
    if (step_row_ >= 0) step_row_ = step_row_ >= shift ? step_row_ - shift : -1;
    std::vector<long> kept;
    for (const long r : popin_rows_)
      if (r >= shift) kept.push_back(r - shift);
    popin_rows_ = kept;
    first_row_dropped_ = first;
  }

  void finish() {
    ApparatusLog& log = out_.log;
    log.test = c_.test;
    log.specimen = c_.pair.specimen;
    log.material = c_.pair.material;
    log.radius1_m = c_.pair.radius1_m;
    log.radius2_m = c_.pair.radius2_m;
    log.poisson = c_.pair.poisson;
    if (c_.test != TestKind::normal) log.normal_force_setpoint_N = c_.tangential.normal_force_N;
    log.metadata = bench_metadata(c_);
    TruthExtras extras;
    extras.rows = out_.log.rows();
    extras.reversals = memory_.reversals();
    extras.final_plastic_offset_m = normal_.plastic_offset_now_m();
    extras.creep_total_m = creep_total_m_;
    extras.step_row = step_row_;
    extras.slip_accumulated_m = slip_accumulated_m_;
    extras.final_mu = mu_now();
    extras.largest_normal_force_N = normal_.largest_force_N();
    extras.popin_rows = popin_rows_;
    extras.rows_not_recorded = first_row_dropped_;
    out_.truth = make_truth(c_, extras, phase_ranges(out_.true_phase, out_.true_direction));
  }

  const Config& c_;
  double dt_, E_star_, G_star_, R_star_;
  AsperityLayerContact normal_;
  MasingMemory memory_;
  SensorModel sensors_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::array<double, 5> draws_{};  // held force, normal disp, normal force, tangential disp, tangential force
  VirtualRun out_;
  std::size_t k_ = 0;
  double arm_n_ = 0.0, F_ = 0.0, x_c_ = 0.0;  // normal arm, force, contact displacement
  double u_t_ = 0.0, s_ = 0.0, T_ = 0.0;      // tangential arm, contact displacement, force
  int shear_dir_ = 0;
  double slip_accumulated_m_ = 0.0, creep_total_m_ = 0.0;
  bool step_done_ = false;
  long step_row_ = -1;
  std::size_t next_popin_ = 0;
  std::vector<long> popin_rows_;  // rows where a pop-in happened
  std::size_t first_row_dropped_ = 0;
};

}  // namespace

VirtualRun simulate_apparatus(const Config& config) {
  validate(config);
  return Simulator(config).run();
}

}  // namespace graincal::apparatus
