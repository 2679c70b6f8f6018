// The engine's normal-law hook (EngineSettings::normal_law, dem_core/contact/normal_law_policy.hpp):
// a two-sphere rough-Hertz contact in the engine against the law's closed form δ(F)
// (lib/laws/rough_hertz.hpp, an independent explicit expression: the engine inverts it),
// the elastic energy ∫F dδ against quadrature and against the engine's own dynamics
// (energy conserved through an undamped rough impact), the policy's dk_n/dδ against a
// finite difference, a state file that keeps the law, and a dense packing whose linear-
// response G_max is softer at low p′ with rough Hertz than with smooth Hertz and rises
// faster with p′ (n up), as the contact law does.
#include <string>
#include <unistd.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/contact/normal_law_policy.hpp"
#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "dem_core/system.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/rough_hertz.hpp"
#include "tests/dem/two_spheres.hpp"

using namespace graincal;
using namespace graincal::dem;

namespace {

constexpr double kE = 50e9, kNu = 0.12, kRho = 2650, kR1 = 1.0e-3, kR2 = 0.7e-3;
constexpr double kRough = 0.8e-6, kRoughF = 0.2;

NormalLawSettings rough_law(double dr = kRough, double fr = kRoughF) {
  NormalLawSettings s;
  s.kind = NormalLawSettings::Kind::rough_hertz;
  s.roughness_m = dr;
  s.roughness_force_N = fr;
  return s;
}

// Two spheres along x at overlap δ, at rest, in a large periodic cell.
System pair_at_overlap(double delta, const NormalLawSettings& law, double approach_speed = 0.0) {
  const Particles p = pair_setup::two_spheres_along_x(kR1, kR2, kR1 + kR2 - delta, approach_speed);
  EngineSettings s;
  s.contact_damping = false;
  s.threads = 1;
  s.normal_law = law;
  return System(pair_setup::two_sphere_cell(), p, {Material{kE, kNu, 0.23, kRho}}, s);
}

// |F| on the sphere of id 0 (the engine's contact force, repulsive along −x).
double engine_force(const System& sys) {
  const Particles& p = sys.particles();
  for (std::size_t i = 0; i < 2; ++i)
    if (p.id[i] == 0) return -p.fx[i];
  return NAN;
}

const double kEs = effective_modulus(kE, kNu), kRs = effective_radius(kR1, kR2);

}  // namespace

TEST(DemNormalLaw, TwoSphereRoughHertzForceSatisfiesTheClosedForm) {
  // δ from a tenth of δ_r (asperity layer only) to 30 δ_r (Hertz dominates)
  for (double delta : {0.08e-6, 0.4e-6, 0.8e-6, 2e-6, 6e-6, 24e-6}) {
    const System sys = pair_at_overlap(delta, rough_law());
    const double F = engine_force(sys);
    ASSERT_GT(F, 0.0) << delta;
    // independent: the explicit δ(F) of the law at the engine's force gives back δ
    const double back = laws::rough_hertz_displacement(F, kEs, kRs, kRough, kRoughF);
    EXPECT_NEAR(back, delta, 1e-9 * delta) << "delta " << delta;
    // and the law's own (general bisection–Newton) inversion gives the same force
    EXPECT_NEAR(F, laws::rough_hertz_force(delta, kEs, kRs, kRough, kRoughF), 1e-10 * F) << delta;
    // softer than smooth Hertz at the same overlap, and Hertz about the shifted origin
    // δ − δ_r once F ≫ F_r (the asperity layer flattened)
    const double hertz = laws::hertz_force(delta, kEs, kRs);
    EXPECT_LT(F, hertz);
    if (F > 20 * kRoughF) {
      EXPECT_NEAR(F, laws::hertz_force(delta - kRough, kEs, kRs), 1e-6 * F);
    }
  }
  // the smooth law is untouched by the hook: (4/3)E*√R* δ^{3/2}
  const System smooth = pair_at_overlap(2e-6, NormalLawSettings{});
  EXPECT_NEAR(engine_force(smooth), laws::hertz_force(2e-6, kEs, kRs), 1e-12 * engine_force(smooth));
  // rough_hertz with δ_r = 0 is smooth Hertz
  const System flat = pair_at_overlap(2e-6, rough_law(0.0));
  EXPECT_NEAR(engine_force(flat), laws::hertz_force(2e-6, kEs, kRs), 1e-9 * engine_force(smooth));
}

namespace {
// Second method for the policy's inversion: bisection in long double on the law's δ(F)
// (expm1 for the layer), 200 halvings; k_n = 1/(dδ/dF) at that force.
void long_double_root(double delta, double dr, double fr, double& F, double& k) {
  const long double hc = 4.0L / 3.0L * kEs * std::sqrt((long double)kRs);
  auto disp = [&](long double f) { return dr * -std::expm1(-f / fr) + std::pow(f / hc, 2.0L / 3.0L); };
  long double lo = 0, hi = hc * std::pow((long double)delta, 1.5L) * (1 + 1e-6L);  // Hertz alone: δ(hi) ≥ δ
  for (int i = 0; i < 200; ++i) (disp(0.5L * (lo + hi)) > delta ? hi : lo) = 0.5L * (lo + hi);
  const long double f = 0.5L * (lo + hi);
  F = double(f);
  k = double(1.0L / ((long double)dr / fr * std::exp(-f / fr) + 2.0L / 3.0L * std::pow(f / hc, 2.0L / 3.0L) / f));
}
}  // namespace

TEST(DemNormalLaw, RoughInversionIsAtTheRoundingFloor) {
  // F ≪ F_r (layer only, δ ≪ δ_r) to F ≫ F_r (Hertz), for three layers; the force to a few ulps
  // times the condition number κ = d ln F / d ln δ (the floor of any double inversion; the
  // Newton-in-F solver this replaced was 5e-14 off here), k_n to 1e-12
  for (const auto& [dr, fr] : {std::pair{kRough, kRoughF}, std::pair{1e-6, 0.05}, std::pair{1e-8, 5.0}}) {
    const RoughHertzNormal law{dr, fr};
    for (double lg = -3; lg <= 1.5; lg += 0.05) {
      const double delta = dr * std::pow(10.0, lg);
      double F, k;
      long_double_root(delta, dr, fr, F, k);
      const NormalResponse r = law(delta, kEs, kRs);
      const double kappa = delta * k / F;
      EXPECT_NEAR(r.force_N, F, 2e-15 * std::max(1.0, kappa) * F) << dr << " " << delta;
      EXPECT_NEAR(r.stiffness_N_per_m, k, 1e-12 * k) << dr << " " << delta;
      EXPECT_EQ(law.force(delta, kEs, kRs), r.force_N);
    }
  }
}

TEST(DemNormalLaw, ElasticEnergyIsTheIntegralOfTheForce) {
  const double delta = 3e-6;
  const System sys = pair_at_overlap(delta, rough_law());
  // Simpson quadrature of the law's force over [0, δ] (second method for ∫F dδ)
  const int m = 4000;
  double sum = 0;
  for (int k = 0; k <= m; ++k) {
    const double x = delta * k / m;
    const double f = laws::rough_hertz_force(x, kEs, kRs, kRough, kRoughF);
    sum += f * (k == 0 || k == m ? 1.0 : (k % 2 ? 4.0 : 2.0));
  }
  const double quadrature = sum * delta / (3.0 * m);
  EXPECT_NEAR(sys.packing_measures().elastic_energy_J, quadrature, 1e-6 * quadrature);
  // smooth Hertz: 2/5 F δ
  const System smooth = pair_at_overlap(delta, NormalLawSettings{});
  EXPECT_NEAR(smooth.packing_measures().elastic_energy_J, 0.4 * laws::hertz_force(delta, kEs, kRs) * delta,
              1e-12);
}

TEST(DemNormalLaw, UndampedRoughImpactConservesEnergy) {
  // head-on approach at 0.5 m/s (peak overlap ≈ δ_r: both regimes of the law): kinetic + elastic energy constant through the contact
  // (the force the integrator uses and the energy the measures report are one law)
  System sys = pair_at_overlap(-1e-7, rough_law(), 0.5);
  const double dt = sys.time_step();
  ASSERT_GT(dt, 0);
  const double e0 = sys.measures().kinetic_energy_J;
  double worst = 0, peak_elastic = 0;
  for (int k = 0; k < 40000; ++k) {
    sys.run(1);
    const PackingMeasures m = sys.packing_measures();
    const double e = m.step.kinetic_energy_J + m.elastic_energy_J;
    worst = std::max(worst, std::abs(e - e0) / e0);
    peak_elastic = std::max(peak_elastic, m.elastic_energy_J);
    if (m.step.contacts == 0 && peak_elastic > 0) break;
  }
  // the contact took (nearly) all the energy of the relative motion, ½ m* v²
  const double m1 = kRho * 4.0 / 3.0 * M_PI * kR1 * kR1 * kR1, m2 = kRho * 4.0 / 3.0 * M_PI * kR2 * kR2 * kR2;
  EXPECT_GT(peak_elastic, 0.95 * 0.5 * m1 * m2 / (m1 + m2) * 0.5 * 0.5);
  EXPECT_LT(worst, 2e-3);             // velocity Verlet: O(dt²) energy error
}

TEST(DemNormalLaw, StiffnessSlopeIsTheDerivativeOfTheStiffness) {
  const RoughHertzNormal rough{kRough, kRoughF};
  const HertzNormal hertz;
  for (double delta : {0.3e-6, 1.5e-6, 8e-6}) {
    const double h = 1e-4 * delta;
    const double fd = (rough(delta + h, kEs, kRs).stiffness_N_per_m - rough(delta - h, kEs, kRs).stiffness_N_per_m) /
                      (2 * h);
    EXPECT_NEAR(rough.stiffness_slope(delta, kEs, kRs), fd, 1e-5 * std::abs(fd)) << delta;
    // k_n = dF/dδ of the force curve itself
    const double dF = (rough(delta + h, kEs, kRs).force_N - rough(delta - h, kEs, kRs).force_N) / (2 * h);
    EXPECT_NEAR(rough(delta, kEs, kRs).stiffness_N_per_m, dF, 1e-6 * dF) << delta;
    // Hertz: d ln k_n/dδ = 1/(2δ)
    EXPECT_NEAR(hertz.stiffness_slope(delta, kEs, kRs) / hertz(delta, kEs, kRs).stiffness_N_per_m,
                0.5 / delta, 1e-12 / delta);
  }
}

TEST(DemNormalLaw, SettingsAreValidatedAndKeptInTheStateFile) {
  EXPECT_THROW(pair_at_overlap(1e-6, rough_law(-1e-6)), std::invalid_argument);
  EXPECT_THROW(pair_at_overlap(1e-6, rough_law(1e-6, 0.0)), std::invalid_argument);
  EXPECT_THROW(normal_law_kind("jkr"), std::invalid_argument);
  const System sys = pair_at_overlap(2e-6, rough_law());
  const auto path = std::filesystem::temp_directory_path() / ("graincal_test_normal_law_state_" + std::to_string(::getpid()) + ".h5");
  formats::write_dem_state(path.string(), to_state(sys));
  const System back = system_from_state(formats::read_dem_state(path.string()));
  std::filesystem::remove(path);
  EXPECT_EQ(back.settings().normal_law.kind, NormalLawSettings::Kind::rough_hertz);
  EXPECT_EQ(back.settings().normal_law.roughness_m, kRough);
  EXPECT_EQ(back.settings().normal_law.roughness_force_N, kRoughF);
  EXPECT_DOUBLE_EQ(engine_force(back), engine_force(sys));
}

namespace {

// 300 spheres of the default grading, E = 5 GPa (as tests/dem/gmax_test_sample.hpp),
// compressed from a gas with smooth Hertz to p1, then continued to p2 (successive
// pressures, as a lab sample). The rough sample starts from the smooth one at p1 (same
// positions and history, a System with the rough law), is re-compressed to p1 by the servo
// and continued to p2: the same fabric history, so the difference is the contact law.
struct Gp {
  double G1, G2, F1, F2;  // G (stick, triaxial) and mean contact force at p1, p2
};
CompressionSettings servo(double p) {
  CompressionSettings s;
  s.target_pressure_Pa = p;
  s.inertial_number = 9e-4;
  s.gas_strain_per_step = 3e-5;
  s.max_steps = 300000;
  return s;
}
void measure(System& sys, double p, double& G, double& F) {
  const CompressionReport r = compress_isotropic(sys, servo(p));
  EXPECT_NEAR(r.p_Pa, p, 0.05 * p) << r.failure;
  const ContactNetwork net = contact_network(sys);
  double fsum = 0;
  for (const auto& c : net.contacts) fsum += c.fn;
  const LinearResponseResult lr = linear_response(net);
  EXPECT_TRUE(lr.stick.valid) << lr.stick.note;
  G = lr.stick.G_triaxial_Pa;
  F = fsum / double(net.contacts.size());
}
std::pair<Gp, Gp> smooth_and_rough_G(const NormalLawSettings& rough, double p1, double p2) {
  const auto d = sample_diameters(default_grading(), 300, 5);
  LooseGas g = make_loose_gas(d, 0.3, 5);
  EngineSettings e;
  e.threads = 1;
  const std::vector<Material> mat{Material{5e9, 0.12, 0.23, 2650.0}};
  System smooth(g.cell, std::move(g.particles), mat, e);
  Gp s{}, r{};
  measure(smooth, p1, s.G1, s.F1);
  EngineSettings er = e;
  er.normal_law = rough;
  Particles start = smooth.particles();
  System rs(smooth.cell(), start, mat, er);
  rs.set_contacts(smooth.contacts());
  measure(rs, p1, r.G1, r.F1);
  measure(smooth, p2, s.G2, s.F2);
  measure(rs, p2, r.G2, r.F2);
  return {s, r};
}

}  // namespace

TEST(DemNormalLaw, RoughPackingIsSofterAtLowPressureAndItsExponentRises) {
  const double p1 = 25e3, p2 = 100e3;
  // δ_r, F_r chosen so that at 25 kPa (mean contact force ≈ 0.05 N) the asperity layer is
  // about as compliant as the Hertz bulk and at 100 kPa mostly flattened
  const NormalLawSettings rough = rough_law(1.0e-6, 0.05);
  const auto [s, r] = smooth_and_rough_G(rough, p1, p2);
  const double n_smooth = std::log(s.G2 / s.G1) / std::log(p2 / p1);
  const double n_rough = std::log(r.G2 / r.G1) / std::log(p2 / p1);
  // the contact law's own trend at the packing's mean forces: k_n ∝ F^{n_c}
  const double Es = effective_modulus(5e9, 0.12), Rs = 0.5 * 0.5 * 1.77e-3;
  auto kn = [&](double F, double dr) { return laws::rough_hertz_stiffness_at_force(F, Es, Rs, dr, 0.05); };
  const double nc_smooth = std::log(kn(r.F2, 0.0) / kn(r.F1, 0.0)) / std::log(r.F2 / r.F1);
  const double nc_rough = std::log(kn(r.F2, 1.0e-6) / kn(r.F1, 1.0e-6)) / std::log(r.F2 / r.F1);
  std::printf("G smooth %.4g %.4g (n %.3f)  rough %.4g %.4g (n %.3f); contact n_c smooth %.3f rough %.3f\n", s.G1,
              s.G2, n_smooth, r.G1, r.G2, n_rough, nc_smooth, nc_rough);
  EXPECT_NEAR(nc_smooth, 1.0 / 3.0, 1e-9);  // Hertz k_n ∝ F^{1/3}
  EXPECT_GT(nc_rough, nc_smooth + 0.1);      // the law's trend
  EXPECT_LT(r.G1, 0.85 * s.G1);              // softer at low p′
  EXPECT_GT(r.G2 / s.G2, r.G1 / s.G1);       // and less so at higher p′
  EXPECT_GT(n_rough, n_smooth + 0.05);       // the packing's exponent rises, as the law's
}

// ---- linear_hertz (lib/laws/linear_hertz.hpp): chosen by name only, no code of its own here --

namespace {

constexpr double kLinearLimit = 0.15;  // F_c, N

NormalLawSettings linear_law(double Fc = kLinearLimit) {
  return normal_law_settings("linear_hertz", {{"linear_limit_force_N", Fc}});
}

// The analytic curve, written out here from its definition (linear with Hertz's tangent at
// F_c, Hertz above, C¹ at F_c): δ_c = (3F_c/(4E*√R*))^{2/3}, k_c = 2E*√(R*δ_c),
// F = k_c δ for δ ≤ F_c/k_c, else (4/3)E*√R*(δ − δ_s)^{3/2} with δ_s = F_c/k_c − δ_c.
struct LinearHertzCurve {
  double dc, kc, dL, shift;
  explicit LinearHertzCurve(double Fc) {
    dc = std::pow(3.0 * Fc / (4.0 * kEs * std::sqrt(kRs)), 2.0 / 3.0);
    kc = 2.0 * kEs * std::sqrt(kRs * dc);
    dL = Fc / kc;
    shift = dL - dc;
  }
  double force(double d) const {
    return d <= dL ? kc * d : 4.0 / 3.0 * kEs * std::sqrt(kRs) * std::pow(d - shift, 1.5);
  }
  double stiffness(double d) const { return d <= dL ? kc : 2.0 * kEs * std::sqrt(kRs * (d - shift)); }
};

}  // namespace

TEST(DemNormalLaw, TwoSphereLinearHertzFollowsItsAnalyticCurve) {
  const LinearHertzCurve curve(kLinearLimit);
  EXPECT_NEAR(curve.dL, 2.0 / 3.0 * curve.dc, 1e-15);  // the join of a C¹ curve
  for (double f : {0.02, 0.3, 0.9, 0.999, 1.0, 1.001, 1.5, 4.0, 30.0}) {  // δ / δ_L
    const double delta = f * curve.dL;
    const System sys = pair_at_overlap(delta, linear_law());
    const double F = engine_force(sys);
    // the engine's overlap R1 + R2 − |x_j − x_i| carries the rounding of mm positions (~1e-19 m)
    const double tol = 1e-12 + 1e-18 / delta;
    EXPECT_NEAR(F, curve.force(delta), tol * curve.force(delta)) << f;
    // the linear response's contact: k_n from the law, k_t = 8 G* a with a = k_n / (2E*)
    const ContactNetwork net = contact_network(sys);
    ASSERT_EQ(net.contacts.size(), 1u);
    EXPECT_NEAR(net.contacts[0].kn, curve.stiffness(delta), tol * curve.stiffness(delta)) << f;
    const double G_star = effective_shear_modulus(kE, kNu);
    EXPECT_NEAR(net.contacts[0].kt, 8.0 * G_star * curve.stiffness(delta) / (2.0 * kEs),
                1e-12 * net.contacts[0].kt);
  }
  // force and slope continuous at the threshold: one-sided values 1e-9 δ_L apart agree
  const double h = 1e-9 * curve.dL;
  const LinearHertzCurve& c = curve;
  const auto law = laws::LinearHertzLaw{kLinearLimit};
  EXPECT_NEAR(law(c.dL + h, kEs, kRs).force_N, law(c.dL - h, kEs, kRs).force_N, 3e-9 * kLinearLimit);
  EXPECT_NEAR(law(c.dL + h, kEs, kRs).stiffness_N_per_m / law(c.dL - h, kEs, kRs).stiffness_N_per_m, 1.0, 1e-8);
}

TEST(DemNormalLaw, UndampedLinearHertzImpactConservesEnergyAcrossTheThreshold) {
  // the impact's peak force (~0.8 N) is well above F_c: the contact passes the join twice
  System sys = pair_at_overlap(-1e-7, linear_law(), 0.5);
  const double e0 = sys.measures().kinetic_energy_J;
  double worst = 0, peak_force = 0;
  for (int k = 0; k < 40000; ++k) {
    sys.run(1);
    const PackingMeasures m = sys.packing_measures();
    worst = std::max(worst, std::abs(m.step.kinetic_energy_J + m.elastic_energy_J - e0) / e0);
    peak_force = std::max(peak_force, engine_force(sys));
    if (m.step.contacts == 0 && peak_force > 0) break;
  }
  EXPECT_GT(peak_force, 3 * kLinearLimit);
  EXPECT_LT(worst, 2e-3);  // velocity Verlet: O(dt²), as the rough and smooth laws
}

TEST(DemNormalLaw, LinearHertzIsKeptInTheStateFile) {
  const System sys = pair_at_overlap(0.5 * LinearHertzCurve(kLinearLimit).dL, linear_law());
  const formats::DemState st = to_state(sys);
  EXPECT_EQ(st.text.at("normal_law"), "linear_hertz");
  EXPECT_EQ(st.run.at("linear_limit_force_N"), kLinearLimit);
  EXPECT_EQ(st.run.count("roughness_m"), 0u);
  const System back = system_from_state(st);
  EXPECT_EQ(std::string(to_string(back.settings().normal_law.kind)), "linear_hertz");
  EXPECT_EQ(normal_law_values(back.settings().normal_law).at("linear_limit_force_N"), kLinearLimit);
  EXPECT_DOUBLE_EQ(engine_force(back), engine_force(sys));
  EXPECT_THROW(linear_law(0.0), std::invalid_argument);  // F_c outside its spec
  EXPECT_THROW(normal_law_settings("linear_hertz", {{"roughness_m", 1e-7}}), std::invalid_argument);
}
