// Presets that resemble the LBS bench logs in tests/data/bench: 2 Hz, the normal arm
// at 0.01 µm/s touching after 2 µm, 10 N; shear at 0.1 µm/s over 40 µm legs; noise and
// resolution like the bench's (0.02 N, 0.01 µm). The struct defaults already are LBS-N01.
#include <cstdio>

#include "lib/apparatus/virtual_apparatus.hpp"

namespace graincal::apparatus {

Config lbs_normal_test(std::uint64_t seed) {
  Config c;
  c.test = TestKind::normal;
  c.pair.specimen = "VA-N01";
  c.seed = seed;
  return c;
}

Config lbs_tangential_test(double normal_force_N, std::uint64_t seed) {
  Config c;
  c.test = TestKind::tangential;
  char name[32];
  std::snprintf(name, sizeof name, "VA-T%02.0f", normal_force_N);
  c.pair.specimen = name;
  c.tangential.normal_force_N = normal_force_N;
  c.tangential.legs_m = normal_force_N >= 10.0 ? std::vector<double>{40e-6, 0.0} : std::vector<double>{40e-6};
  c.seed = seed;
  return c;
}

Config clean_hertz_test(std::uint64_t seed) {
  Config c = lbs_normal_test(seed);
  c.pair.specimen = "VA-CLEAN";
  c.grain.plastic_offset_m = 0.0;
  c.noise = Noise{0.0, 0.0, 0.0, 0.0, 0.0};
  return c;
}

}  // namespace graincal::apparatus
