// The law protocol: every registered normal law (lib/laws/normal_law_registry.hpp) runs
// through the same driver, over a family of seeds (E, R* and the law's own parameters drawn
// inside their specs), on a load–unload path of forces:
//   inversion   F(δ(F)) = F to 1e-12 relative (the explicit δ(F) against the law's F(δ))
//   derivative  dδ/dF against a central finite difference of δ(F)
//   stiffness   the DEM policy's k_n against 1/(dδ/dF) and the law's stiffness_at_force;
//               its dk_n/dδ against a finite difference of k_n
//   energy      U(δ) against Simpson quadrature of ∫₀^δ F dδ′ (a second method)
//   Hertz limit k_n → 2E*a, a = √(R* δ_H(F)), once F is far above the law's force scales
// A new row is checked by this file without an edit here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/normal_law_registry.hpp"
#include "lib/laws/registry.hpp"

using namespace graincal;
using namespace graincal::laws;

namespace {

struct Case {
  double E_star, R_star;
  NormalLawParameters p{};
  double force_scale = 0;  // the largest of the law's parameters in N (0: none)
};

// E 10–200 GPa, R* 0.1–2 mm, each parameter log-uniform over [scale/20, 5 scale] within its
// spec (a spec lower bound of 0 included as a second, exact case for the first seed).
template <class Row>
Case draw(std::mt19937_64& rng, int seed) {
  auto log_uniform = [&](double lo, double hi) {
    return std::exp(std::uniform_real_distribution<double>(std::log(lo), std::log(hi))(rng));
  };
  Case c;
  c.E_star = effective_modulus(log_uniform(10e9, 200e9), 0.12);
  c.R_star = log_uniform(0.1e-3, 2e-3);
  for (std::size_t k = 0; k < Row::parameters.size(); ++k) {
    const ParameterSpec& s = Row::parameters[k];
    const double lo = std::max(s.lower, s.scale / 20), hi = std::min(s.upper, 5 * s.scale);
    c.p[k] = seed == 0 && s.lower == 0 && !s.lower_open ? 0.0 : log_uniform(lo, hi);
    EXPECT_TRUE(s.admits(c.p[k])) << Row::name << " " << s.name;
    if (s.unit == "N") c.force_scale = std::max(c.force_scale, c.p[k]);
  }
  return c;
}

// Forces of a load–unload path: 1 mN up to 20 N and back.
std::vector<double> load_unload_forces() {
  std::vector<double> up, path;
  for (double F = 1e-3; F <= 20.0; F *= 1.25) up.push_back(F);
  path = up;
  path.insert(path.end(), up.rbegin(), up.rend());
  return path;
}

template <class Row>
void run_protocol(int seeds) {
  std::mt19937_64 rng(17);
  const std::vector<double> path = load_unload_forces();
  double worst_inversion = 0, worst_compliance = 0, worst_energy = 0, worst_limit = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    const Case c = draw<Row>(rng, seed);
    const double* p = c.p.data();
    const Row policy = Row::from(p);
    for (double F : path) {
      const double delta = Row::displacement_at_force(F, c.E_star, c.R_star, p);
      ASSERT_GT(delta, 0.0) << Row::name << " F " << F;
      const double back = Row::force_at_displacement(delta, c.E_star, c.R_star, p);
      worst_inversion = std::max(worst_inversion, std::abs(back - F) / F);
      EXPECT_NEAR(back, F, 1e-12 * F) << Row::name << " seed " << seed << " F " << F;

      // dδ/dF: central difference in F (step 1e-5 F; a join, where one-sided slopes agree
      // only for a C¹ law, is where this would catch a kink)
      const double h = 1e-5 * F;
      const double fd = (Row::displacement_at_force(F + h, c.E_star, c.R_star, p) -
                         Row::displacement_at_force(F - h, c.E_star, c.R_star, p)) /
                        (2 * h);
      const double C = Row::compliance_at_force(F, c.E_star, c.R_star, p);
      worst_compliance = std::max(worst_compliance, std::abs(C / fd - 1));
      EXPECT_NEAR(C / fd, 1.0, 1e-6) << Row::name << " seed " << seed << " F " << F;

      // the DEM policy at δ: the same force, k_n = 1/C = stiffness_at_force(F)
      const NormalResponse r = policy(delta, c.E_star, c.R_star);
      EXPECT_NEAR(r.force_N, F, 1e-12 * F) << Row::name << " F " << F;
      EXPECT_NEAR(r.stiffness_N_per_m * C, 1.0, 1e-9) << Row::name << " F " << F;
      EXPECT_NEAR(Row::stiffness_at_force(F, c.E_star, c.R_star, p) * C, 1.0, 1e-9) << Row::name << " F " << F;
      EXPECT_NEAR(r.contact_radius_m, r.stiffness_N_per_m / (2 * c.E_star), 1e-15 * r.contact_radius_m);
      const double hd = 1e-5 * delta;
      const double dk = (policy(delta + hd, c.E_star, c.R_star).stiffness_N_per_m -
                         policy(delta - hd, c.E_star, c.R_star).stiffness_N_per_m) /
                        (2 * hd);
      const double slope = policy.stiffness_slope(delta, c.E_star, c.R_star);
      EXPECT_NEAR(slope, dk, 1e-4 * std::abs(dk) + 1e-6 * r.stiffness_N_per_m / delta) << Row::name << " F " << F;
    }
    // energy at a few overlaps of the path: Simpson in t = √δ′ (F(t²)·2t is smooth at 0)
    for (double F : {2e-3, 0.05, 0.4, 3.0, 15.0}) {
      const double delta = Row::displacement_at_force(F, c.E_star, c.R_star, p);
      const int m = 4000;
      const double tmax = std::sqrt(delta);
      double sum = 0;
      for (int k = 0; k <= m; ++k) {
        const double t = tmax * k / m;
        const double f = Row::force_at_displacement(t * t, c.E_star, c.R_star, p) * 2 * t;
        sum += f * (k == 0 || k == m ? 1.0 : (k % 2 ? 4.0 : 2.0));
      }
      const double quadrature = sum * tmax / (3.0 * m);
      const double U = Row::energy_at_displacement(delta, c.E_star, c.R_star, p);
      worst_energy = std::max(worst_energy, std::abs(U / quadrature - 1));
      EXPECT_NEAR(U, quadrature, 1e-8 * quadrature) << Row::name << " seed " << seed << " F " << F;
      EXPECT_EQ(policy.elastic_energy(delta, c.E_star, c.R_star), U) << Row::name;
    }
    // the Hertz limit: k_n = 2E*a with a = √(R* δ_H(F)) far above the law's force scales
    const double F_big = 40 * std::max(c.force_scale, 1.0);
    const double a = std::sqrt(c.R_star * hertz_overlap_at_force(F_big, c.E_star, c.R_star));
    const double k = Row::stiffness_at_force(F_big, c.E_star, c.R_star, p);
    worst_limit = std::max(worst_limit, std::abs(k / (2 * c.E_star * a) - 1));
    EXPECT_NEAR(k / (2 * c.E_star * a), 1.0, 1e-9) << Row::name << " seed " << seed;
  }
  std::printf("%-14s %d seeds: worst |F(d(F))/F - 1| %.1e, |C/fd - 1| %.1e, |U/quad - 1| %.1e, Hertz limit %.1e\n",
              std::string(Row::name).c_str(), seeds, worst_inversion, worst_compliance, worst_energy, worst_limit);
}

template <class... Rows>
void run_every_row(NormalLawList<Rows...>, int seeds) {
  (run_protocol<Rows>(seeds), ...);
}

}  // namespace

TEST(LawsProtocol, EveryNormalLawPassesTheSameDriver) { run_every_row(NormalLawRows{}, 20); }

TEST(LawsProtocol, EveryRowIsComplete) {
  // each row: a unique name, a formula, specs with unit, meaning, a default inside the range,
  // an answer for each of the three engines, and a run-time ContactLaw of the same name
  std::vector<std::string> names;
  LawContext ctx{ContactGeometry(0.72e-3, 0.81e-3, 0.12), 0.0};
  for (const NormalLawRow& row : normal_law_rows()) {
    EXPECT_EQ(std::count(names.begin(), names.end(), std::string(row.name)), 0) << row.name;
    names.emplace_back(row.name);
    EXPECT_FALSE(row.formula.empty()) << row.name;
    for (const ParameterSpec& s : row.parameters) {
      EXPECT_FALSE(s.unit.empty()) << s.name;
      EXPECT_FALSE(s.meaning.empty()) << s.name;
      EXPECT_TRUE(s.admits(s.default_value)) << row.name << " " << s.name << " default " << s.default_value;
      if (s.unit != "1") EXPECT_TRUE(s.name.ends_with("_" + std::string(s.unit))) << s.name << ": the unit is part of the name";
    }
    for (const char* engine : {"lammps", "liggghts", "yade"}) {
      const EngineExpression* e = row.engine(engine);
      ASSERT_NE(e, nullptr) << row.name << " says nothing about " << engine;
      EXPECT_FALSE(e->how.empty()) << row.name << " " << engine;
    }
    EXPECT_EQ(normal_law_index(row.name), std::size_t(&row - normal_law_rows().data()));
    ParameterValues v{{"E_Pa", 62e9}};
    for (const ParameterSpec& s : row.parameters) v[std::string(s.name)] = s.default_value;
    const auto law = make_law(row.name, v, ctx);
    EXPECT_EQ(std::string(law->name()), std::string(row.name));
    EXPECT_GT(law->force(1e-6), 0.0) << row.name;
  }
  try {
    normal_law_index("jkr");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("linear_hertz"), std::string::npos) << e.what();
  }
}

TEST(LawsProtocol, LinearHertzIsContinuousWithItsSlopeAtTheJoin) {
  // F and dF/dδ on either side of δ_L = F_c / k_c agree; below, F/δ is constant (linear);
  // above, the curve is Hertz's of the same E about a shifted origin
  const double Es = effective_modulus(62e9, 0.12), Rs = 0.38e-3, Fc = 0.2;
  const double p[1] = {Fc};
  const double dL = LinearHertzLaw::displacement_at_force(Fc, Es, Rs, p);
  const double h = 1e-7 * dL;
  const double below = LinearHertzLaw::force_at_displacement(dL - h, Es, Rs, p);
  const double above = LinearHertzLaw::force_at_displacement(dL + h, Es, Rs, p);
  const double k_below = 1 / LinearHertzLaw::compliance_at_force(below, Es, Rs, p);
  const double k_above = 1 / LinearHertzLaw::compliance_at_force(above, Es, Rs, p);
  EXPECT_NEAR((above - below) / (2 * h), k_below, 1e-5 * k_below);
  EXPECT_NEAR(k_above / k_below, 1.0, 1e-6);
  const double F1 = LinearHertzLaw::force_at_displacement(0.2 * dL, Es, Rs, p);
  const double F2 = LinearHertzLaw::force_at_displacement(0.7 * dL, Es, Rs, p);
  EXPECT_NEAR(F1 / (0.2 * dL), F2 / (0.7 * dL), 1e-12 * F2 / dL);
  // above the join: Hertz stiffness at the same force (2E*a(F)), not the linear one
  EXPECT_NEAR(LinearHertzLaw::stiffness_at_force(5 * Fc, Es, Rs, p),
              hertz_tangent_stiffness(hertz_overlap_at_force(5 * Fc, Es, Rs), Es, Rs), 1e-9 * k_below);
}

TEST(LawsProtocol, AsperityLayerDerivativesMatchTheTemplatedKernel) {
  // the double kernel with derivatives (for analytic Jacobians) against the templated value
  // and central differences of it, over a family of layers and forces
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 200; ++k) {
    const double dr = 1e-8 * std::pow(1e3, u(rng)), fr = 1e-3 * std::pow(1e4, u(rng)), F = 1e-3 * std::pow(2e4, u(rng));
    const AsperityLayerValue v = asperity_layer_with_derivatives(F, dr, 1 / fr);
    EXPECT_NEAR(v.value, asperity_layer_compression(F, dr, fr), 1e-15 * dr);
    const double hr = 1e-6 * dr, hf = 1e-6 * fr;
    const double fd_r = (asperity_layer_compression(F, dr + hr, fr) - asperity_layer_compression(F, dr - hr, fr)) / (2 * hr);
    const double fd_f = (asperity_layer_compression(F, dr, fr + hf) - asperity_layer_compression(F, dr, fr - hf)) / (2 * hf);
    EXPECT_NEAR(v.d_roughness, fd_r, 1e-7 * std::max(1.0, std::abs(fd_r)));
    EXPECT_NEAR(v.d_roughness_force, fd_f, 1e-6 * std::abs(fd_f) + 1e-9 * dr / fr);
  }
  EXPECT_EQ(asperity_layer_with_derivatives(0.0, 1e-6, 4.0).value, 0.0);
}
