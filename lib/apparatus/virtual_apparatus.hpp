#pragma once
// The virtual apparatus: simulates an inter-particle apparatus run from a Config and
// returns the log a real bench would write, the truth behind it and each row's phase.
//
// The arm is displacement controlled while it approaches, loads and unloads, and force
// controlled while it holds (and, for the normal arm, during shearing). Readings:
//   measured displacement = contact displacement + C·F + drift·t (+ noise, quantised)
//   measured force        = contact force (+ sled friction, baseline, ripple, noise, quantised)
// Under displacement control the contact force solves  arm = x_c(F) + C·F  (bisection).
//
// Normal contact (lib/apparatus/asperity_layer.hpp): an asperity layer in series with
// Hertz, x_c(F) = x0 + δ0(1 − e^{−F_max/F_c}) + δ_H(F) + creep + steps, where F_max is
// the largest force the contact has carried (crushing is permanent, so unloading and
// reloading below F_max follow Hertz from the offset contact).
// Tangential contact (lib/apparatus/masing_memory.hpp): Mindlin–Deresiewicz at the
// current N with Masing's rules on reversal and the Coulomb limit μN, δ_slip =
// slip_factor·3μN/(16G*a) (real grains: slip_factor ≈ 5, i.e. k_t0 ≈ 0.2·8G*a).
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "data_formats/apparatus_config/virtual_apparatus_config.hpp"
#include "data_formats/log/apparatus_log.hpp"

namespace graincal::apparatus {

// What really happened at the contact, per row, before effects, noise and quantisation.
struct TrueSignals {
  std::vector<double> normal_contact_disp_m;      // x_c: arm position minus C_n·F
  std::vector<double> normal_force_N;             // contact force
  std::vector<double> tangential_contact_disp_m;  // s: tangential arm minus C_t·T
  std::vector<double> tangential_force_N;         // contact force (no sled friction)
  std::vector<double> normal_arm_m;               // arm position (= measured without drift/noise)
  std::vector<double> tangential_arm_m;
};

struct VirtualRun {
  ApparatusLog log;                    // SI; metadata like a bench log, NOT the effects
  nlohmann::json truth;                // declared values + every effect + derived values
  std::vector<PhaseKind> true_phase;   // one per row: approach/load/hold/unload/shear
  std::vector<int> true_direction;     // one per row: shear legs ±1 (sense of the first leg), else 0
  TrueSignals signals;
};

VirtualRun simulate_apparatus(const Config& config);

// Contiguous phase ranges of a per-row labelling (e.g. to fill ApparatusLog::phases).
std::vector<Phase> phase_ranges(const std::vector<PhaseKind>& kinds, const std::vector<int>& directions);

// Derived contact values of a Config (what truth.json reports).
double slip_displacement_m(const Config& config, double normal_force_N);  // δ_slip at N
double initial_tangential_stiffness_N_per_m(const Config& config, double normal_force_N);  // 3μN/(2δ_slip)

// Presets that resemble tests/data/bench (LBS quartz, 2 Hz, 0.01 µm/s, contact after
// 2 µm, 10 N), with bench-like noise and resolution and no apparatus effects.
Config lbs_normal_test(std::uint64_t seed = 1);
Config lbs_tangential_test(double normal_force_N, std::uint64_t seed = 1);  // legs: +40 µm (and back to 0 at ≥ 10 N)
// A noiseless, unquantised, offset-free normal test for closed-form checks.
Config clean_hertz_test(std::uint64_t seed = 1);

}  // namespace graincal::apparatus
