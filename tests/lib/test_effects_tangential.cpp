// Tangential effects against closed forms: sled friction shifts readings and leg origins
// (not a fitted first-leg origin),
// series compliance satisfies u = s + C·T(s) (checked by substitution), slip hardening
// raises the plateau by h·(slid distance).
#include <gtest/gtest.h>

#include <cmath>

#include "lib/effects/sled_friction.hpp"
#include "lib/effects/slip_hardening.hpp"
#include "lib/effects/tangential_base.hpp"
#include "lib/effects/tangential_compliance.hpp"

using namespace graincal::effects;

namespace {
// Mindlin virgin curve written out: T = μN[1 − (1 − δ/δs)^{3/2}], μN beyond δs.
double virgin(double d, double mu, double N, double ds) { return d >= ds ? mu * N : mu * N * (1 - std::pow(1 - d / ds, 1.5)); }
Data one_leg(double origin_force) {
  Data d;
  LegInfo leg;
  leg.origin_disp_m = 0;
  leg.origin_force_N = origin_force;
  leg.normal_force_N = 5.0;
  leg.direction = 1;
  leg.virgin = true;
  leg.travel_m = 40e-6;
  d.legs.push_back(leg);
  return d;
}
Row shear(double x) {
  Row r;
  r.kind = RowKind::shear;
  r.x = x;
  r.leg = 0;
  return r;
}
template <class M>
double at(const M& m, const double* p, const Row& r, const Data& d) {
  return m.eval(p, Point<double>{r.x, 0.0, 0.0, 0.0, &r, &d});
}
}  // namespace

TEST(EffectsTangential, SledFrictionAddsToReadingsAndToTheMovingOrigin) {
  const double s = 0.05;
  const Data d = one_leg(s);  // origin read with the sled moving: contact force 0 there
  const double p[] = {0.21, 3e-6, s};
  const Row r = shear(1e-6);
  EXPECT_NEAR(at(SledFriction<MindlinBase>{}, p, r, d), virgin(1e-6, 0.21, 5.0, 3e-6) + s, 1e-12);
  EXPECT_NEAR(at(SledFriction<MindlinBase>{}, p, shear(20e-6), d), 0.21 * 5.0 + s, 1e-12);
}

TEST(EffectsTangential, ComplianceSolvesTheSeriesEquation) {
  const Data d = one_leg(0.0);
  const double C = 3e-7, p[] = {0.21, 3e-6, C};
  for (double u : {0.3e-6, 1e-6, 2e-6}) {
    const double T = at(TangentialCompliance<MindlinBase>{}, p, shear(u), d);
    EXPECT_NEAR(T, virgin(u - C * T, 0.21, 5.0, 3e-6), 1e-9) << "u = " << u;
  }
}

TEST(EffectsTangential, SlipHardeningRaisesThePlateauWithDistanceSlid) {
  const Data d = one_leg(0.0);
  const double h = 800, ds = 3e-6, p[] = {0.21, ds, h};
  const double x = 30e-6;  // slid x − δs beyond the slip displacement
  EXPECT_NEAR(at(SlipHardening<MindlinBase>{}, p, shear(x), d), (0.21 + h * (x - ds)) * 5.0, 1e-12);
  EXPECT_NEAR(at(SlipHardening<MindlinBase>{}, p, shear(1e-6), d), virgin(1e-6, 0.21, 5.0, ds), 1e-12);
}

TEST(EffectsTangential, AFittedFirstLegOriginIsWhereTheVirginCurveStartsAndSledFrictionLeavesIt) {
  // A record starting in motion: the contact left rest (T = 0) at first_leg_origin_m = p[2],
  // not at the starting value in LegInfo. Sled friction adds s to every reading and does
  // not move that origin (no reading was taken there).
  Data d = one_leg(0.0);
  d.legs[0].origin_disp_m = -1e-6;  // starting value only
  d.legs[0].origin_fitted = true;
  d.legs[0].end_disp_m = 40e-6;
  const double o = 0.2e-6, s = 0.04;
  const double p[] = {0.21, 3e-6, o, s};
  const MindlinBase base{true};
  EXPECT_EQ(base.parameter_count(), 3);
  EXPECT_EQ(SledFriction<MindlinBase>{base}.parameter_count(), 4);
  for (double x : {0.5e-6, 2e-6, 20e-6}) {
    EXPECT_NEAR(at(base, p, shear(x), d), virgin(x - o, 0.21, 5.0, 3e-6), 1e-12) << x;
    EXPECT_NEAR(at(SledFriction<MindlinBase>{base}, p, shear(x), d), virgin(x - o, 0.21, 5.0, 3e-6) + s, 1e-12) << x;
  }
  EXPECT_NEAR(MindlinBase::leg_travel(p, d.legs[0]), 40e-6 - o, 1e-18);
}

TEST(EffectsTangential, SlipHardeningCountsSlipFromAFittedOrigin) {
  // Slid distance from the fitted origin o: x − o − δs beyond the slip displacement.
  Data d = one_leg(0.0);
  d.legs[0].origin_fitted = true;
  d.legs[0].end_disp_m = 40e-6;
  const double h = 800, ds = 3e-6, o = 0.3e-6, x = 30e-6;
  const double p[] = {0.21, ds, o, h};
  EXPECT_NEAR(at(SlipHardening<MindlinBase>{MindlinBase{true}}, p, shear(x), d), (0.21 + h * (x - o - ds)) * 5.0, 1e-12);
}

TEST(EffectsTangential, SlipHardeningAfterAReversalScalesTheStickStateAndTheSlipDisplacementWithMu) {
  // Mindlin at fixed N: δ_slip ∝ μ, and the stick state is τ = T/(μN). A first leg slides
  // 40 µm − δs0 with h < 0, so the return leg starts at μr < μ0 with δ_slip(μr); once it
  // slides again the reading is −μ(s)N, not Tr − 2μ(s)N.
  const double mu0 = 0.21, ds0 = 3e-6, h = -800, N = 5.0, travel = 40e-6;
  const double mu_r = mu0 + h * (travel - ds0), ds_r = ds0 * mu_r / mu0;
  Data d = one_leg(0.0);
  d.legs[0].end_force_N = mu_r * N;
  LegInfo back;
  back.origin_disp_m = travel;
  back.origin_force_N = mu_r * N;
  back.normal_force_N = N;
  back.direction = -1;
  back.virgin = false;
  back.travel_m = travel;
  d.legs.push_back(back);
  const double p[] = {mu0, ds0, h};
  Row r = shear(travel - 1e-6);  // elastic return: Masing on δ_slip(μr)
  r.leg = 1;
  const double masing = mu_r * N - 2 * mu_r * N * (1 - std::pow(1 - 0.5e-6 / ds_r, 1.5));
  EXPECT_NEAR(at(SlipHardening<MindlinBase>{}, p, r, d), masing, 1e-12);
  r.x = 10e-6;  // sliding back: slid 30 µm − 2δ_slip(μr) more
  const double mu = mu_r + h * (travel - r.x - 2 * ds_r);
  EXPECT_NEAR(at(SlipHardening<MindlinBase>{}, p, r, d), -mu * N, 1e-12);
}
