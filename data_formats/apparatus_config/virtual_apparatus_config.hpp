#pragma once
// The settings of one virtual-apparatus run, as plain data (SI units, names carry units).
// Filled by presets (lib/apparatus/virtual_apparatus.hpp) or read from a CONFIG.toml
// (data_formats/apparatus_config/apparatus_config_toml.hpp); simulated by
// graincal::apparatus::simulate_apparatus(). Every field's TOML key is its dotted path
// here ("grain.mu", "effects.normal_compliance_m_per_N"), so validate() names the key.
//
// The apparatus effects are what a real bench does to the record and the log does NOT
// declare; every one is off (0) by default. The disturbances are things no effect
// models, for testing that diagnosis says "none of my effects explains this".
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "data_formats/log/apparatus_log.hpp"

namespace graincal::apparatus {

// Thrown by validate(): `key` is the dotted TOML key of the offending field.
struct ConfigError : std::invalid_argument {
  ConfigError(std::string key_, const std::string& message)
      : std::invalid_argument(key_ + ": " + message), key(std::move(key_)) {}
  std::string key;
};

struct GrainPair {
  double E_Pa = 62e9;          // Young's modulus of both grains
  double poisson = 0.12;
  double radius1_m = 0.72e-3;
  double radius2_m = 0.81e-3;
  std::string specimen = "VA-01";
  std::string material = "quartz";
};

// Normal test (and the normal part of a combined test). The arm is displacement
// controlled: it starts approach_m above the contact point and moves at rate_m_per_s.
struct NormalProtocol {
  double approach_m = 2.0e-6;              // arm travel from start to first touch
  double rate_m_per_s = 0.01e-6;           // loading rate of the arm
  double unload_rate_m_per_s = 0.01e-6;    // unloading rate of the arm
  double max_force_N = 10.0;               // loading stops at the first sample at/above it
  double hold_top_s = 0.0;                 // force-controlled hold at max_force_N
  int cycles = 1;
  double cycle_unload_force_N = 0.5;       // between cycles, unload down to this force...
  double hold_bottom_s = 0.0;              // ...and hold it (force control) this long
  double retract_past_separation_m = 0.8e-6;  // last unloading goes on this far past F = 0
  // Stepped loading: on its way to max_force_N the first loading pauses at each of these
  // forces (ascending, below max_force_N) for a force-controlled hold of step_hold_s.
  std::vector<double> step_forces_N = {};
  double step_hold_s = 0.0;
};

// Tangential test (and the shear part of a combined test): the normal arm holds
// normal_force_N (force control), the tangential arm is displacement controlled.
struct TangentialProtocol {
  double normal_force_N = 2.0;
  double shear_rate_m_per_s = 0.1e-6;
  std::vector<double> legs_m = {40e-6};    // arm targets in turn; {40e-6, 0} reverses once
  double hold_before_shear_s = 0.0;
};

// What the grains themselves do.
struct GrainPhysics {
  double plastic_offset_m = 0.45e-6;       // δ0: full extent of the asperity layer
  double asperity_crush_force_N = 0.25;    // F_c: layer compression δ0(1 − e^{−F/F_c})
  double mu = 0.21;                        // Coulomb friction between the grains
  double slip_factor = 5.0;                // δ_slip = slip_factor × 3μN/(16 G* a)
};

enum class CreepLaw { none, logarithmic, kelvin };
const char* to_string(CreepLaw law);

// Apparatus effects (undeclared in the log); 0 = off.
struct ApparatusEffects {
  double normal_compliance_m_per_N = 0.0;      // frame in series: measured − contact = C F
  double tangential_compliance_m_per_N = 0.0;
  double normal_drift_m_per_s = 0.0;           // displacement sensor drift, from t = 0
  double tangential_drift_m_per_s = 0.0;
  double normal_force_baseline_N = 0.0;        // load-cell zero offset
  double tangential_force_baseline_N = 0.0;
  double sled_friction_N = 0.0;                // ±, with the sign of the shear direction
  double servo_wobble_amplitude_N = 0.0;       // held normal force: A sin(2π f t)
  double servo_wobble_frequency_Hz = 0.0;
  double slip_hardening_per_m = 0.0;           // dμ/ds per metre of full sliding
  CreepLaw creep_law = CreepLaw::none;         // contact creep during force-held holds:
  double creep_amplitude_m = 0.0;              //   log: A ln(1 + t/τ); kelvin: A(1 − e^{−t/τ})
  double creep_time_s = 10.0;                  //   τ
};

// Disturbances that no effect models.
struct Disturbances {
  double ripple_amplitude_N = 0.0;             // A sin(2π t / period) on the active arm's force
  double ripple_period_s = 0.0;
  double step_m = 0.0;                         // an asperity breaks: the normal contact takes
  std::optional<double> step_at_force_N;       //   step_m more plastic offset, once, at the
  std::optional<double> step_at_time_s;        //   first sample at/above this force or time
  // Pop-ins: at the first loading sample at/above each force the contact gives way by
  // popin_m at constant load (the arm follows, as a load-controlled indenter's does).
  double popin_m = 0.0;
  std::vector<double> popin_at_force_N = {};
};

// How the record is written, apart from the sensors: things real exports do that the
// bench's logs do not (all off by default). Applied to the finished log; the per-row
// truth follows the rows that are kept.
struct Recording {
  std::optional<double> start_at_force_N;      // the record begins at the first sample whose contact
                                               //   force is at/above it: no approach, already in contact
  double normal_disp_sign = 1.0;               // -1: the displacement column falls as the load rises
  bool time_restarts_each_phase = false;       // time restarts from 0 at the start of every phase
  bool disp_zero_before_contact = false;       // an indentation column: 0 before the contact point,
                                               //   displacement past it after
};

struct Noise {
  double force_sigma_N = 0.004;          // Gaussian, on each load-cell reading
  double disp_sigma_m = 3.5e-9;          // Gaussian, on each displacement reading
  double held_force_sigma_N = 0.01;      // servo error of a force-controlled hold (a real force)
  double force_resolution_N = 0.02;      // readings are multiples of it (0: no quantisation)
  double disp_resolution_m = 0.01e-6;
};

struct Config {
  TestKind test = TestKind::normal;
  GrainPair pair;
  NormalProtocol normal;
  TangentialProtocol tangential;
  GrainPhysics grain;
  ApparatusEffects effects;
  Disturbances disturbances;
  Noise noise;
  Recording recording;
  double sample_rate_Hz = 2.0;
  std::uint64_t seed = 1;
  double max_duration_s = 1e6;           // guard against a protocol that never ends
};

// Throws ConfigError naming the dotted key of the first field that is not physical.
void validate(const Config& config);

}  // namespace graincal::apparatus
