#include "dem_core/prepare/isotropic_compression.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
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

struct Loop {
  System& sys;
  const CompressionSettings& s;
  CompressionReport& rep;
  double d_mean = 0, rho = 0;
  long budget_steps = 0;

  // σ averaged over the last chunk (servo input): all six components, so that the servo
  // sees the shear stresses as well as the normal ones.
  Eigen::Matrix3d avg_sigma = Eigen::Matrix3d::Zero();
  // Symmetric part: the tangential forces make Σ f ⊗ l slightly asymmetric out of balance.
  Eigen::Matrix3d stress() const {
    const Eigen::Matrix3d& raw = sys.measures().stress_Pa;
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
  bool out_of_budget() {
    if (rep.steps >= s.max_steps) {
      rep.failure = "step budget (" + std::to_string(s.max_steps) + ") exhausted";
      return true;
    }
    if (s.stop_requested && s.stop_requested()) {
      rep.stopped = true;
      rep.failure = "stopped by signal";
      return true;
    }
    return false;
  }
  void chunk(long n, const char* stage) {
    sys.run(n);
    rep.steps += n;
    if (s.progress) s.progress(std::min(1.0, double(rep.steps) / double(s.max_steps)), stage);
  }
  // Servo to `target`; returns when every principal stress is within tolerance and the
  // packing is balanced, false when stopped or out of steps.
  bool servo_to(double target, bool from_gas, const char* stage) {
    for (;;) {
      if (out_of_budget()) return false;
      const double p = sys.measures().mean_stress_Pa;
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
  bool hold(const char* stage) {
    sys.set_velocity_gradient(Eigen::Matrix3d::Zero());
    const double z0 = sys.packing_measures().mechanical_coordination;
    long held = 0;
    for (;;) {
      if (out_of_budget()) return false;
      chunk(s.check_every, stage);
      held += s.check_every;
      const PackingMeasures pm = sys.packing_measures();
      if (held >= 10 * s.check_every && pm.unbalanced_force_ratio < 0.5 * s.unbalanced_tolerance) {
        // Final, undamped part of the hold (the creep test's conditions): what relaxes when
        // local damping goes (slow slip of near-limit contacts, the residual kinetic
        // energy) relaxes here, and the caller corrects σ afterwards if it moved.
        sys.set_local_damping(0.0);
        chunk(std::max<long>(s.check_every, std::lround(s.creep_interval_s / sys.time_step())), stage);
        sys.set_local_damping(s.local_damping);
        rep.Z_mechanical_change = std::abs(sys.packing_measures().mechanical_coordination - z0);
        return true;
      }
    }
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


constexpr int kCreepTests = 3;  // at most, when the stresses leave the band during one

CompressionReport compress_isotropic(System& sys, const CompressionSettings& s) {
  if (!(s.target_pressure_Pa > 0))
    throw std::invalid_argument("compress_isotropic: target_pressure_Pa must be > 0");
  if (!(s.inertial_number > 0 && s.inertial_number < 1e-3))
    throw std::invalid_argument("compress_isotropic: inertial_number must lie in (0, 1e-3) (quasi-static)");
  if (!(s.local_damping >= 0 && s.local_damping < 1))
    throw std::invalid_argument("compress_isotropic: local_damping must lie in [0, 1)");
  if (s.check_every < 1) throw std::invalid_argument("compress_isotropic: check_every must be ≥ 1");
  if (!(s.servo_gain > 0 && s.servo_gain <= 1))
    throw std::invalid_argument("compress_isotropic: servo_gain must lie in (0, 1]");
  const auto t0 = std::chrono::steady_clock::now();
  CompressionReport rep;
  Loop loop{sys, s, rep};
  const Particles& p = sys.particles();
  loop.d_mean = 2.0 * std::accumulate(p.radius.begin(), p.radius.end(), 0.0) / double(p.size());
  loop.rho = sys.materials().at(0).density_kg_m3 * sys.settings().density_scale;
  const double sim0 = sys.time();
  const long rebuilds0 = sys.neighbour_rebuilds();

  sys.set_local_damping(s.local_damping);
  const bool from_gas = sys.measures().mean_stress_Pa < 0.1 * s.target_pressure_Pa;
  bool ok = loop.servo_to(s.target_pressure_Pa, from_gas, "compress");
  if (ok && s.reload_from > 0 && s.reload_from < 1)
    ok = loop.servo_to(s.reload_from * s.target_pressure_Pa, false, "unload") &&
         loop.servo_to(s.target_pressure_Pa, false, "reload");
  for (int attempt = 1; ok; ++attempt) {
    // Hold at fixed cell until balanced; where the relaxation has moved σ off the target,
    // servo again (small corrections) and hold again.
    for (int round = 0; ok; ++round) {
      ok = loop.hold("hold");
      if (!ok) break;
      if (loop.max_error(s.target_pressure_Pa) < s.stress_tolerance) break;
      if (round == 20) { ok = false; rep.failure = "stress does not stay at the target after 20 holds"; break; }
      ok = loop.servo_to(s.target_pressure_Pa, false, "correct");
    }
    if (!ok) break;
    // Creep test: servo off, local damping off (the next stage's conditions).
    sys.set_local_damping(0.0);
    const long n = std::max<long>(1, std::lround(s.creep_interval_s / sys.time_step()));
    const double p0 = sys.measures().mean_stress_Pa;
    sys.run(n);
    rep.steps += n;
    const double p1 = sys.measures().mean_stress_Pa;
    rep.creep_tests = attempt;
    rep.creep_interval_s = double(n) * sys.time_step();
    rep.creep_relative_change = (p1 - p0) / p0;
    rep.creep_rate_Pa_per_ms = (p1 - p0) / (rep.creep_interval_s * 1e3);
    rep.creep_ok = std::abs(rep.creep_relative_change) < s.creep_tolerance;
    // A hold that ended just inside the stress band can leave it during the undamped test
    // while p′ itself holds: correct, hold and test again (a creep that fails is reported).
    if (!rep.creep_ok || loop.max_error(s.target_pressure_Pa) < s.stress_tolerance || attempt == kCreepTests) break;
    sys.set_local_damping(s.local_damping);
    loop.take_present_stress();  // the servo steers by σ after the test, not before it
    ok = loop.servo_to(s.target_pressure_Pa, false, "correct");
  }
  sys.set_local_damping(0.0);
  sys.set_velocity_gradient(Eigen::Matrix3d::Zero());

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
  rep.simulated_s = sys.time() - sim0;
  rep.neighbour_rebuilds = sys.neighbour_rebuilds() - rebuilds0;
  rep.seconds_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
