// The rough-surface Hertz law: limits, consistency of force and stiffness, registry row.
#include <gtest/gtest.h>

#include <cmath>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/registry.hpp"
#include "lib/laws/rough_hertz.hpp"

using namespace graincal;
using namespace graincal::laws;

namespace {
const double E = 62e9, nu = 0.12, R = 0.38e-3;
const double Es = effective_modulus(E, nu);
}  // namespace

TEST(PipelineRoughHertz, WithoutRoughnessItIsHertz) {
  for (double F : {0.01, 0.3, 5.0}) {
    EXPECT_NEAR(rough_hertz_stiffness_at_force(F, Es, R, 0.0, 0.25) / hertz_stiffness_at_force(F, Es, R), 1.0, 1e-12);
    const double d = hertz_overlap_at_force(F, Es, R);
    EXPECT_NEAR(rough_hertz_force(d, Es, R, 0.0, 0.25), F, 1e-9 * F);
  }
}

TEST(PipelineRoughHertz, SofterThanHertzAtLowForceAndHertzAtHighForce) {
  const double dr = 0.45e-6, Fr = 0.25;
  EXPECT_LT(rough_hertz_stiffness_at_force(0.1, Es, R, dr, Fr), 0.7 * hertz_stiffness_at_force(0.1, Es, R));
  EXPECT_NEAR(rough_hertz_stiffness_at_force(20 * Fr, Es, R, dr, Fr) / hertz_stiffness_at_force(20 * Fr, Es, R), 1.0,
              1e-6);
  // the asperity layer adds δ_r in full once flattened
  EXPECT_NEAR(rough_hertz_displacement(40 * Fr, Es, R, dr, Fr) - hertz_overlap_at_force(40 * Fr, Es, R), dr, 1e-12);
}

TEST(PipelineRoughHertz, StiffnessIsTheSlopeOfTheForceCurve) {
  const auto law = make_law("rough_hertz", {{"E_Pa", E}, {"roughness_m", 0.45e-6}, {"roughness_force_N", 0.25}},
                            LawContext{ContactGeometry(0.72e-3, 0.81e-3, nu), 0.0});
  for (double x : {0.3e-6, 1e-6, 3e-6}) {
    const double h = 1e-10;
    const double numeric = (law->force(x + h) - law->force(x - h)) / (2 * h);
    EXPECT_NEAR(law->tangent_stiffness(x) / numeric, 1.0, 1e-5) << "x = " << x;
  }
}

TEST(PipelineRoughHertz, RegistryRowValidatesItsParameters) {
  EXPECT_EQ(find_law("rough_hertz").kind, LawKind::normal);
  EXPECT_THROW(make_law("rough_hertz", {{"E_Pa", E}, {"roughness_m", -1e-6}, {"roughness_force_N", 0.25}}, {}),
               std::invalid_argument);
  EXPECT_THROW(make_law("rough_hertz", {{"E_Pa", E}, {"roughness_m", 1e-6}}, {}), std::invalid_argument);
}

#include "dem_core/contact/normal_law_policy.hpp"

TEST(PipelineRoughHertz, EnginePolicyMatchesTheLawAndReducesToHertz) {
  const dem::HertzNormal hertz;
  const dem::RoughHertzNormal smooth{0.0, 0.25}, rough{0.45e-6, 0.25};
  for (double d : {0.2e-6, 1e-6, 4e-6}) {
    const auto h = hertz(d, Es, R), s = smooth(d, Es, R), r = rough(d, Es, R);
    EXPECT_NEAR(s.force_N / h.force_N, 1.0, 1e-9);
    EXPECT_NEAR(s.stiffness_N_per_m / h.stiffness_N_per_m, 1.0, 1e-9);
    EXPECT_NEAR(h.force_N, hertz_force(d, Es, R), 1e-12 * h.force_N);
    EXPECT_LT(r.force_N, h.force_N);  // the asperity layer takes part of the overlap
    EXPECT_NEAR(rough_hertz_displacement(r.force_N, Es, R, 0.45e-6, 0.25), d, 1e-12);
  }
}
