#include "dem_core/prepare/isotropic_compression.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <type_traits>
#include <unordered_map>

#include <Eigen/Dense>

#include "dem_core/contact/normal_law_policy.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::dem {
namespace {

// Principal stresses, largest first (Eigen gives them ascending).
Eigen::Vector3d principal(const Eigen::Matrix3d& sigma) {
  const Eigen::Vector3d up = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(sigma, Eigen::EigenvaluesOnly).eigenvalues();
  return up.reverse();
}

double principal_error(const Eigen::Matrix3d& sigma, double target, double scale) {
  return (principal(sigma).array() - target).abs().maxCoeff() / scale;
}

using Stage = CompressionProgress::Stage;

struct Loop {
  System& sys;
  const CompressionSettings& s;
  CompressionReport& rep;
  CompressionProgress& pr;
  double d_mean = 0, rho = 0;

  // σ averaged over the last chunk (servo input): all six components, so that the servo
  // sees the shear stresses as well as the normal ones.
  Eigen::Matrix3d avg_sigma = Eigen::Matrix3d::Zero();
  // After a restart, until the first chunk: the stress the stopped System had (a restored
  // System's measures() come from a side evaluation, not from its last step).
  bool carried = false;
  Eigen::Matrix3d carried_stress = Eigen::Matrix3d::Zero();
  double carried_mean_stress = 0;
  const Eigen::Matrix3d& raw_stress() const { return carried ? carried_stress : sys.measures().stress_Pa; }
  double mean_stress() const { return carried ? carried_mean_stress : sys.measures().mean_stress_Pa; }
  // Symmetric part: the tangential forces make Σ f ⊗ l slightly asymmetric out of balance.
  Eigen::Matrix3d stress() const {
    const Eigen::Matrix3d& raw = raw_stress();
    return 0.5 * (raw + raw.transpose());
  }
  double avg_p() const { return avg_sigma.trace() / 3; }
  void take_present_stress() { avg_sigma = stress(); }
  void averaged_chunk(const char* stage) {
    const long sub = std::max<long>(1, s.check_every / 10);
    Eigen::Matrix3d acc = Eigen::Matrix3d::Zero();
    int samples = 0;
    for (long done = 0; done < s.check_every; done += sub, ++samples) {
      chunk(sub, stage);
      acc += stress();
    }
    avg_sigma = acc / samples;
  }
  // Largest |σ_k − target| / p′_t over the PRINCIPAL stresses σ_k of the present σ: a
  // diagonal on target says nothing of the shear stresses (σ_kk within 0.5% with q/p′ 23%).
  double max_error(double target) const {
    return principal_error(stress(), target, s.target_pressure_Pa);
  }
  // Strain rate of one component for the relative stress error `err`: the smaller in
  // magnitude of the stiffness-scaled gain and the banded rate cap.
  double servo_rate(double err, double cap, double M, double window_s) const {
    const double banded = cap * std::clamp(err / s.servo_band, -1.0, 1.0);
    const double stiff = M > 0 ? s.servo_gain * err * s.target_pressure_Pa / (M * window_s) : banded;
    return std::abs(stiff) < std::abs(banded) ? stiff : banded;
  }
  bool stop_now() {
    if (!(s.stop_requested && s.stop_requested())) return false;
    rep.stopped = true;
    rep.failure = "stopped by signal";
    return true;
  }
  bool out_of_budget() {
    if (rep.steps >= s.max_steps) {
      rep.failure = "step budget (" + std::to_string(s.max_steps) + ") exhausted";
      return true;
    }
    return stop_now();
  }
  void chunk(long n, const char* stage) {
    sys.run(n);
    carried = false;
    rep.steps += n;
    if (s.progress) s.progress(std::min(1.0, double(rep.steps) / double(s.max_steps)), stage);
  }
  // Servo to `target`; returns when every principal stress is within tolerance and the
  // packing is balanced, false when stopped or out of steps.
  bool servo_to(double target, bool from_gas, const char* stage) {
    for (;;) {
      if (out_of_budget()) return false;
      const double p = mean_stress();
      if (avg_p() == 0) take_present_stress();
      // Not latched: a collision spike in the gas must not hand over to the slow servo.
      const bool gas = from_gas && p < 0.05 * target;
      if (gas) take_present_stress();
      Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
      if (gas) {
        L.diagonal().setConstant(-s.gas_strain_per_step / sys.time_step());
      } else {
        // Rate cap from the CURRENT p′ (floor 5% of the target), so I ≤ I_target throughout.
        const double pc = std::max(avg_p(), 0.05 * s.target_pressure_Pa);
        const double cap = s.inertial_number * std::sqrt(pc / rho) / d_mean;
        // Stiffness-scaled gain: the strain rate that would close `servo_gain` of the error
        // in one window at the packing's affine stiffness 3K (all three directions strained
        // alike: dσ_kk = 3K dε). A fixed gain cannot work for every E: the stiffness grows
        // as E^{2/3} p′^{1/3}, and a gain tuned at 5 GPa overshoots at 50 GPa into a limit
        // cycle. The affine K bounds the real (non-affine) one from above, so the loop
        // under-corrects instead of overshooting, also with the window's measurement lag.
        const double M = 3.0 * affine_bulk_modulus(sys);
        const double window_s = double(s.check_every) * sys.time_step();
        // Shear too: the off-diagonal strain rates close the shear stresses (target 0) by the
        // same law. Their stiffness, dσ_ij = −2G L_ij for L_ij = L_ji, is below M (affine
        // 2G/3K = (2 + 3k_t/k_n)/5 ≤ 1, and the relaxed G is lower still): under-corrects too.
        double rmax = 0;
        for (int i = 0; i < 3; ++i)
          for (int j = i; j < 3; ++j) {
            const double err = ((i == j ? target : 0.0) - avg_sigma(i, j)) / s.target_pressure_Pa;
            L(i, j) = L(j, i) = -servo_rate(err, cap, M, window_s);
            rmax = std::max(rmax, std::abs(L(i, j)));
          }
        rep.bulk_modulus_Pa = M / 3.0;
        rep.max_inertial_number = std::max(rep.max_inertial_number, inertial_number(rmax, d_mean, rho, pc));
      }
      sys.set_velocity_gradient(L);
      if (gas) chunk(std::min<long>(50, s.check_every), stage);
      else averaged_chunk(stage);
      if (!gas && max_error(target) < s.stress_tolerance &&
          sys.packing_measures().unbalanced_force_ratio < s.unbalanced_tolerance)
        return true;
    }
  }
  // Fixed cell, damped, until balanced; returns false when stopped/out of steps.
  void begin_hold() {
    sys.set_velocity_gradient(Eigen::Matrix3d::Zero());
    pr.stage = Stage::hold;
    pr.hold_z0 = sys.packing_measures().mechanical_coordination;
    pr.hold_steps = 0;
    pr.tail_steps = 0;
  }
  bool hold(const char* stage) {
    while (pr.stage == Stage::hold) {
      if (out_of_budget()) return false;
      chunk(s.check_every, stage);
      pr.hold_steps += s.check_every;
      const PackingMeasures pm = sys.packing_measures();
      if (pr.hold_steps >= 10 * s.check_every && pm.unbalanced_force_ratio < 0.5 * s.unbalanced_tolerance) {
        // Final, undamped part of the hold (the creep test's conditions): what relaxes when
        // local damping goes (slow slip of near-limit contacts, the residual kinetic
        // energy) relaxes here, and the caller corrects σ afterwards if it moved.
        sys.set_local_damping(0.0);
        pr.stage = Stage::hold_tail;
        pr.tail_steps = 0;
      }
    }
    const long n = std::max<long>(s.check_every, std::lround(s.creep_interval_s / sys.time_step()));
    if (!run_interruptible(n, pr.tail_steps, stage)) return false;
    sys.set_local_damping(s.local_damping);
    rep.Z_mechanical_change = std::abs(sys.packing_measures().mechanical_coordination - pr.hold_z0);
    return true;
  }
  // `n` steps in chunks of check_every, `done` of them already; false when stopped between two.
  bool run_interruptible(long n, long& done, const char* stage) {
    while (done < n) {
      if (stop_now()) return false;
      const long piece = std::min(s.check_every, n - done);
      chunk(piece, stage);
      done += piece;
    }
    return true;
  }
};

}  // namespace

namespace {
// Each touching contact of the history with its geometry, as the engine evaluates it.
struct ContactGeometry {
  double delta, branch, E_star, G_star, R_star, mu, xi;
};
template <class F>
void for_each_contact(const System& sys, F&& f) {
  const Particles& p = sys.particles();
  std::unordered_map<std::uint32_t, std::size_t> at;
  at.reserve(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) at[p.id[k]] = k;
  const Eigen::Matrix3d h = sys.cell().h, hinv = h.inverse();
  const auto& mats = sys.materials();
  for (const ContactRecord& c : sys.contacts()) {
    const std::size_t a = at.at(c.id_a), b = at.at(c.id_b);
    Eigen::Vector3d dx(p.x[b] - p.x[a], p.y[b] - p.y[a], p.z[b] - p.z[a]);
    Eigen::Vector3d sfrac = hinv * dx;
    for (int k = 0; k < 3; ++k) sfrac[k] -= std::round(sfrac[k]);
    dx = h * sfrac;
    const double l = dx.norm();
    const double delta = p.radius[a] + p.radius[b] - l;
    if (!(delta > 0)) continue;
    const Material& ma = mats[p.material[a]];
    const Material& mb = mats[p.material[b]];
    f(ContactGeometry{delta, l, effective_modulus(ma.E_Pa, ma.poisson, mb.E_Pa, mb.poisson),
                      effective_shear_modulus(ma.E_Pa, ma.poisson, mb.E_Pa, mb.poisson),
                      effective_radius(p.radius[a], p.radius[b]), std::min(ma.friction, mb.friction),
                      std::sqrt(c.xi_x * c.xi_x + c.xi_y * c.xi_y + c.xi_z * c.xi_z)});
  }
}
}  // namespace

double affine_bulk_modulus(const System& sys) {
  double sum = 0;
  for_each_contact(sys, [&](const ContactGeometry& g) {
    sum += normal_response(sys.settings().normal_law, g.delta, g.E_star, g.R_star).stiffness_N_per_m * g.branch * g.branch;
  });
  return sum / (9.0 * sys.cell().volume());
}

double near_coulomb_fraction(const System& sys, double tol) {
  std::size_t touching = 0, near = 0;
  for_each_contact(sys, [&](const ContactGeometry& g) {
    const NormalResponse law = normal_response(sys.settings().normal_law, g.delta, g.E_star, g.R_star);
    const double fn = law.force_N;
    const double ft = laws::mindlin_no_slip_stiffness(g.G_star, law.contact_radius_m) * g.xi;
    ++touching;
    if (g.mu > 0 && ft >= (1.0 - tol) * g.mu * fn) ++near;
  });
  return touching ? double(near) / double(touching) : 0.0;
}


const char* to_string(CompressionProgress::Stage stage) {
  switch (stage) {
    case Stage::start: return "start";
    case Stage::compress: return "compress";
    case Stage::unload: return "unload";
    case Stage::reload: return "reload";
    case Stage::hold: return "hold";
    case Stage::hold_tail: return "hold (undamped end)";
    case Stage::correct_hold: return "correct after hold";
    case Stage::creep_test: return "creep test";
    case Stage::correct_creep: return "correct after creep test";
  }
  return "?";
}

// One list of the fields, for both directions: a field added to the struct and not here
// would be lost at a restart, so every one is named once.
namespace {
template <class P, class F>
void each_field(P& pr, F&& f) {
  f("from_gas", pr.from_gas);
  f("mean_diameter_m", pr.mean_diameter_m);
  f("attempt", pr.attempt);
  f("round", pr.round);
  f("hold_z0", pr.hold_z0);
  f("hold_steps", pr.hold_steps);
  f("tail_steps", pr.tail_steps);
  f("creep_p0_Pa", pr.creep_p0_Pa);
  f("creep_steps", pr.creep_steps);
  for (int k = 0; k < 9; ++k) {
    f("avg_sigma_Pa_" + std::to_string(k), pr.avg_sigma_Pa[k]);
    f("stress_Pa_" + std::to_string(k), pr.stress_Pa[k]);
  }
  f("mean_stress_Pa", pr.mean_stress_Pa);
  f("steps", pr.steps);
  f("neighbour_rebuilds", pr.neighbour_rebuilds);
  f("seconds_wall", pr.seconds_wall);
  f("max_inertial_number", pr.max_inertial_number);
  f("bulk_modulus_Pa", pr.bulk_modulus_Pa);
  f("Z_mechanical_change", pr.Z_mechanical_change);
  f("creep_tests", pr.creep_tests);
  f("creep_interval_s", pr.creep_interval_s);
  f("creep_relative_change", pr.creep_relative_change);
  f("creep_rate_Pa_per_ms", pr.creep_rate_Pa_per_ms);
  f("creep_ok", pr.creep_ok);
}
}  // namespace

std::map<std::string, double> progress_values(const CompressionProgress& pr) {
  std::map<std::string, double> v;
  v["stage"] = double(static_cast<int>(pr.stage));
  each_field(pr, [&](const std::string& key, const auto& x) { v[key] = double(x); });
  return v;
}

CompressionProgress progress_from_values(const std::map<std::string, double>& v) {
  const auto get = [&](const std::string& key) {
    const auto it = v.find(key);
    if (it == v.end()) throw std::invalid_argument("compression progress: '" + key + "' is missing");
    return it->second;
  };
  CompressionProgress pr;
  const double stage = get("stage");
  if (!(stage >= 0 && stage <= double(static_cast<int>(Stage::correct_creep)) && stage == std::floor(stage)))
    throw std::invalid_argument("compression progress: stage " + std::to_string(stage) + " is not one of 0.." +
                                std::to_string(static_cast<int>(Stage::correct_creep)));
  pr.stage = static_cast<Stage>(int(stage));
  each_field(pr, [&](const std::string& key, auto& x) {
    using T = std::remove_reference_t<decltype(x)>;
    if constexpr (std::is_same_v<T, bool>) x = get(key) != 0.0;
    else x = static_cast<T>(get(key));
  });
  return pr;
}

constexpr int kCreepTests = 3;  // at most, when the stresses leave the band during one

namespace {

void validate(const CompressionSettings& s) {
  if (!(s.target_pressure_Pa > 0))
    throw std::invalid_argument("compress_isotropic: target_pressure_Pa must be > 0");
  if (!(s.inertial_number > 0 && s.inertial_number < 1e-3))
    throw std::invalid_argument("compress_isotropic: inertial_number must lie in (0, 1e-3) (quasi-static)");
  if (!(s.local_damping >= 0 && s.local_damping < 1))
    throw std::invalid_argument("compress_isotropic: local_damping must lie in [0, 1)");
  if (s.check_every < 1) throw std::invalid_argument("compress_isotropic: check_every must be ≥ 1");
  if (!(s.servo_gain > 0 && s.servo_gain <= 1))
    throw std::invalid_argument("compress_isotropic: servo_gain must lie in (0, 1]");
}

// The report's running values and the loop's memory from a progress, and back.
void take_up(const CompressionProgress& pr, CompressionReport& rep, Loop& loop) {
  rep.steps = pr.steps;
  rep.max_inertial_number = pr.max_inertial_number;
  rep.bulk_modulus_Pa = pr.bulk_modulus_Pa;
  rep.Z_mechanical_change = pr.Z_mechanical_change;
  rep.creep_tests = pr.creep_tests;
  rep.creep_interval_s = pr.creep_interval_s;
  rep.creep_relative_change = pr.creep_relative_change;
  rep.creep_rate_Pa_per_ms = pr.creep_rate_Pa_per_ms;
  rep.creep_ok = pr.creep_ok;
  for (int k = 0; k < 9; ++k) {
    loop.avg_sigma(k / 3, k % 3) = pr.avg_sigma_Pa[k];
    loop.carried_stress(k / 3, k % 3) = pr.stress_Pa[k];
  }
  loop.carried_mean_stress = pr.mean_stress_Pa;
  loop.carried = pr.stage != CompressionProgress::Stage::start;
}

void hand_back(CompressionProgress& pr, const CompressionReport& rep, const Loop& loop) {
  pr.steps = rep.steps;
  pr.max_inertial_number = rep.max_inertial_number;
  pr.bulk_modulus_Pa = rep.bulk_modulus_Pa;
  pr.Z_mechanical_change = rep.Z_mechanical_change;
  pr.creep_tests = rep.creep_tests;
  pr.creep_interval_s = rep.creep_interval_s;
  pr.creep_relative_change = rep.creep_relative_change;
  pr.creep_rate_Pa_per_ms = rep.creep_rate_Pa_per_ms;
  pr.creep_ok = rep.creep_ok;
  const Eigen::Matrix3d raw = loop.raw_stress();
  for (int k = 0; k < 9; ++k) {
    pr.avg_sigma_Pa[k] = loop.avg_sigma(k / 3, k % 3);
    pr.stress_Pa[k] = raw(k / 3, k % 3);
  }
  pr.mean_stress_Pa = loop.mean_stress();
}

}  // namespace

// The procedure as a state machine on `pr.stage` (the stages are in the header): each
// transition does the next stage's entry (servo input, damping, the hold's reference), so
// a restart at a stage goes straight on with its work.
CompressionReport compress_isotropic(System& sys, const CompressionSettings& s, const CompressionProgress& from) {
  validate(s);
  const auto t0 = std::chrono::steady_clock::now();
  CompressionReport rep;
  CompressionProgress pr = from;
  Loop loop{sys, s, rep, pr};
  take_up(from, rep, loop);
  // The mean diameter as summed in the storage order at the start (a restored System may
  // hold the particles in another order, and the sum would differ in its last bits).
  if (pr.stage == Stage::start) {
    const Particles& p = sys.particles();
    pr.mean_diameter_m = 2.0 * std::accumulate(p.radius.begin(), p.radius.end(), 0.0) / double(p.size());
  }
  loop.d_mean = pr.mean_diameter_m;
  loop.rho = sys.materials().at(0).density_kg_m3 * sys.settings().density_scale;
  const long rebuilds0 = sys.neighbour_rebuilds();
  const double pt = s.target_pressure_Pa;
  const bool unload_reload = s.reload_from > 0 && s.reload_from < 1;

  if (pr.stage == Stage::start) {
    sys.set_local_damping(s.local_damping);
    pr.from_gas = loop.mean_stress() < 0.1 * pt;
    pr.stage = Stage::compress;
  } else {
    // a restart: the damping of the stage (a restored System has its file's), the servo
    // rate as checkpointed
    const bool undamped = pr.stage == Stage::hold_tail || pr.stage == Stage::creep_test;
    sys.set_local_damping(undamped ? 0.0 : s.local_damping);
    sys.set_velocity_gradient(sys.cell().velocity_gradient);
  }
  bool ok = true, done = false;
  while (ok && !done) {
    switch (pr.stage) {
      case Stage::start:
      case Stage::compress:
        ok = loop.servo_to(pt, pr.from_gas, "compress");
        if (!ok) break;
        if (unload_reload) pr.stage = Stage::unload;
        else loop.begin_hold();
        break;
      case Stage::unload:
        ok = loop.servo_to(s.reload_from * pt, false, "unload");
        if (ok) pr.stage = Stage::reload;
        break;
      case Stage::reload:
        ok = loop.servo_to(pt, false, "reload");
        if (ok) loop.begin_hold();
        break;
      case Stage::hold:
      case Stage::hold_tail:
        // Hold at fixed cell until balanced; where the relaxation has moved σ off the
        // target, servo again (small corrections) and hold again.
        ok = loop.hold("hold");
        if (!ok) break;
        if (loop.max_error(pt) < s.stress_tolerance) {
          // Creep test: servo off, local damping off (the next stage's conditions).
          sys.set_local_damping(0.0);
          pr.stage = Stage::creep_test;
          pr.creep_p0_Pa = loop.mean_stress();
          pr.creep_steps = 0;
        } else if (pr.round == 20) {
          ok = false;
          rep.failure = "stress does not stay at the target after 20 holds";
        } else {
          pr.stage = Stage::correct_hold;
        }
        break;
      case Stage::correct_hold:
        ok = loop.servo_to(pt, false, "correct");
        if (!ok) break;
        ++pr.round;
        loop.begin_hold();
        break;
      case Stage::creep_test: {
        const long n = std::max<long>(1, std::lround(s.creep_interval_s / sys.time_step()));
        ok = loop.run_interruptible(n, pr.creep_steps, "creep test");
        if (!ok) break;
        const double p0 = pr.creep_p0_Pa, p1 = loop.mean_stress();
        rep.creep_tests = pr.attempt;
        rep.creep_interval_s = double(n) * sys.time_step();
        rep.creep_relative_change = (p1 - p0) / p0;
        rep.creep_rate_Pa_per_ms = (p1 - p0) / (rep.creep_interval_s * 1e3);
        rep.creep_ok = std::abs(rep.creep_relative_change) < s.creep_tolerance;
        // A hold that ended just inside the stress band can leave it during the undamped test
        // while p′ itself holds: correct, hold and test again (a creep that fails is reported).
        if (!rep.creep_ok || loop.max_error(pt) < s.stress_tolerance || pr.attempt == kCreepTests) {
          done = true;
          break;
        }
        sys.set_local_damping(s.local_damping);
        loop.take_present_stress();  // the servo steers by σ after the test, not before it
        pr.stage = Stage::correct_creep;
        break;
      }
      case Stage::correct_creep:
        ok = loop.servo_to(pt, false, "correct");
        if (!ok) break;
        ++pr.attempt;
        pr.round = 0;
        loop.begin_hold();
        break;
    }
  }
  const long rebuilds = from.neighbour_rebuilds + (sys.neighbour_rebuilds() - rebuilds0);
  const double wall = from.seconds_wall + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (rep.stopped) {
    // The System stays as it was at the stop (servo rate, damping), for the checkpoint;
    // `progress` says where. The measures below describe that state.
    hand_back(pr, rep, loop);
    pr.neighbour_rebuilds = rebuilds;
    pr.seconds_wall = wall;
    rep.progress = pr;
  } else {
    sys.set_local_damping(0.0);
    sys.set_velocity_gradient(Eigen::Matrix3d::Zero());
  }

  const PackingMeasures pm = sys.packing_measures();
  const StepMeasures& m = sys.measures();
  rep.p_Pa = m.mean_stress_Pa;
  rep.q_Pa = m.deviator_stress_Pa;
  rep.q_over_p = rep.p_Pa > 0 ? rep.q_Pa / rep.p_Pa : 0.0;
  const Eigen::Matrix3d sigma = loop.stress();
  const Eigen::Vector3d principal_Pa = principal(sigma);
  for (int k = 0; k < 3; ++k) {
    rep.sigma_Pa[k] = sigma(k, k);
    rep.principal_stress_Pa[k] = principal_Pa[k];
  }
  rep.shear_stress_Pa[0] = sigma(0, 1);
  rep.shear_stress_Pa[1] = sigma(0, 2);
  rep.shear_stress_Pa[2] = sigma(1, 2);
  rep.max_stress_error = loop.max_error(s.target_pressure_Pa);
  rep.solid_fraction = pm.solid_fraction;
  rep.void_ratio = pm.solid_fraction > 0 ? 1.0 / pm.solid_fraction - 1.0 : 0.0;
  rep.Z = m.coordination;
  rep.Z_mechanical = pm.mechanical_coordination;
  rep.rattler_fraction = pm.rattler_fraction;
  rep.unbalanced_force_ratio = pm.unbalanced_force_ratio;
  rep.sliding_fraction = pm.sliding_fraction;
  rep.near_limit_fraction = near_coulomb_fraction(sys);
  rep.bulk_modulus_Pa = affine_bulk_modulus(sys);
  // steps × dt (one dt throughout): the same number in a run that was stopped and restarted
  rep.simulated_s = double(rep.steps) * sys.time_step();
  rep.neighbour_rebuilds = rebuilds;
  rep.seconds_wall = wall;
  if (ok) {
    std::string fail;
    if (!(rep.max_stress_error < s.stress_tolerance)) fail += "stress off target after creep test; ";
    if (!(rep.unbalanced_force_ratio < s.unbalanced_tolerance)) fail += "unbalanced force ratio; ";
    if (!(rep.Z_mechanical_change < s.z_tolerance)) fail += "mechanical Z not stable; ";
    if (!rep.creep_ok) fail += "creep above tolerance; ";
    rep.failure = fail;
    rep.converged = fail.empty();
  }
  return rep;
}

}  // namespace graincal::dem
