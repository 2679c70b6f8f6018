#pragma once
// Between the engine and its file: a System as a formats::DemState (plain arrays, particles
// in stable-id order) and back. The engine settings that a continuation needs (time step,
// skin, damping, density scale) travel in DemState::run, the materials as run scalars when
// there is one material or as per-particle arrays when there are several. Restoring builds
// a System with the same settings and hands it the contact history.
// Lives beside prepare/ because prepare is its first user; the checkpoint of a long run
// (StopSignal → write → exit 130/143) uses the same pair of functions.
#include "data_formats/state/dem_state.hpp"
#include "dem_core/system.hpp"

namespace graincal::dem {

// base_step/base_time_s: what the System's own counters start from (a restarted System
// counts from zero; the file keeps counting).
formats::DemState to_state(const System& system, std::uint64_t base_step = 0,
                           double base_time_s = 0.0);
// A checkpoint that a restart continues bit-identically (same thread count): to_state
// stores, beyond positions/velocities/history, the forces and torques of the last step,
// the storage order, and the neighbour list with the displacement since its build
// (extra_arrays force_N, torque_N_m, storage_order_id, list_begin, list_j, list_image,
// list_displacement_m, list_h_at_rebuild_m). The running System is NOT perturbed: a run
// that writes checkpoints gives the same bits as one that does not.
formats::DemState checkpoint_state(System& system, std::uint64_t base_step = 0,
                                   double base_time_s = 0.0);
// threads: 0 keeps the thread count stored in the state's settings. A state with the
// exact-restart arrays is restored through System::restore; an older one is rebuilt from
// its positions (continues to round-off, not bit for bit).
System system_from_state(const formats::DemState& state, int threads = 0);

// The normal law in a state file: text "normal_law" = its registry name, its parameters as
// run scalars under their spec names (the keys of the other laws removed). A state without
// "normal_law" is smooth Hertz (older files). Read errors name the missing key.
void write_normal_law(formats::DemState& state, const NormalLawSettings& law);
NormalLawSettings read_normal_law(const formats::DemState& state);

}  // namespace graincal::dem
