#include "dem_core/gmax/strain_probe.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "dem_core/system.hpp"

namespace graincal::dem {
namespace {

struct Sample {
  double t, eq, q, lat_err;
  int ramp;
};

double slope(const std::vector<Sample>& v, int ramp, double skip) {
  std::vector<const Sample*> r;
  for (const auto& s : v)
    if (s.ramp == ramp) r.push_back(&s);
  const std::size_t start = std::size_t(skip * double(r.size()));
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  std::size_t n = 0;
  for (std::size_t i = start; i < r.size(); ++i, ++n) {
    sx += r[i]->eq; sy += r[i]->q; sxx += r[i]->eq * r[i]->eq; sxy += r[i]->eq * r[i]->q;
  }
  const double d = double(n) * sxx - sx * sx;
  return n > 2 && d > 0 ? (double(n) * sxy - sx * sy) / d : NAN;
}

// One run: ramp axial strain at ±rate (or 0 for the control) with the lateral servo.
std::vector<Sample> run_probe(System& sys, const StrainProbeSettings& s, double rate_sign_first,
                              bool control, std::size_t* max_sliding, bool* stopped) {
  const int ax = s.axial, l1 = (ax + 1) % 3, l2 = (ax + 2) % 3;
  const double dt = sys.time_step();
  const double T = double(s.steps_per_ramp) * dt;
  const double rate = s.axial_strain / T;
  const ContactNetwork net = contact_network(sys);
  double A = 0;
  for (const auto& c : net.contacts) A += c.kn * c.l.squaredNorm();
  const double M = A / (5.0 * net.volume_m3);
  const double tau = s.servo_time_fraction * T, tau_i = 4.0 * tau;
  const Eigen::Matrix3d sig0 = sys.measures().stress_Pa;
  const Eigen::Matrix3d h0 = sys.cell().h;
  double integ[2] = {0, 0};
  std::vector<Sample> out;
  const long chunks = s.steps_per_ramp / s.servo_every;
  const double chunk_dt = double(s.servo_every) * dt;
  for (int ramp = 0; ramp < 2; ++ramp) {
    const double La = control ? 0.0 : -rate * (ramp == 0 ? rate_sign_first : -rate_sign_first);
    for (long c = 0; c < chunks; ++c) {
      const Eigen::Matrix3d& sg = sys.measures().stress_Pa;
      Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
      L(ax, ax) = La;
      const int lat[2] = {l1, l2};
      for (int k = 0; k < 2; ++k) {
        const double e = (sg(lat[k], lat[k]) - sig0(lat[k], lat[k])) / (M * tau);
        integ[k] += e * chunk_dt / tau_i;
        L(lat[k], lat[k]) = e + integ[k];
      }
      sys.set_velocity_gradient(L);
      sys.run(s.servo_every);
      const Eigen::Matrix3d& sn = sys.measures().stress_Pa;
      const Eigen::Matrix3d& h = sys.cell().h;
      double eps[3];
      for (int k = 0; k < 3; ++k) eps[k] = -(h(k, k) / h0(k, k) - 1.0);
      Sample smp;
      smp.t = sys.time();
      smp.eq = (2.0 / 3.0) * (eps[ax] - 0.5 * (eps[l1] + eps[l2]));
      smp.q = sn(ax, ax) - 0.5 * (sn(l1, l1) + sn(l2, l2));
      smp.lat_err = std::max(std::abs(sn(l1, l1) - sig0(l1, l1)), std::abs(sn(l2, l2) - sig0(l2, l2)));
      smp.ramp = ramp;
      out.push_back(smp);
      *max_sliding = std::max(*max_sliding, sys.measures().sliding_contacts);
      if (s.stop_requested && c % 50 == 0 && s.stop_requested()) { *stopped = true; return out; }
      if (s.progress && c % 100 == 0)
        s.progress((double(ramp) + double(c) / double(chunks)) / 2.0,
                   control ? "control (no strain)" : (ramp == 0 ? "load" : "unload"));
    }
  }
  sys.set_velocity_gradient(Eigen::Matrix3d::Zero());
  return out;
}

}  // namespace

StrainProbeResult strain_probe(const formats::DemState& state_in, const StrainProbeSettings& s) {
  if (!(s.axial_strain > 0 && s.axial_strain < 1e-3))
    throw std::invalid_argument("strain_probe: axial_strain must lie in (0, 1e-3) (small strain)");
  if (s.steps_per_ramp < 10 * s.servo_every || s.servo_every < 1)
    throw std::invalid_argument("strain_probe: steps_per_ramp must be ≥ 10 × servo_every ≥ 10");
  if (s.axial < 0 || s.axial > 2) throw std::invalid_argument("strain_probe: axial must be 0, 1 or 2");
  const auto t0 = std::chrono::steady_clock::now();
  formats::DemState st = state_in;
  if (s.stick) {
    st.run["mu"] = 1.0e12;
    for (double& m : st.mu) m = 1.0e12;
  }
  for (double& v : st.velocity_m_s) v = 0.0;
  for (double& w : st.spin_rad_s) w = 0.0;
  for (double& l : st.strain_rate_1_s) l = 0.0;
  StrainProbeResult res;
  bool stopped = false;
  std::vector<Sample> probe, control;
  {
    System sys = system_from_state(st, s.threads);
    sys.set_local_damping(0.0);
    res.p_Pa = sys.measures().mean_stress_Pa;
    const Eigen::Matrix3d& sg = sys.measures().stress_Pa;
    const int ax = s.axial;
    res.q0_Pa = sg(ax, ax) - 0.5 * (sg((ax + 1) % 3, (ax + 1) % 3) + sg((ax + 2) % 3, (ax + 2) % 3));
    probe = run_probe(sys, s, 1.0, false, &res.max_sliding_contacts, &stopped);
    res.steps += sys.steps_done();
  }
  if (!stopped && s.control_run) {
    System sys = system_from_state(st, s.threads);
    sys.set_local_damping(0.0);
    std::size_t dummy = 0;
    control = run_probe(sys, s, 1.0, true, &dummy, &stopped);
    res.steps += sys.steps_done();
  }
  if (stopped) {
    res.note = "stopped by signal";
    return res;
  }
  if (!control.empty()) {
    const double q0 = control.front().q;
    for (std::size_t i = 0; i < probe.size() && i < control.size(); ++i) probe[i].q -= control[i].q - q0;
    const double T = control.back().t - control.front().t;
    res.drift_q_Pa_per_s = T > 0 ? (control.back().q - control.front().q) / T : 0.0;
  }
  res.G_load_Pa = slope(probe, 0, s.fit_skip_fraction) / 3.0;
  res.G_unload_Pa = slope(probe, 1, s.fit_skip_fraction) / 3.0;
  res.G_Pa = 0.5 * (res.G_load_Pa + res.G_unload_Pa);
  // servo quality over the fitted parts
  std::size_t per = probe.size() / 2;
  for (std::size_t i = 0; i < probe.size(); ++i) {
    const std::size_t in_ramp = i % std::max<std::size_t>(per, 1);
    if (double(in_ramp) >= s.fit_skip_fraction * double(per))
      res.max_lateral_error_Pa = std::max(res.max_lateral_error_Pa, probe[i].lat_err);
    res.max_shear_strain = std::max(res.max_shear_strain, probe[i].eq);
    res.eps_q.push_back(probe[i].eq);
    res.q_Pa.push_back(probe[i].q);
    res.ramp.push_back(probe[i].ramp);
  }
  res.valid = std::isfinite(res.G_Pa) && res.G_load_Pa > 0 && res.G_unload_Pa > 0;
  if (!res.valid) res.note = "no positive slope: the sample does not resist shear at this strain (mechanism or creep)";
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace graincal::dem
