#pragma once
// Stress-controlled isotropic compression of a periodic packing to a target p′, and the
// checks that say the sample is ready (stated, measured, reported):
//   (1) stress:   every PRINCIPAL stress σ_k (eigenvalue of the symmetric σ) within
//                 `stress_tolerance` (0.5%) of p′_t; so the shear stresses and q/p′ are in
//                 the band too (q/p′ ≲ 2 × tolerance), not only the diagonal σ_kk
//   (2) balance:  mean unbalanced force ratio  mean|ΣF_i| / mean|f_c| < `unbalanced_tolerance`
//   (3) fabric:   mechanical coordination Z_m (rattlers removed) changes by < `z_tolerance`
//                 over the last hold
//   (4) no creep: with the servo off (fixed cell, local damping off, contact damping on)
//                 |Δp′|/p′ < `creep_tolerance` (0.1%) over `creep_interval_s`.
//   (1)–(3) are checked on the state after (4). Where (4) passes but σ has left the band
//   of (1) during it, the sample is corrected, held and tested again (at most 3 tests).
// Servo: per component of the symmetric velocity gradient L_ij = L_ji, with the error
// e_ij = p′_t δ_ij − σ̄_ij (normal stresses to p′_t, shear stresses to 0; the cell shears and
// becomes slightly triclinic), the smaller in magnitude of
//   L_ij = −g e_ij / (3K_aff T_w)                               (stiffness-scaled gain)
//   L_ij = −ε̇_qs · clip(e_ij/(b p′_t), −1, 1)                    (rate cap)
// with σ̄ averaged over the last window of T_w = `check_every` steps, g = `servo_gain`
// (fraction of the error closed per window at the affine stiffness), K_aff = Σ_c k_n l²/(9V)
// the affine bulk modulus of the contacts (k_n = 2E*a; an upper bound of the real one, so the
// loop under-corrects rather than overshoots and converges at any E; the shear components'
// stiffness 2G is lower still, affine 2G/3K = (2 + 3k_t/k_n)/5 ≤ 1), b = `servo_band`, and
// ε̇_qs the rate at which the inertial number I = ε̇ d̄ √(ρ/p′) equals `inertial_number` at the
// current p′ (quasi-static, I < 1e-3; GDR MiDi 2004). Strain → stress integrates, so the
// proportional law has no steady error and needs no integral term (nothing to wind up). A loose gas (p′ ≈ 0, no inertial number to
// speak of) is compressed at `gas_strain_per_step` per step, checked every 50 steps, until
// p′ reaches 5% of the target; from there on the servo rate is capped at ε̇_qs. Local (non-viscous)
// damping α absorbs the kinetic energy (Cundall & Strack 1979; Itasca PFC manual).
// Contacts that slid during loading sit at the Coulomb limit; they are taken off it the way
// a laboratory sample is — the last approach to p′_t is a reload from `reload_from` × p′_t
// (a small unload–reload, during which the normal forces grow and the tangential ones
// barely change) — then held at fixed cell until balanced.
// Density scaling is NOT used: at a given I the number of steps does not depend on it
// (steps ∝ ε d √(ρ/p′)/(I dt) and dt ∝ √ρ), so it would only add inertia error.
#include <functional>
#include <map>
#include <string>

#include "dem_core/system.hpp"

namespace graincal::dem {

struct CompressionSettings {
  double target_pressure_Pa = 1.0e5;
  double stress_tolerance = 0.005;
  double unbalanced_tolerance = 1.0e-3;
  double z_tolerance = 0.02;
  double creep_tolerance = 0.001;
  double creep_interval_s = 1.0e-3;
  double inertial_number = 2.0e-4;  // servo rate cap, quasi-static stages
  double gas_strain_per_step = 1.0e-5;
  double servo_band = 0.1;         // full rate above this relative error, proportional below
  double servo_gain = 0.5;         // fraction of the error closed per window at 3K_aff
  double local_damping = 0.7;
  double reload_from = 0.98;       // 0 or 1: no unload–reload
  long check_every = 200;          // steps between measures
  long max_steps = 2'000'000;
  std::function<bool()> stop_requested;                    // polled between chunks (every check_every steps at most)
  std::function<void(double fraction, const std::string& stage)> progress;
};

// Where a compression stands: the stage of its state machine and everything that decides
// its later steps — the servo's averaged σ, the hold's reference Z and length, the creep
// test's p′ at its start and steps done —, with the report's running values. A stop
// (stop_requested) can come at any chunk boundary of the servo, the hold, the hold's
// undamped tail and the creep test; compress_isotropic then hands back the progress with
// the System exactly at that boundary. Started again from that progress on the System
// restored from a checkpoint of that moment (same thread count), it takes the steps, and
// gives the bits and the report, of a run that was never stopped.
struct CompressionProgress {
  enum class Stage : int {
    start = 0,            // nothing done yet
    compress = 1,         // servo to p′_t (from the gas where the sample is loose)
    unload = 2,           // servo to reload_from × p′_t
    reload = 3,           // servo back to p′_t
    hold = 4,             // fixed cell, damped, until balanced
    hold_tail = 5,        // the undamped end of a hold
    correct_hold = 6,     // servo after a hold that left σ off the target
    creep_test = 7,       // servo off, no local damping
    correct_creep = 8,    // servo after a creep test that left σ off the target
  };
  Stage stage = Stage::start;
  bool from_gas = false;
  double mean_diameter_m = 0;    // d̄ of the inertial number, as summed at the start
  int attempt = 1;   // creep test number (at most 3)
  int round = 0;     // hold number within the attempt (at most 20)
  double hold_z0 = 0;            // Z_mech at the start of the hold
  long hold_steps = 0;           // steps held (damped part)
  long tail_steps = 0;           // steps of the undamped tail done
  double creep_p0_Pa = 0;        // p′ at the start of the creep test
  long creep_steps = 0;          // steps of the creep test done
  double avg_sigma_Pa[9] = {};   // servo input: σ averaged over the last window (row-major)
  // The last step's stress at the stop. A restored System recomputes measures() by a side
  // evaluation; the servo steers by the stress the running System had.
  double stress_Pa[9] = {};
  double mean_stress_Pa = 0;
  // the report so far
  long steps = 0, neighbour_rebuilds = 0;
  double seconds_wall = 0;
  double max_inertial_number = 0, bulk_modulus_Pa = 0, Z_mechanical_change = 0;
  int creep_tests = 0;
  double creep_interval_s = 0, creep_relative_change = 0, creep_rate_Pa_per_ms = 0;
  bool creep_ok = false;
};
const char* to_string(CompressionProgress::Stage stage);
// As named numbers (doubles hold the counters exactly), for a checkpoint's resume record.
std::map<std::string, double> progress_values(const CompressionProgress& progress);
// Throws std::invalid_argument naming the key that is missing or out of range.
CompressionProgress progress_from_values(const std::map<std::string, double>& values);

struct CompressionReport {
  bool converged = false, stopped = false;
  std::string failure;                // which criterion failed, when not converged
  long steps = 0;
  double seconds_wall = 0, simulated_s = 0;
  // final state
  double p_Pa = 0, q_Pa = 0, sigma_Pa[3] = {0, 0, 0};  // σ_kk: the diagonal in the cell's axes
  double shear_stress_Pa[3] = {0, 0, 0};    // σ_xy, σ_xz, σ_yz (symmetric part)
  double principal_stress_Pa[3] = {0, 0, 0};  // σ_1 ≥ σ_2 ≥ σ_3, eigenvalues of the symmetric σ
  double q_over_p = 0;                // q / p′
  double max_stress_error = 0;        // max_k |σ_k − p′_t| / p′_t over the principal σ_k
  double void_ratio = 0, solid_fraction = 0;
  double Z = 0, Z_mechanical = 0, rattler_fraction = 0, Z_mechanical_change = 0;
  double unbalanced_force_ratio = 0;
  double sliding_fraction = 0;        // engine: at the Coulomb limit in the last step
  double near_limit_fraction = 0;     // |f_t| ≥ 0.99 μ f_n (LAMMPS comparison)
  double max_inertial_number = 0;     // over the quasi-static stages
  double bulk_modulus_Pa = 0;         // affine K_aff = Σ k_n l²/(9V) of the final contacts
  double creep_relative_change = 0;   // (p′_end − p′_start)/p′_start over the interval
  double creep_rate_Pa_per_ms = 0;
  double creep_interval_s = 0;
  bool creep_ok = false;
  long neighbour_rebuilds = 0;        // of this run (each one a serial re-sort and list build)
  int creep_tests = 0;                // held and tested again (at most 3) when σ left the band
  CompressionProgress progress;       // where it stopped (stopped: hand to a restart)
};

// Runs on `system` (which keeps the compressed state, servo off, local damping off), from
// `from` (default: the beginning). When stopped, the System is left as it was at the stop
// (servo rate and damping of that moment) and the report's `progress` says where.
CompressionReport compress_isotropic(System& system, const CompressionSettings& settings,
                                     const CompressionProgress& from = {});

// Affine bulk modulus of the contact network, K = Σ_c k_n l_c² / (9V), k_n the normal law's (Hertz: 2E*a)
// tangent stiffness, l_c the branch length (isotropic strain moves contacts only normally,
// so the tangential springs do not enter). Upper bound of the relaxed K (Voigt-like).
double affine_bulk_modulus(const System& system);

// |f_t| / (μ f_n) ≥ 1 − tol for the fraction returned (tangential force k_t ξ, as the engine
// evaluates it, with ξ from the contact history and δ from the positions).
double near_coulomb_fraction(const System& system, double tolerance = 0.01);

}  // namespace graincal::dem
