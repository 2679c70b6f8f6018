// NLopt calibration of (E, roughness) to a G_max–p′ target: recovers the parameters a
// target was made with (second method: the target comes from the forward model with known
// values), and refuses bad bounds.
#include <gtest/gtest.h>

#include <cmath>

#include "lib/calibration/gmax_calibration.hpp"
#include "lib/pipeline/contact_stiffness.hpp"
#include "lib/pipeline/gmax_target.hpp"
#include "tests/lib/test_pipeline_lattice.hpp"
#include "tools/pipeline/sample_gmax.hpp"

using namespace graincal;

TEST(GmaxCalibration, RecoversTheModulusAndRoughnessATargetWasMadeWith) {
  const std::vector<double> p = {50e3, 100e3, 200e3, 400e3};
  // 2×2×2 simple cubic cells (r = 0.9 mm) whose contacts carry f = p d²
  std::vector<dem::ContactNetwork> nets;
  for (double x : p) nets.push_back(test::simple_cubic_network(2, 0.9e-3, x * 1.8e-3 * 1.8e-3));
  pipeline::StiffnessParameters truth;
  truth.E_Pa = 61e9;
  truth.roughness_m = 0.35e-6;
  truth.roughness_force_N = 0.25;
  auto G = [&](const pipeline::StiffnessParameters& sp) {
    std::vector<double> g;
    for (const auto& n : nets) g.push_back(pipeline_tool::sample_shear_modulus(n, sp).G_Pa);
    return g;
  };
  const std::vector<double> target = G(truth);
  int calls = 0;
  const auto res = calibration::calibrate_to_gmax(
      {{"E_Pa", 50e9, 75e9, 70e9, 0, "test"}, {"roughness_m", 0.0, 1.5e-6, 0.8e-6, 0, "test"}},
      [&](const std::vector<double>& x) {
        ++calls;
        auto sp = truth;
        sp.E_Pa = x[0];
        sp.roughness_m = x[1];
        return pipeline::rms_log_error(G(sp), target);
      },
      {1e-10, 1e-8, 200});
  EXPECT_EQ(res.evaluations, calls);
  EXPECT_GT(res.initial_error, 0.05);
  EXPECT_LT(res.final_error, 1e-4);
  EXPECT_NEAR(res.parameters[0].value / 61e9, 1.0, 2e-3);
  EXPECT_NEAR(res.parameters[1].value / 0.35e-6, 1.0, 1e-2);
  EXPECT_EQ(res.algorithm, "NLOPT_LN_BOBYQA");
  EXPECT_FALSE(res.parameters[0].at_lower_bound || res.parameters[0].at_upper_bound);
  EXPECT_FALSE(res.parameters[1].at_lower_bound || res.parameters[1].at_upper_bound);
}

TEST(GmaxCalibration, StaysInsideItsBounds) {
  // The unconstrained minimum (x = 3) lies outside [0, 1]: the answer is the bound.
  const auto res = calibration::calibrate_to_gmax({{"x", 0.0, 1.0, 0.2, 0, "test"}},
                                                  [](const std::vector<double>& x) { return (x[0] - 3) * (x[0] - 3); });
  EXPECT_NEAR(res.parameters[0].value, 1.0, 1e-6);
  EXPECT_TRUE(res.parameters[0].at_upper_bound);  // said so, not reported as a finding
  EXPECT_FALSE(res.parameters[0].at_lower_bound);
  for (const auto& h : res.history) {
    EXPECT_GE(h.x[0], 0.0);
    EXPECT_LE(h.x[0], 1.0);
  }
}

TEST(GmaxCalibration, RefusesInvertedBoundsAndAStartOutsideThem) {
  auto f = [](const std::vector<double>& x) { return x[0]; };
  EXPECT_THROW(calibration::calibrate_to_gmax({{"E_Pa", 2.0, 1.0, 1.5, 0, ""}}, f), std::invalid_argument);
  EXPECT_THROW(calibration::calibrate_to_gmax({{"E_Pa", 1.0, 2.0, 3.0, 0, ""}}, f), std::invalid_argument);
  EXPECT_THROW(calibration::calibrate_to_gmax({}, f), std::invalid_argument);
}
