#pragma once
// A prepared sample under other contact settings: the normal law, E or μ of a state are
// changed in place so that the sample can be re-equilibrated at the same p′ with them.
// This is what the seed does before shearing at a new μ (the fabric is prepared once, then
// re-equilibrated), and what the pipeline does to put a calibrated contact law, or a draw of
// E and μ, into an existing packing. The positions and the tangential history are kept;
// forces are recomputed from them on the first step (the exact-restart arrays, which hold
// the previous law's forces, are dropped when the law or E changes), and the time step is
// recomputed from the new E (Rayleigh, dem_core/integrate/timestep.hpp).
#include <optional>
#include <vector>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/contact/normal_law_settings.hpp"

namespace graincal::dem {

struct ContactChange {
  std::optional<NormalLawSettings> normal_law;  // nullopt: unchanged
  std::optional<double> E_Pa;                   // every particle; nullopt: unchanged
  std::optional<double> mu;                     // every particle; nullopt: unchanged
};

// Throws std::invalid_argument naming the setting that is out of range.
void apply_contact_change(formats::DemState& state, const ContactChange& change);

}  // namespace graincal::dem
