// Sample preparation: grading, loose gas, stress-controlled compression to p′ and the
// readiness criteria (stress, balance, fabric, no creep), continued to a second pressure.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"

using namespace graincal::dem;

TEST(SamplePreparationGrading, UniformByMassMatchesAnalyticPercentPassing) {
  // Uniform by mass on [a, b]: percent passing is linear, 100 (d − a)/(b − a).
  const auto d = sample_diameters(default_grading(), 4000, 7);
  for (double x : {1.3e-3, 1.6e-3, 1.77e-3, 2.0e-3, 2.3e-3})
    EXPECT_NEAR(percent_passing(d, x), 100.0 * (x - 1.18e-3) / (2.36e-3 - 1.18e-3), 0.5) << x;
  for (double di : d) {
    EXPECT_GE(di, 1.18e-3);
    EXPECT_LE(di, 2.36e-3);
  }
}

TEST(SamplePreparationGrading, TwoStepTableKeepsMassInEachInterval) {
  graincal::formats::GradingTable t;
  t.size_m = {1e-3, 2e-3, 4e-3};
  t.percent_passing = {0, 20, 100};
  const auto d = sample_diameters(t, 5000, 3);
  EXPECT_NEAR(percent_passing(d, 2e-3), 20.0, 0.5);
  EXPECT_NEAR(percent_passing(d, 3e-3), 60.0, 1.0);
}

TEST(SamplePreparationGas, NoOverlapsAtRequestedSolidFraction) {
  const auto d = sample_diameters(default_grading(), 800, 11);
  const LooseGas g = make_loose_gas(d, 0.25, 11);
  const double L = g.cell.h(0, 0);
  double vs = 0;
  for (double di : d) vs += std::numbers::pi / 6 * di * di * di;
  EXPECT_NEAR(vs / (L * L * L), 0.25, 1e-9);
  const auto& p = g.particles;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      double s2 = 0;
      for (auto* a : {&p.x, &p.y, &p.z}) {
        double dx = (*a)[i] - (*a)[j];
        dx -= L * std::round(dx / L);
        s2 += dx * dx;
      }
      ASSERT_GE(std::sqrt(s2), p.radius[i] + p.radius[j]) << i << " " << j;
    }
}

namespace {
System small_gas(std::size_t n) {
  const auto d = sample_diameters(default_grading(), n, 5);
  LooseGas g = make_loose_gas(d, 0.3, 5);
  EngineSettings e;
  e.threads = 1;
  // E = 5 GPa (softer than quartz) keeps the test short: the steps to a given p′ scale as
  // √(E/p′); the servo and the criteria do not depend on E.
  return System(g.cell, std::move(g.particles), {Material{5e9, 0.12, 0.23, 2650.0}}, e);
}
}  // namespace

TEST(SamplePreparationCompression, ReachesTargetHoldsWithoutCreepAndContinues) {
  System sys = small_gas(500);
  CompressionSettings s;
  s.target_pressure_Pa = 1.0e5;
  s.inertial_number = 9e-4;
  s.gas_strain_per_step = 3e-5;
  s.max_steps = 200000;
  const CompressionReport r = compress_isotropic(sys, s);
  ASSERT_TRUE(r.converged) << r.failure;
  for (double sk : r.sigma_Pa) EXPECT_NEAR(sk, 1.0e5, 0.005 * 1.0e5);
  EXPECT_LT(std::abs(r.creep_relative_change), 1e-3);
  EXPECT_LT(r.unbalanced_force_ratio, 1e-3);
  EXPECT_LT(r.max_inertial_number, 1e-3);
  // A jammed frictional packing: Z ≥ 4 (isostatic bound for μ > 0), random packing φ.
  EXPECT_GE(r.Z, 4.0);
  EXPECT_GT(r.solid_fraction, 0.55);
  EXPECT_LT(r.solid_fraction, 0.66);

  // The servo released (fixed cell, no local damping): p′ holds within 1% over 2 ms more.
  const double p_release = sys.measures().mean_stress_Pa;
  sys.run(std::lround(2e-3 / sys.time_step()));
  EXPECT_NEAR(sys.measures().mean_stress_Pa, p_release, 0.01 * p_release);

  // Continue to 200 kPa from this state: denser, more contacts, still at rest.
  s.target_pressure_Pa = 2.0e5;
  const CompressionReport r2 = compress_isotropic(sys, s);
  ASSERT_TRUE(r2.converged) << r2.failure;
  EXPECT_NEAR(r2.p_Pa, 2.0e5, 0.005 * 2.0e5);
  EXPECT_LT(r2.void_ratio, r.void_ratio);
  EXPECT_GE(r2.Z, r.Z - 0.05);
}
