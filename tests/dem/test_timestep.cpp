// The engine's time step, in absolute terms: dt = 0.17 × the Rayleigh time of the smallest
// sphere, T_R = π R_min √(ρ/G) / (0.1631 ν + 0.8766) (Li, Xu & Thornton 2005; Thornton 2015
// §2.5). References, both independent of dem_core/integrate/timestep.cpp:
//  - the exact Rayleigh wave: T_R is the time a Rayleigh wave takes over half the sphere's
//    circumference, π R / v_R, with v_R = ξ c_s and ξ the root in (0, 1) of Rayleigh's
//    equation (2 − ξ²)² = 4 √(1 − ξ²) √(1 − ξ² c_s²/c_p²), solved here by bisection; the
//    linear fit 0.1631 ν + 0.8766 is within 0.3% of ξ over 0 ≤ ν < 0.5 (0.07% at ν = 0.12);
//  - the closed form itself, evaluated here with G = E/(2(1 + ν)), against System::time_step()
//    for a real system (several radii, two materials, mass scaling).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem_core/integrate/timestep.hpp"
#include "dem_core/system.hpp"

using namespace graincal::dem;

namespace {

// Rayleigh's equation for ξ = v_R / c_s; c_s²/c_p² = (1 − 2ν)/(2(1 − ν)).
double rayleigh_speed_ratio(double nu) {
  const double k2 = (1 - 2 * nu) / (2 * (1 - nu));
  const auto f = [k2](double x) {
    return (2 - x * x) * (2 - x * x) - 4 * std::sqrt(1 - x * x) * std::sqrt(1 - k2 * x * x);
  };
  double lo = 0.5, hi = 1 - 1e-12;  // f(0.5) > 0 > f(1⁻) for every 0 ≤ ν < 0.5
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(lo) * f(mid) <= 0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

double closed_form_T_R(double r, double rho, double E, double nu) {
  const double G = E / (2 * (1 + nu));
  return std::numbers::pi * r * std::sqrt(rho / G) / (0.1631 * nu + 0.8766);
}

// A few spheres apart from each other (no contacts), radii r[i], material index m[i].
System loose_spheres(const std::vector<double>& r, const std::vector<std::uint16_t>& m,
                     std::vector<Material> mats, EngineSettings e) {
  Particles p;
  p.resize(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    p.x[i] = 0.01 * double(i) + 0.005;
    p.y[i] = p.z[i] = 0.02;
    p.radius[i] = r[i];
    p.material[i] = m[i];
  }
  e.threads = 1;
  return System(PeriodicCell::cuboid(0.01 * double(r.size()), 0.04, 0.04), std::move(p), std::move(mats), e);
}

}  // namespace

TEST(RayleighTimeStep, IsHalfACircumferenceOverTheExactRayleighWaveSpeed) {
  const double r = 0.59e-3, rho = 2650, E = 50e9;
  for (double nu : {0.0, 0.1, 0.12, 0.2, 0.25, 0.3, 0.4, 0.45, 0.49}) {
    const double c_s = std::sqrt(E / (2 * (1 + nu)) / rho);
    const double v_R = rayleigh_speed_ratio(nu) * c_s;
    const double exact = std::numbers::pi * r / v_R;
    EXPECT_NEAR(rayleigh_time_step(r, rho, E, nu) / exact, 1.0, 3e-3) << "nu " << nu;
  }
  // quartz-like grains (ν 0.12), where the fit is closest: 0.07%
  const double c_s = std::sqrt(50e9 / (2 * 1.12) / rho);
  EXPECT_NEAR(rayleigh_time_step(r, rho, E, 0.12) / (std::numbers::pi * r / (rayleigh_speed_ratio(0.12) * c_s)), 1.0,
              1e-3);
  // Rayleigh's ξ for ν = 0.25 (Poisson solid) is the classical 0.9194 (√(2 − 2/√3))
  EXPECT_NEAR(rayleigh_speed_ratio(0.25), std::sqrt(2 - 2 / std::sqrt(3.0)), 1e-9);
}

TEST(RayleighTimeStep, AbsoluteValueAndScaling) {
  // 0.59 mm quartz (E 50 GPa, ν 0.12, ρ 2650): G 22.32 GPa, c_s 2902.3 m/s, T_R 0.71264 µs
  EXPECT_NEAR(rayleigh_time_step(0.59e-3, 2650, 50e9, 0.12), closed_form_T_R(0.59e-3, 2650, 50e9, 0.12), 1e-15 * 1e-6);
  EXPECT_NEAR(rayleigh_time_step(0.59e-3, 2650, 50e9, 0.12), 7.12644e-7, 0.00001e-7);
  // T_R ∝ R, ∝ √ρ, ∝ 1/√E
  const double T = rayleigh_time_step(1e-3, 2650, 50e9, 0.2);
  EXPECT_NEAR(rayleigh_time_step(2e-3, 2650, 50e9, 0.2), 2 * T, 1e-12 * T);
  EXPECT_NEAR(rayleigh_time_step(1e-3, 4 * 2650, 50e9, 0.2), 2 * T, 1e-12 * T);
  EXPECT_NEAR(rayleigh_time_step(1e-3, 2650, 4 * 50e9, 0.2), 0.5 * T, 1e-12 * T);
  EXPECT_THROW(rayleigh_time_step(0, 2650, 50e9, 0.2), std::invalid_argument);
  EXPECT_THROW(rayleigh_time_step(1e-3, -1, 50e9, 0.2), std::invalid_argument);
  EXPECT_THROW(rayleigh_time_step(1e-3, 2650, 0, 0.2), std::invalid_argument);
}

TEST(RayleighTimeStep, SystemStepIsTheSafetyFactorTimesTheSmallestSpheresRayleighTime) {
  // several radii, one material: the smallest sphere sets the step
  {
    const System s = loose_spheres({1.0e-3, 0.6e-3, 1.1e-3, 0.8e-3}, {0, 0, 0, 0}, {Material{50e9, 0.12, 0.23, 2650}}, {});
    const double T = closed_form_T_R(0.6e-3, 2650, 50e9, 0.12);
    EXPECT_NEAR(s.rayleigh_time_step(), T, 1e-12 * T);
    EXPECT_NEAR(s.time_step(), 0.17 * T, 1e-12 * T);
    EXPECT_DOUBLE_EQ(s.settings().dt_safety, 0.17);
  }
  // two materials: the step is the smallest over every sphere's own material — here the
  // larger but stiffer and lighter sphere of material 1 (5.6× E, ρ/2.65) is the critical one
  {
    const std::vector<Material> mats{Material{50e9, 0.12, 0.23, 2650}, Material{280e9, 0.3, 0.23, 1000}};
    const System s = loose_spheres({0.6e-3, 0.9e-3, 1.0e-3}, {0, 1, 0}, mats, {});
    const double T0 = closed_form_T_R(0.6e-3, 2650, 50e9, 0.12), T1 = closed_form_T_R(0.9e-3, 1000, 280e9, 0.3);
    ASSERT_LT(T1, T0);  // the case is what it says
    EXPECT_NEAR(s.time_step(), 0.17 * T1, 1e-12 * T1);
  }
  // a set step wins; another safety factor scales
  {
    EngineSettings e;
    e.dt_safety = 0.05;
    const System s = loose_spheres({0.6e-3, 1e-3}, {0, 0}, {Material{50e9, 0.12, 0.23, 2650}}, e);
    EXPECT_NEAR(s.time_step(), 0.05 * closed_form_T_R(0.6e-3, 2650, 50e9, 0.12), 1e-20);
    e.time_step_s = 3.3e-8;
    const System t = loose_spheres({0.6e-3, 1e-3}, {0, 0}, {Material{50e9, 0.12, 0.23, 2650}}, e);
    EXPECT_DOUBLE_EQ(t.time_step(), 3.3e-8);
  }
  // mass scaling (quasi-static runs): masses × s, so the critical step grows by √s
  {
    EngineSettings e;
    e.density_scale = 1e4;
    const System s = loose_spheres({0.6e-3, 1e-3}, {0, 0}, {Material{50e9, 0.12, 0.23, 2650}}, e);
    const double T = closed_form_T_R(0.6e-3, 2650, 50e9, 0.12);
    EXPECT_NEAR(s.time_step(), 100 * 0.17 * T, 1e-10 * T);
    const double m = 2650 * 1e4 * 4.0 / 3.0 * std::numbers::pi * std::pow(0.6e-3, 3);
    for (std::size_t i = 0; i < s.particles().size(); ++i)
      if (s.particles().radius[i] == 0.6e-3) {
        EXPECT_NEAR(s.particles().mass[i], m, 1e-12 * m);
      }
  }
}
