#pragma once
// Rattlers written out from their definition, for tests that sum over the load-bearing
// contacts themselves (a reference independent of dem_core/gmax/contact_network.cpp).
#include <vector>

#include "dem_core/gmax/contact_network.hpp"

namespace graincal::test {

// Particles that are not rattlers: iterated removal of those with fewer than 3 contacts
// among the rest (contact_network.hpp's rule, with tangential springs).
inline std::vector<bool> non_rattlers(const dem::ContactNetwork& net) {
  std::vector<bool> keep(net.particles, true);
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<int> z(net.particles, 0);
    for (const auto& c : net.contacts)
      if (keep[c.a] && keep[c.b]) { ++z[c.a]; ++z[c.b]; }
    for (std::size_t i = 0; i < net.particles; ++i)
      if (keep[i] && z[i] < 3) { keep[i] = false; changed = true; }
  }
  return keep;
}

}  // namespace graincal::test
