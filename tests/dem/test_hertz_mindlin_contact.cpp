// The pair kernel against closed forms: Hertz impact (duration, restitution), Mindlin
// tangential loading at constant normal overlap (slope 8G*a, Coulomb plateau μN).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem_core/contact/hertz_mindlin_contact.hpp"
#include "dem_core/contact/tsuji_damping.hpp"
#include "dem_core/system.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"
#include "tests/dem/two_spheres.hpp"

using namespace graincal;
using namespace graincal::dem;

namespace {

constexpr double kE = 50e9, kNu = 0.12, kRho = 2650, kR = 1.0e-3;

// One contact's state for equal quartz spheres (E, ν above, μ 0.23) of effective radius R*.
PairState quartz_pair(double R_star) {
  PairState s{};
  s.R_star = R_star;
  s.E_star = effective_modulus(kE, kNu);
  s.G_star = effective_shear_modulus(kE, kNu);
  s.mu = 0.23;
  return s;
}

struct Impact {
  double duration_s = 0, restitution = 0;
};

// Two equal spheres approaching head-on at relative speed v in a large periodic cell.
Impact head_on(double v, bool damping, double e, double dt, bool polynomial = false) {
  const Particles p = pair_setup::two_spheres_along_x(kR, kR, 2 * kR + 0.5 * v * 2e-6, v);
  EngineSettings s;
  s.time_step_s = dt;
  s.contact_damping = damping;
  s.restitution = e;
  s.lammps_tsuji_polynomial = polynomial;
  s.threads = 1;
  System sys(pair_setup::two_sphere_cell(), p, {Material{kE, kNu, 0.23, kRho}}, s);
  long in_contact = 0;
  bool started = false;
  for (long k = 0; k < 200000; ++k) {
    sys.run(1);
    const bool c = sys.measures().contacts > 0;
    if (c) { started = true; ++in_contact; }
    if (started && !c) break;
  }
  Impact out;
  out.duration_s = double(in_contact) * dt;
  const auto& q = sys.particles();
  // particle order may change at rebuilds: use ids
  double va = 0, vb = 0;
  for (std::size_t i = 0; i < 2; ++i) (q.id[i] == 0 ? va : vb) = q.vx[i];
  out.restitution = (vb - va) / v;
  return out;
}

}  // namespace

TEST(DemHertzMindlinContact, ImpactDurationMatchesHertz) {
  const double Es = effective_modulus(kE, kNu), Rs = effective_radius(kR, kR);
  const double m = kRho * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR, ms = m / 2;
  for (double v : {0.1, 1.0}) {
    const double tc = 2.87 * std::pow(ms * ms / (Rs * Es * Es * v), 0.2);
    const Impact r = head_on(v, false, 0.5, tc / 5000);
    EXPECT_NEAR(r.duration_s / tc, 1.0, 0.01) << "v = " << v;
    EXPECT_NEAR(r.restitution, 1.0, 1e-4) << "elastic impact must give back the speed";
  }
}

TEST(DemHertzMindlinContact, DampingGivesTheSetRestitution) {
  const double Es = effective_modulus(kE, kNu), Rs = effective_radius(kR, kR);
  const double m = kRho * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR, ms = m / 2;
  for (double e : {0.5, 0.8}) {
    double prev = -1;
    for (double v : {0.1, 1.0}) {
      const double tc = 2.87 * std::pow(ms * ms / (Rs * Es * Es * v), 0.2);
      const Impact r = head_on(v, true, e, tc / 3000);
      EXPECT_NEAR(r.restitution, e, 0.005 * e) << "e = " << e << ", v = " << v;
      if (prev > 0) {
        EXPECT_NEAR(r.restitution, prev, 2e-3) << "η ∝ δ^¼ makes e speed-independent";
      }
      prev = r.restitution;
    }
  }
}

TEST(DemHertzMindlinContact, NormalForceIsTheHertzLaw) {
  const PairState s = quartz_pair(0.4e-3);
  const double n[3] = {0, 0, 1}, vr[3] = {0, 0, 0};
  for (double delta : {1e-9, 1e-7, 1e-5}) {
    PairState c = s;
    const ContactResult r = hertz_mindlin_contact(n, delta, vr, c, ContactModel{1.0, 1e-7});
    EXPECT_NEAR(r.fn_elastic, laws::hertz_force(delta, s.E_star, s.R_star),
                1e-13 * r.fn_elastic);
    EXPECT_DOUBLE_EQ(r.f[2], -r.fn_elastic) << "repulsion pushes i away from j";
  }
}

// Constant overlap (constant N), tangential displacement imposed at constant speed: the
// incremental spring rises with slope 8G*a (Mindlin's initial slope, equal to the MD
// closed form's initial slope 3μN/(2δ_slip)), reaches μN at (2/3) δ_slip (the MD curve
// softens and reaches it only at δ_slip), slides at μN, and unloads elastically.
TEST(DemHertzMindlinContact, MindlinTangentialLoopAgainstClosedForm) {
  PairState s = quartz_pair(0.5e-3);
  const double delta = 2e-6;
  const double N = laws::hertz_force(delta, s.E_star, s.R_star);
  const double a = laws::hertz_contact_radius(delta, s.R_star);
  const double kt = laws::mindlin_no_slip_stiffness(s.G_star, a);
  const double dslip = laws::mindlin_slip_displacement(s.mu, N, s.G_star, a);
  ASSERT_NEAR(laws::mindlin_initial_stiffness(s.mu, N, dslip), kt, 1e-9 * kt);

  const double n[3] = {0, 0, 1};
  const int steps = 4000;
  const double dt = 1e-7, total = 2.0 * dslip, vt = total / (steps * dt);
  const double vr[3] = {vt, 0, 0};
  const ContactModel model{1.0, dt};  // damping factor 0 in s: elastic
  double x = 0, first_plateau = -1;
  for (int k = 1; k <= steps; ++k) {
    const ContactResult r = hertz_mindlin_contact(n, delta, vr, s, model);
    x += vt * dt;
    const double md = laws::mindlin_virgin_force(x, s.mu, N, dslip);
    if (x < 0.02 * dslip) {  // initial slope: the two agree to O(x/δ_slip)
      EXPECT_NEAR(r.ft[0], kt * x, 1e-9 * kt * x);
      EXPECT_NEAR(r.ft[0] / md, 1.0, 0.02);
    }
    EXPECT_LE(r.ft[0], s.mu * N * (1 + 1e-12)) << "Coulomb cap";
    EXPECT_GE(r.ft[0], md * (1 - 1e-12)) << "the linear spring bounds the MD curve from above";
    if (first_plateau < 0 && r.sliding) first_plateau = x;
  }
  EXPECT_NEAR(first_plateau / dslip, 2.0 / 3.0, 2.0 / steps * 2) << "linear spring meets μN at 2/3 δ_slip";
  EXPECT_NEAR(laws::mindlin_virgin_force(dslip, s.mu, N, dslip), s.mu * N, 1e-12 * N);
  // unloading from the slip plateau is elastic with the same stiffness
  const double back[3] = {-vt, 0, 0};
  ContactResult r = hertz_mindlin_contact(n, delta, back, s, model);
  const double f0 = r.ft[0];
  r = hertz_mindlin_contact(n, delta, back, s, model);
  EXPECT_NEAR(f0 - r.ft[0], kt * vt * dt, 1e-9 * kt * vt * dt);
  EXPECT_FALSE(r.sliding);
}

// LAMMPS' 'damping tsuji' polynomial, evaluated in the full engine, against a plain RK4
// solution of the same oscillator written out here (an independent second integration).
TEST(DemHertzMindlinContact, LammpsTsujiPolynomialDoesNotReturnTheSetRestitution) {
  auto oscillator = [](double alpha) {
    double x = 0, v = 1;
    const double h = 1e-4;
    for (;;) {
      auto acc = [&](double xx, double vv) {
        const double p = std::max(xx, 0.0);
        return -std::pow(p, 1.5) - alpha * std::pow(p, 0.25) * vv;
      };
      const double a1 = acc(x, v), x2 = x + h / 2 * v, v2 = v + h / 2 * a1, a2 = acc(x2, v2);
      const double x3 = x + h / 2 * v2, v3 = v + h / 2 * a2, a3 = acc(x3, v3);
      const double x4 = x + h * v3, v4 = v + h * a3, a4 = acc(x4, v4);
      x += h / 6 * (v + 2 * v2 + 2 * v3 + v4);
      v += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      if (x < 0) return -v;
    }
  };
  const double Es = effective_modulus(kE, kNu), Rs = effective_radius(kR, kR);
  const double m = kRho * 4.0 / 3.0 * std::numbers::pi * kR * kR * kR, ms = m / 2;
  const double tc = 2.87 * std::pow(ms * ms / (Rs * Es * Es * 1.0), 0.2);
  const Impact r = head_on(1.0, true, 0.5, tc / 3000, true);
  EXPECT_NEAR(r.restitution, oscillator(tsuji_alpha(0.5)), 2e-3);
  EXPECT_GT(r.restitution, 0.6) << "the polynomial under-damps (LAMMPS gives ~0.62 for 0.5)";
  EXPECT_NEAR(restitution_of_alpha(restitution_alpha(0.5)), 0.5, 1e-9);
}

TEST(DemHertzMindlinContact, TsujiAlphaValidatesRestitution) {
  EXPECT_THROW(tsuji_alpha(0.0), std::invalid_argument);
  EXPECT_THROW(tsuji_alpha(1.5), std::invalid_argument);
  EXPECT_NEAR(tsuji_alpha(1.0), 0.0, 1e-3) << "e = 1: no damping";
}
