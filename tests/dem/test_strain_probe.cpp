// Strain probe (drained triaxial at small strain) against the second method, the linear
// response of the same state: with --stick (no sliding anywhere) both must give the same
// G = dq/(3 dε_q) within 3% — the dynamic probe relaxes the same stiffness matrix the
// linear response solves, so the difference is the probe's rate and servo error.
// Also: the load and unload slopes agree (no hysteresis without sliding), the servo holds
// the lateral stresses, and the no-strain control run sees little drift (a state at rest).
#include <gtest/gtest.h>

#include <cmath>

#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/gmax/strain_probe.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "tests/dem/gmax_test_sample.hpp"

using namespace graincal::dem;

TEST(StrainProbe, StickProbeMatchesLinearResponseWithin3Percent) {
  System sys = gmax_testing::gmax_test_sample();
  const graincal::formats::DemState st = to_state(sys);
  StrainProbeSettings ps;
  ps.stick = true;
  const StrainProbeResult pr = strain_probe(st, ps);
  ASSERT_TRUE(pr.valid) << pr.note;
  LinearResponseSettings ls;
  ls.active_set = false;
  const LinearResponseResult lr = linear_response(sys, ls);
  ASSERT_TRUE(lr.stick.valid) << lr.stick.note;
  std::printf("  stick probe G %.5g Pa (load %.5g, unload %.5g), linear response %.5g Pa, ratio %.4f; "
              "max eps_q %.3g, lateral error %.3g Pa, drift %.3g Pa/s, %ld steps %.1f s\n",
              pr.G_Pa, pr.G_load_Pa, pr.G_unload_Pa, lr.stick.G_triaxial_Pa, pr.G_Pa / lr.stick.G_triaxial_Pa,
              pr.max_shear_strain, pr.max_lateral_error_Pa, pr.drift_q_Pa_per_s, pr.steps, pr.seconds);
  EXPECT_NEAR(pr.G_Pa / lr.stick.G_triaxial_Pa, 1.0, 0.03);
  EXPECT_NEAR(pr.G_load_Pa / pr.G_unload_Pa, 1.0, 0.05);
  EXPECT_EQ(pr.max_sliding_contacts, 0u);
  // strain amplitude in the small-strain range asked for (1e-7 … 1e-6)
  EXPECT_GT(pr.max_shear_strain, 1e-7);
  EXPECT_LT(pr.max_shear_strain, 1.2e-6);
  // the servo error stays small against the deviator change 3 G ε_q
  EXPECT_LT(pr.max_lateral_error_Pa, 0.1 * 3 * pr.G_Pa * pr.max_shear_strain);
}

TEST(StrainProbe, RejectsLargeStrainAndShortRamps) {
  graincal::formats::DemState st;
  StrainProbeSettings s;
  s.axial_strain = 0.01;
  EXPECT_THROW(strain_probe(st, s), std::invalid_argument);
  s.axial_strain = 1e-6;
  s.steps_per_ramp = 20;
  EXPECT_THROW(strain_probe(st, s), std::invalid_argument);
}

TEST(StrainProbe, FrictionalUnloadIsTheStickingResponse) {
  // With the real μ, first loading may slide the contacts at the Coulomb limit; on the
  // reversal they all stick again, so the unload slope is the all-sticking linear response.
  System sys = gmax_testing::gmax_test_sample();
  const graincal::formats::DemState st = to_state(sys);
  const StrainProbeResult pr = strain_probe(st, StrainProbeSettings{});
  ASSERT_TRUE(pr.valid) << pr.note;
  const LinearResponseResult lr = linear_response(sys);
  ASSERT_TRUE(lr.stick.valid) << lr.stick.note;
  std::printf("  frictional probe: load %.5g  unload %.5g Pa (max %zu sliding); linear stick %.5g, active set %.5g Pa (%zu sliding)\n",
              pr.G_load_Pa, pr.G_unload_Pa, pr.max_sliding_contacts, lr.stick.G_triaxial_Pa,
              lr.active.G_triaxial_Pa, lr.sliding_contacts);
  EXPECT_NEAR(pr.G_unload_Pa / lr.stick.G_triaxial_Pa, 1.0, 0.03);
  EXPECT_LE(pr.G_load_Pa, pr.G_unload_Pa * 1.01);
}
