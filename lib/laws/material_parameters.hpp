#pragma once
// The grain material's elastic constants, specified once: every normal law takes E (its E*
// per pair from lib/laws/contact_geometry.hpp) and ν; the parameter file, the DEM settings
// and the law rows check against these two specs and take their defaults from here.
// Bounds: 0.1 GPa (soft polymer beads) to 2 TPa (above diamond's 1.05 TPa); ν in (−1, 0.5),
// the range of a stable isotropic solid (Johnson 1985 §2.1). Default E 62 GPa, ν 0.12: quartz
// sand grains, the virtual apparatus's default grain (data_formats/apparatus_config).
#include "lib/laws/parameter.hpp"

namespace graincal::laws {

inline constexpr ParameterSpec kYoungModulus{
    .name = "E_Pa",
    .unit = "Pa",
    .lower = 1e8,
    .upper = 2e12,
    .scale = 1e9,
    .meaning = "Young's modulus of both grains (Hertz 1882; E* via Johnson 1985 §4.2)",
    .default_value = 62e9,
};

inline constexpr ParameterSpec kPoissonRatio{
    .name = "poisson",
    .unit = "1",
    .lower = -1.0,
    .upper = 0.5,
    .scale = 0.1,
    .meaning = "Poisson's ratio of both grains (stable isotropic solid: -1 < nu < 0.5; Johnson 1985 §2.1)",
    .lower_open = true,
    .upper_open = true,
    .default_value = 0.12,
};

}  // namespace graincal::laws
