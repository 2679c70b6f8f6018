// Sample preparation: grading, loose gas, stress-controlled compression to p′ and the
// readiness criteria (stress, balance, fabric, no creep), continued to a second pressure.
#include <gtest/gtest.h>

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Core>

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
System small_gas(std::size_t n, double E_Pa) {
  const auto d = sample_diameters(default_grading(), n, 5);
  LooseGas g = make_loose_gas(d, 0.3, 5);
  EngineSettings e;
  e.threads = 1;
  return System(g.cell, std::move(g.particles), {Material{E_Pa, 0.12, 0.23, 2650.0}}, e);
}
}  // namespace

// Quartz stiffness (E = 50 GPa, μ = 0.23), where a fixed-gain servo settled into a limit
// cycle (89–95 kPa for 2,000 spheres): the stiffness-scaled gain converges. Criteria as the
// issue states them: each σ_kk within 0.5% of p′_t; unbalanced force ratio < 1e-3; Z_mech
// changes by < 0.02 over the last hold; no creep, |Δp′|/p′ < 0.1% over 0.2 ms (≈ 1,700
// steps, several wave transits of the cell) with the servo off and no local damping.
TEST(SamplePreparationCompression, QuartzStiffnessConvergesHoldsWithoutCreepAndContinues) {
  System sys = small_gas(400, 50e9);
  CompressionSettings s;
  s.target_pressure_Pa = 1.0e5;
  s.inertial_number = 9e-4;
  s.gas_strain_per_step = 3e-5;
  s.creep_interval_s = 2e-4;
  s.max_steps = 200000;
  const CompressionReport r = compress_isotropic(sys, s);
  ASSERT_TRUE(r.converged) << r.failure << " p " << r.p_Pa << " sigma " << r.sigma_Pa[0] << " " << r.sigma_Pa[1] << " "
                           << r.sigma_Pa[2] << " creep " << r.creep_relative_change << " steps " << r.steps;
  std::printf("  READY after %ld steps, %d creep test(s), sigma %.1f %.1f %.1f Pa\n", r.steps, r.creep_tests,
              r.sigma_Pa[0], r.sigma_Pa[1], r.sigma_Pa[2]);
  for (double sk : r.sigma_Pa) EXPECT_NEAR(sk, 1.0e5, 0.005 * 1.0e5);
  EXPECT_LT(std::abs(r.creep_relative_change), 1e-3);
  EXPECT_NEAR(r.creep_interval_s, 2e-4, sys.time_step());
  // the step the creep interval is counted in: 0.17 × the Rayleigh time of the smallest
  // sphere, π R_min √(ρ/G)/(0.1631 ν + 0.8766), G = E/(2(1 + ν)) (≈ 1,700 steps in 0.2 ms)
  double r_min = 1;
  for (double ri : sys.particles().radius) r_min = std::min(r_min, ri);
  const double dt_rayleigh = 0.17 * std::numbers::pi * r_min * std::sqrt(2650.0 / (50e9 / (2 * 1.12))) / (0.1631 * 0.12 + 0.8766);
  EXPECT_NEAR(sys.time_step(), dt_rayleigh, 1e-12 * dt_rayleigh);
  EXPECT_NEAR(r.creep_interval_s / sys.time_step(), 2e-4 / dt_rayleigh, 1.0);
  EXPECT_LT(r.unbalanced_force_ratio, 1e-3);
  EXPECT_LT(r.Z_mechanical_change, 0.02);
  EXPECT_LT(r.max_inertial_number, 1e-3);
  // A jammed frictional packing: Z ≥ 4 (isostatic bound for μ > 0), random packing φ.
  EXPECT_GE(r.Z, 4.0) << "Z_mech " << r.Z_mechanical << " rattlers " << r.rattler_fraction;
  EXPECT_GT(r.solid_fraction, 0.55);
  EXPECT_LT(r.solid_fraction, 0.66);

  // The servo released (fixed cell, no local damping): p′ holds within 0.5% over 0.5 ms more.
  const double p_release = sys.measures().mean_stress_Pa;
  sys.run(std::lround(5e-4 / sys.time_step()));
  EXPECT_NEAR(sys.measures().mean_stress_Pa, p_release, 0.005 * p_release);

  // Continue to 200 kPa from this state: denser, still at rest, on target.
  s.target_pressure_Pa = 2.0e5;
  const CompressionReport r2 = compress_isotropic(sys, s);
  ASSERT_TRUE(r2.converged) << r2.failure;
  for (double sk : r2.sigma_Pa) EXPECT_NEAR(sk, 2.0e5, 0.005 * 2.0e5);
  EXPECT_LT(r2.void_ratio, r.void_ratio);
  // Hertz: K ∝ p′^{1/3} at a fixed fabric, so doubling p′ stiffens the network
  EXPECT_GT(r2.bulk_modulus_Pa, r.bulk_modulus_Pa);

  // The servo's stiffness estimate against the engine's own forces: one step of isotropic
  // affine strain Δε (purely elastic contacts, so no viscous term) changes p′ by K_aff Δε_v.
  sys.set_contact_damping(false);
  sys.run(1);
  const double K = affine_bulk_modulus(sys), p0 = sys.measures().mean_stress_Pa;
  ASSERT_GT(K, 0.0);
  const double eps = 1e-8;  // compressive, per direction, in one step
  sys.set_velocity_gradient(-eps / sys.time_step() * Eigen::Matrix3d::Identity());
  sys.run(1);
  // p′ = Σ f |l| / (3V): with Δf = k_n ε |l|, |l| → |l|(1 − ε), V → V(1 − 3ε),
  //   Δp′ = 3ε K_aff + 2 p′ ε   (K_aff = Σ k_n l² / 9V)
  // to first order; the fluctuation motion of one step at rest and the growth of k_n over
  // ε|l| are far smaller (measured: 1.6e-4 of K_aff off this, the 2p′/3 term being 8e-4).
  const double dp_per_strain = (sys.measures().mean_stress_Pa - p0) / (3 * eps);
  std::printf("  one-step dp'/(3 eps) %.6g Pa against K_aff + 2p'/3 = %.6g Pa\n", dp_per_strain, K + 2 * p0 / 3);
  EXPECT_NEAR(dp_per_strain, K + 2 * p0 / 3, 1e-3 * K);
}
