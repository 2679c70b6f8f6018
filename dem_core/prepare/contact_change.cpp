#include "dem_core/prepare/contact_change.hpp"

#include "dem_core/prepare/system_state.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace graincal::dem {

void apply_contact_change(formats::DemState& st, const ContactChange& c) {
  bool forces_stale = false;
  if (c.normal_law) {
    write_normal_law(st, *c.normal_law);
    forces_stale = true;
  }
  if (c.E_Pa) {
    if (!(*c.E_Pa > 0 && std::isfinite(*c.E_Pa)))
      throw std::invalid_argument("contact change: E_Pa must be > 0 and finite, got " + std::to_string(*c.E_Pa));
    st.run["E_Pa"] = *c.E_Pa;
    for (double& e : st.E_Pa) e = *c.E_Pa;
    st.dt_s = 0.0;  // the engine takes its safety factor × the Rayleigh step of the new E
    forces_stale = true;
  }
  if (c.mu) {
    if (!(*c.mu >= 0 && std::isfinite(*c.mu)))
      throw std::invalid_argument("contact change: mu must be >= 0 and finite, got " + std::to_string(*c.mu));
    st.run["mu"] = *c.mu;
    for (double& m : st.mu) m = *c.mu;
  }
  if (forces_stale) {
    // without force_N the state is rebuilt from positions and history (system_state.cpp)
    st.extra_arrays.erase("force_N");
    st.extra_arrays.erase("torque_N_m");
  }
}

}  // namespace graincal::dem
