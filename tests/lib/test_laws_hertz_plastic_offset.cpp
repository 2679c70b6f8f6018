// Hertz with an initial plastic offset: checked against Hertz's closed form, against its
// own inverse, and against a finite-difference stiffness.
#include <gtest/gtest.h>

#include <cmath>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/hertz_plastic_offset.hpp"

using namespace graincal;
using namespace graincal::laws;

namespace {
const double E_star = effective_modulus(62e9, 0.12);
const double R_star = effective_radius(0.72e-3, 0.81e-3);
}  // namespace

TEST(LawsHertzPlasticOffset, ZeroOffsetIsHertz) {
  for (double F : {0.01, 0.3, 1.0, 10.0}) {
    const double d = hertz_plastic_offset_displacement(F, E_star, R_star, 0.0, 0.0, 0.3);
    // Hertz (Johnson 1985 eq. 4.23): F = 4/3 E* sqrt(R*) d^{3/2}
    EXPECT_NEAR(4.0 / 3.0 * E_star * std::sqrt(R_star) * std::pow(d, 1.5), F, 1e-9 * F);
  }
}

TEST(LawsHertzPlasticOffset, HertzianAboutShiftedOriginAfterSoftStart) {
  const double dc = 2e-6, d0 = 0.45e-6, Fy = 0.25;
  const double F = 10.0;  // ≫ F_y: the layer has given way (e^{-40})
  const double d = hertz_plastic_offset_displacement(F, E_star, R_star, dc, d0, Fy);
  EXPECT_NEAR(hertz_force(d - dc - d0, E_star, R_star), F, 1e-9);
  // tangent stiffness → 2E*a with a = sqrt(R* (d - dc - d0))
  const double k = 1.0 / hertz_plastic_offset_compliance(F, E_star, R_star, d0, Fy);
  EXPECT_NEAR(k / (2 * E_star * std::sqrt(R_star * (d - dc - d0))), 1.0, 1e-9);
}

TEST(LawsHertzPlasticOffset, ForceInvertsDisplacement) {
  const double dc = 2e-6, d0 = 0.45e-6, Fy = 0.25;
  for (double F : {1e-4, 0.02, 0.25, 0.8, 3.0, 10.0, 50.0}) {
    const double d = hertz_plastic_offset_displacement(F, E_star, R_star, dc, d0, Fy);
    EXPECT_NEAR(hertz_plastic_offset_force(d, E_star, R_star, dc, d0, Fy), F, 1e-9 * F + 1e-12) << F;
  }
  EXPECT_EQ(hertz_plastic_offset_force(1.9e-6, E_star, R_star, dc, d0, Fy), 0.0);  // before contact
}

TEST(LawsHertzPlasticOffset, ComplianceMatchesFiniteDifference) {
  const double d0 = 0.45e-6, Fy = 0.25;
  for (double F : {0.05, 0.3, 2.0}) {
    const double h = 1e-6 * F;
    const double fd = (hertz_plastic_offset_displacement(F + h, E_star, R_star, 0.0, d0, Fy) -
                       hertz_plastic_offset_displacement(F - h, E_star, R_star, 0.0, d0, Fy)) / (2 * h);
    EXPECT_NEAR(hertz_plastic_offset_compliance(F, E_star, R_star, d0, Fy) / fd, 1.0, 1e-6);
  }
}

TEST(LawsHertzPlasticOffset, ObjectValidatesParameters) {
  LawContext ctx{ContactGeometry(0.72e-3, 0.81e-3, 0.12), 0.0};
  EXPECT_NO_THROW(HertzPlasticOffsetLaw({{"E_Pa", 62e9}, {"roughness_m", 0.45e-6}}, ctx));
  try {
    HertzPlasticOffsetLaw({{"E_Pa", -5.0}, {"roughness_m", 0.45e-6}}, ctx);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("E_Pa = -5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("admissible range"), std::string::npos) << e.what();
  }
  try {
    HertzPlasticOffsetLaw({{"E_Pa", 62e9}}, ctx);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("roughness_m"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}
