// The diagnosis' own least-squares (lib/diagnosis/stack_fit.hpp: Jets of the stack's own
// width, loose tolerances, no projected line search, covariance from the QR factor)
// against the second method: lib/fit FitProblem on the same stack as a static
// LayerModel (Jets of kParameters, tight tolerances, covariance from the N x p SVD).
#include <gtest/gtest.h>

#include <glog/logging.h>

#include <cmath>
#include <memory>
#include <vector>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/diagnosis/stack_fit.hpp"
#include "lib/effects/asperity_layer.hpp"
#include "lib/effects/normal_base.hpp"
#include "lib/effects/normal_compliance.hpp"

using namespace graincal;
using namespace graincal::effects;

TEST(DiagnosisStackFit, AgreesWithFitProblemOnAStaticStack) {
  FLAGS_minloglevel = 3;
  apparatus::Config c = apparatus::lbs_normal_test(7);
  c.effects.normal_compliance_m_per_N = 3e-8;
  const auto run = apparatus::simulate_apparatus(c);
  auto data = std::make_shared<Data>();
  std::vector<fit::Sample> samples;
  double carried = 0;
  for (std::size_t i = 0; i < run.log.rows(); ++i) {
    carried = std::max(carried, run.log.normal_force_N[i]);
    if (run.log.normal_force_N[i] < 0.05) continue;
    Row r;
    r.kind = RowKind::contact;
    r.x = run.log.normal_force_N[i];
    r.y = run.log.normal_disp_m[i];
    r.carried = carried;
    r.t = run.log.time_s[i];
    data->rows.push_back(r);
    fit::Sample s;
    s.x = r.x;
    s.y = r.y;
    s.sigma = 6e-9;
    s.group = int(data->rows.size() - 1);
    samples.push_back(s);
  }
  const double nu = c.pair.poisson, R = c.pair.radius1_m * c.pair.radius2_m / (c.pair.radius1_m + c.pair.radius2_m);
  using Stack = NormalCompliance<AsperityLayer<HertzBase>>;
  const Stack stack{{HertzBase{nu, R}}};
  const std::vector<fit::FitParameterSpec> specs = {{"E_Pa", "Pa", 50e9, 1e9, 1e12, 1e9},
                                                    {"contact_disp_m", "m", 2e-6, -1e-3, 1e-3, 1e-6},
                                                    {"plastic_offset_m", "m", 0.3e-6, 0, 1e-5, 1e-6},
                                                    {"soft_start_force_N", "N", 0.5, 1e-2, 10, 1},
                                                    {"normal_compliance_m_per_N", "m/N", 1e-9, 0, 1e-6, 1e-8}};
  const auto reference =
      fit::FitProblem<LayerModel<Stack, 5>>(LayerModel<Stack, 5>{stack, data}, specs, samples).solve({});
  const auto mine = diagnosis::fit_stack(*erase(stack), specs, *data, samples);
  ASSERT_TRUE(reference.converged);
  ASSERT_TRUE(mine.summary.converged) << mine.summary.message;
  ASSERT_EQ(mine.summary.parameters.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    const auto& a = mine.summary.parameters[i];
    const auto& b = reference.parameters[i];
    // within a hundredth of a standard error, and the standard errors within 1 %
    EXPECT_NEAR(a.value, b.value, 0.01 * b.std_error) << b.name;
    EXPECT_NEAR(a.std_error / b.std_error, 1.0, 0.01) << b.name;
  }
  EXPECT_NEAR(mine.summary.goodness.bic, reference.goodness.bic, 0.01);
  EXPECT_NEAR(mine.summary.goodness.rss_weighted / reference.goodness.rss_weighted, 1.0, 1e-6);
  // and the truth it was simulated with
  EXPECT_NEAR(mine.summary.parameters[0].value / c.pair.E_Pa, 1.0, 0.03);
  EXPECT_NEAR(mine.summary.parameters[4].value / 3e-8, 1.0, 0.1);
}

TEST(DiagnosisStackFit, RefusesASpecCountThatIsNotTheStacks) {
  Data d;
  std::vector<fit::Sample> samples(3);
  const std::vector<fit::FitParameterSpec> specs = {{"E_Pa", "Pa", 50e9, 1e9, 1e12, 1e9}};
  EXPECT_THROW(diagnosis::fit_stack(*erase(HertzBase{}), specs, d, samples), std::invalid_argument);
}
