#pragma once
// Small-strain stiffness by a strain probe, as a drained triaxial test does it: from a state
// equilibrated at p′, the axial strain is ramped (cell velocity gradient L, so the
// tangential springs load with the affine field) while a servo holds the two lateral
// stresses at their initial values; then the ramp is reversed (load–unload pair), and a
// control run of the same length with no axial strain (servo on) measures the drift of q,
// which is subtracted step by step. With ε_q = (2/3)(ε_a − ε_r) and q = σ_a − σ_r,
//   G = dq / (3 dε_q)
// from least-squares slopes over each ramp (the first `fit_skip_fraction` of a ramp, the
// start-up transient of the dynamic response and of the servo, is left out). A viscous
// offset proportional to the constant rate shifts q but not its slope.
// Servo (per lateral axis k, every `servo_every` steps): L_kk = (σ_kk − σ_k0)/(M τ) + I-term,
// M = (1/5V) Σ k_n |l|² (the affine constrained modulus: an upper bound, so the loop is
// never over-driven), τ = `servo_time_fraction` × ramp duration.
// --stick: μ → ∞ at every contact (no sliding), for the comparison with the linear response.
// Reference for the test: Kuwano & Jardine (2002) Géotechnique 52, 727 (G from small
// drained triaxial cycles, the elastic range below ~1e-5 strain).
#include <functional>
#include <string>
#include <vector>

#include "data_formats/state/dem_state.hpp"

namespace graincal::dem {

struct StrainProbeSettings {
  double axial_strain = 1.0e-6;      // ramp amplitude, compression positive
  long steps_per_ramp = 10000;
  int axial = 2;                     // z
  bool stick = false;                // μ → ∞
  bool control_run = true;           // subtract the no-strain drift
  double servo_time_fraction = 0.05;
  long servo_every = 10;             // steps between servo updates and samples
  double fit_skip_fraction = 0.3;
  int threads = 1;
  std::function<bool()> stop_requested;
  std::function<void(double fraction, const std::string& stage)> progress;
};

struct StrainProbeResult {
  bool valid = false;
  std::string note;
  double G_load_Pa = 0, G_unload_Pa = 0;
  double G_Pa = 0;                   // mean of load and unload slopes
  double p_Pa = 0, q0_Pa = 0;        // at the start
  double max_shear_strain = 0;       // max ε_q reached
  double drift_q_Pa_per_s = 0;       // from the control run (mean slope)
  double max_lateral_error_Pa = 0;   // servo, after the skipped start of each ramp
  std::size_t max_sliding_contacts = 0;
  long steps = 0;
  double seconds = 0;
  // the drift-corrected record (for the q–ε_q plot): ramp 0 load, 1 unload
  std::vector<double> eps_q, q_Pa;
  std::vector<int> ramp;
};

StrainProbeResult strain_probe(const formats::DemState& state, const StrainProbeSettings& s = {});

}  // namespace graincal::dem
