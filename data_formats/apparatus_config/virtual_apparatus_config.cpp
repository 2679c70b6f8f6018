#include "data_formats/apparatus_config/virtual_apparatus_config.hpp"

#include <cmath>
#include <sstream>

namespace graincal::apparatus {

const char* to_string(CreepLaw law) {
  switch (law) {
    case CreepLaw::none: return "none";
    case CreepLaw::logarithmic: return "logarithmic";
    case CreepLaw::kelvin: return "kelvin";
  }
  return "?";
}

namespace {

std::string show(double v) {
  std::ostringstream out;
  out.precision(6);
  out << v;
  return out.str();
}

void finite(const char* key, double v) {
  if (!std::isfinite(v)) throw ConfigError(key, "must be a finite number, got " + show(v));
}
void positive(const char* key, double v) {
  finite(key, v);
  if (!(v > 0)) throw ConfigError(key, "must be > 0, got " + show(v));
}
void non_negative(const char* key, double v) {
  finite(key, v);
  if (!(v >= 0)) throw ConfigError(key, "must be >= 0, got " + show(v));
}

}  // namespace

void validate(const Config& c) {
  positive("pair.E_Pa", c.pair.E_Pa);
  finite("pair.poisson", c.pair.poisson);
  if (!(c.pair.poisson > -1.0 && c.pair.poisson < 0.5))
    throw ConfigError("pair.poisson", "must lie in (-1, 0.5), got " + show(c.pair.poisson));
  positive("pair.radius1_m", c.pair.radius1_m);
  positive("pair.radius2_m", c.pair.radius2_m);
  if (c.pair.radius1_m > 0.05 || c.pair.radius2_m > 0.05)
    throw ConfigError(c.pair.radius1_m > 0.05 ? "pair.radius1_m" : "pair.radius2_m",
                      "is a radius in metres; grains of 0.8-5 mm have radii below 0.05 m");
  if (c.pair.specimen.empty()) throw ConfigError("pair.specimen", "must not be empty");

  positive("sample_rate_Hz", c.sample_rate_Hz);
  positive("max_duration_s", c.max_duration_s);

  const bool normal_part = c.test != TestKind::tangential;
  const bool shear_part = c.test != TestKind::normal;
  if (normal_part) {
    non_negative("normal.approach_m", c.normal.approach_m);
    positive("normal.rate_m_per_s", c.normal.rate_m_per_s);
    positive("normal.unload_rate_m_per_s", c.normal.unload_rate_m_per_s);
    non_negative("normal.hold_top_s", c.normal.hold_top_s);
    non_negative("normal.hold_bottom_s", c.normal.hold_bottom_s);
    non_negative("normal.retract_past_separation_m", c.normal.retract_past_separation_m);
    if (c.test == TestKind::normal) {
      positive("normal.max_force_N", c.normal.max_force_N);
      if (c.normal.cycles < 1) throw ConfigError("normal.cycles", "must be >= 1, got " + std::to_string(c.normal.cycles));
      non_negative("normal.cycle_unload_force_N", c.normal.cycle_unload_force_N);
      if (c.normal.cycles > 1 && !(c.normal.cycle_unload_force_N < c.normal.max_force_N))
        throw ConfigError("normal.cycle_unload_force_N", "must be below normal.max_force_N (" +
                                                             show(c.normal.max_force_N) + " N), got " +
                                                             show(c.normal.cycle_unload_force_N));
      double previous_step = 0.0;
      for (const double f : c.normal.step_forces_N) {
        positive("normal.step_forces_N", f);
        if (!(f > previous_step) || !(f < c.normal.max_force_N))
          throw ConfigError("normal.step_forces_N", "must rise and stay below normal.max_force_N (" +
                                                        show(c.normal.max_force_N) + " N), got " + show(f) + " N");
        previous_step = f;
      }
      non_negative("normal.step_hold_s", c.normal.step_hold_s);
      if (!c.normal.step_forces_N.empty() && !(c.normal.step_hold_s > 0))
        throw ConfigError("normal.step_hold_s", "must be > 0 when normal.step_forces_N is set");
    }
  }
  if (shear_part) {
    positive("tangential.normal_force_N", c.tangential.normal_force_N);
    positive("tangential.shear_rate_m_per_s", c.tangential.shear_rate_m_per_s);
    non_negative("tangential.hold_before_shear_s", c.tangential.hold_before_shear_s);
    if (c.tangential.legs_m.empty()) throw ConfigError("tangential.legs_m", "needs at least one leg target");
    double previous = 0.0;
    for (std::size_t i = 0; i < c.tangential.legs_m.size(); ++i) {
      finite("tangential.legs_m", c.tangential.legs_m[i]);
      if (c.tangential.legs_m[i] == previous)
        throw ConfigError("tangential.legs_m", "leg " + std::to_string(i + 1) + " goes nowhere (target " +
                                                   show(previous) + " m again)");
      previous = c.tangential.legs_m[i];
    }
    if (!(c.tangential.legs_m[0] > 0))
      throw ConfigError("tangential.legs_m", "the first leg must go to a positive target (the log's "
                                             "tangential axis is positive in the first leg's direction)");
    if (std::abs(c.effects.servo_wobble_amplitude_N) >= c.tangential.normal_force_N)
      throw ConfigError("effects.servo_wobble_amplitude_N", "must be smaller than tangential.normal_force_N");
  }

  non_negative("grain.plastic_offset_m", c.grain.plastic_offset_m);
  positive("grain.asperity_crush_force_N", c.grain.asperity_crush_force_N);
  positive("grain.mu", c.grain.mu);
  positive("grain.slip_factor", c.grain.slip_factor);

  const ApparatusEffects& e = c.effects;
  non_negative("effects.normal_compliance_m_per_N", e.normal_compliance_m_per_N);
  non_negative("effects.tangential_compliance_m_per_N", e.tangential_compliance_m_per_N);
  finite("effects.normal_drift_m_per_s", e.normal_drift_m_per_s);
  finite("effects.tangential_drift_m_per_s", e.tangential_drift_m_per_s);
  finite("effects.normal_force_baseline_N", e.normal_force_baseline_N);
  finite("effects.tangential_force_baseline_N", e.tangential_force_baseline_N);
  non_negative("effects.sled_friction_N", e.sled_friction_N);
  non_negative("effects.servo_wobble_amplitude_N", e.servo_wobble_amplitude_N);
  non_negative("effects.servo_wobble_frequency_Hz", e.servo_wobble_frequency_Hz);
  if (e.servo_wobble_amplitude_N > 0 && !(e.servo_wobble_frequency_Hz > 0))
    throw ConfigError("effects.servo_wobble_frequency_Hz", "must be > 0 when effects.servo_wobble_amplitude_N is set");
  finite("effects.slip_hardening_per_m", e.slip_hardening_per_m);
  non_negative("effects.creep_amplitude_m", e.creep_amplitude_m);
  positive("effects.creep_time_s", e.creep_time_s);

  const Disturbances& d = c.disturbances;
  non_negative("disturbances.ripple_amplitude_N", d.ripple_amplitude_N);
  non_negative("disturbances.ripple_period_s", d.ripple_period_s);
  if (d.ripple_amplitude_N > 0 && !(d.ripple_period_s > 0))
    throw ConfigError("disturbances.ripple_period_s", "must be > 0 when disturbances.ripple_amplitude_N is set");
  non_negative("disturbances.step_m", d.step_m);
  if (d.step_at_force_N) non_negative("disturbances.step_at_force_N", *d.step_at_force_N);
  if (d.step_at_time_s) non_negative("disturbances.step_at_time_s", *d.step_at_time_s);
  if (d.step_m > 0 && !d.step_at_force_N && !d.step_at_time_s)
    throw ConfigError("disturbances.step_m", "needs disturbances.step_at_force_N or disturbances.step_at_time_s");

  non_negative("disturbances.popin_m", d.popin_m);
  for (const double f : d.popin_at_force_N) positive("disturbances.popin_at_force_N", f);
  if (d.popin_m > 0 && d.popin_at_force_N.empty())
    throw ConfigError("disturbances.popin_m", "needs disturbances.popin_at_force_N (the loads of the pop-ins)");

  const Recording& rec = c.recording;
  if (rec.start_at_force_N) {
    positive("recording.start_at_force_N", *rec.start_at_force_N);
    if (c.test == TestKind::normal && !(*rec.start_at_force_N < c.normal.max_force_N))
      throw ConfigError("recording.start_at_force_N", "must be below normal.max_force_N (" +
                                                          show(c.normal.max_force_N) + " N)");
  }
  if (rec.normal_disp_sign != 1.0 && rec.normal_disp_sign != -1.0)
    throw ConfigError("recording.normal_disp_sign", "must be 1 or -1, got " + show(rec.normal_disp_sign));

  non_negative("noise.force_sigma_N", c.noise.force_sigma_N);
  non_negative("noise.disp_sigma_m", c.noise.disp_sigma_m);
  non_negative("noise.held_force_sigma_N", c.noise.held_force_sigma_N);
  non_negative("noise.force_resolution_N", c.noise.force_resolution_N);
  non_negative("noise.disp_resolution_m", c.noise.disp_resolution_m);
}

}  // namespace graincal::apparatus
