// Isotropic compression: a sample called READY is isotropic. Over several seeds, every READY
// sample has each PRINCIPAL stress within the stress tolerance of p′_target and q/p′ < 1%,
// with σ recomputed here from the contacts (not the engine's accumulated stress):
//   σ_ij = (1/V) Σ_c f_i l_j,   f = F_n n − k_t ξ  (the force of a on b, l = x_b − x_a)
// F_n = (4/3) E* √R* δ^{3/2} (Hertz) from the positions and radii, k_t = 8 G* a (Mindlin) and ξ
// the contact history's tangential spring. The viscous part of the forces is left out (at
// rest it is far below the tolerance); the engine's σ is checked against this one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include <Eigen/Dense>

#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

using namespace graincal::dem;
namespace laws = graincal::laws;

namespace {

// The force of a on b at one contact (Hertz normal, Mindlin spring from the history).
Eigen::Vector3d contact_force_on_b(const Eigen::Vector3d& l, double ra, double rb, const Material& ma,
                                   const Material& mb, const ContactRecord& c) {
  const double delta = ra + rb - l.norm();
  const double E = graincal::effective_modulus(ma.E_Pa, ma.poisson, mb.E_Pa, mb.poisson);
  const double G = graincal::effective_shear_modulus(ma.E_Pa, ma.poisson, mb.E_Pa, mb.poisson);
  const double R = graincal::effective_radius(ra, rb);
  const double kt = laws::mindlin_no_slip_stiffness(G, laws::hertz_contact_radius(delta, R));
  return laws::hertz_force(delta, E, R) * l.normalized() - kt * Eigen::Vector3d(c.xi_x, c.xi_y, c.xi_z);
}

// Love–Weber stress of the contacts, symmetric part, compression positive.
Eigen::Matrix3d contact_stress(const System& sys) {
  const Particles& p = sys.particles();
  std::unordered_map<std::uint32_t, std::size_t> row;
  for (std::size_t k = 0; k < p.size(); ++k) row[p.id[k]] = k;
  const Eigen::Matrix3d h = sys.cell().h, hinv = h.inverse();
  Eigen::Matrix3d sig = Eigen::Matrix3d::Zero();
  for (const ContactRecord& c : sys.contacts()) {
    const std::size_t a = row.at(c.id_a), b = row.at(c.id_b);
    Eigen::Vector3d s = hinv * Eigen::Vector3d(p.x[b] - p.x[a], p.y[b] - p.y[a], p.z[b] - p.z[a]);
    for (int k = 0; k < 3; ++k) s[k] -= std::round(s[k]);  // minimum image
    const Eigen::Vector3d l = h * s;
    if (!(l.norm() < p.radius[a] + p.radius[b])) continue;
    const auto& mat = sys.materials();
    sig += contact_force_on_b(l, p.radius[a], p.radius[b], mat[p.material[a]], mat[p.material[b]], c) *
           l.transpose();
  }
  sig /= sys.cell().volume();
  return 0.5 * (sig + sig.transpose());
}

double deviator(const Eigen::Matrix3d& sig) {
  const Eigen::Matrix3d s = sig - sig.trace() / 3.0 * Eigen::Matrix3d::Identity();
  return std::sqrt(1.5 * (s.array() * s.array()).sum());
}

struct Prepared {
  System sys;
  CompressionReport report;
};

// `dem prepare`'s settings (quartz, μ 0.23, I 8e-4), with a faster gas stage.
Prepared prepare(std::size_t n, std::uint64_t seed) {
  const auto d = sample_diameters(default_grading(), n, seed);
  LooseGas g = make_loose_gas(d, 0.3, seed);
  EngineSettings e;
  e.threads = 1;
  System sys(g.cell, std::move(g.particles), {Material{50e9, 0.12, 0.23, 2650.0}}, e);
  CompressionSettings s;
  s.target_pressure_Pa = 1.0e5;
  s.inertial_number = 8e-4;
  s.gas_strain_per_step = 3e-5;
  s.max_steps = 600000;
  const CompressionReport r = compress_isotropic(sys, s);
  return {std::move(sys), r};
}

}  // namespace

TEST(IsotropicCompression, EveryReadySampleHasItsPrincipalStressesOnTarget) {
  const double target = 1.0e5, tol = CompressionSettings{}.stress_tolerance;
  int ready = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Prepared run = prepare(seed % 2 ? 300 : 400, seed);
    const System& sys = run.sys;
    const CompressionReport& r = run.report;
    const Eigen::Matrix3d sig = contact_stress(sys);
    const Eigen::Vector3d lam = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(sig).eigenvalues();
    const double p = sig.trace() / 3.0, q = deviator(sig);
    double err = 0;
    for (int k = 0; k < 3; ++k) err = std::max(err, std::abs(lam[k] - target) / target);
    std::printf("  seed %llu, %zu spheres: %s after %ld steps; principal %.1f %.1f %.1f Pa, q/p' %.3f%%, "
                "max principal error %.3f%% (report: %.3f%%)\n",
                static_cast<unsigned long long>(seed), sys.particles().size(), r.converged ? "READY" : "NOT READY",
                r.steps, lam[0], lam[1], lam[2], 100 * q / p, 100 * err, 100 * r.max_stress_error);
    // The recomputed σ is the engine's (the left-out viscous forces are negligible at rest).
    const Eigen::Matrix3d& engine = sys.measures().stress_Pa;
    EXPECT_LT((sig - 0.5 * (engine + engine.transpose())).cwiseAbs().maxCoeff(), 1e-4 * target) << seed;
    // The report's principal stresses (largest first) and q/p′ are these.
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r.principal_stress_Pa[k], lam[2 - k], 1e-4 * target) << seed;
    EXPECT_NEAR(r.q_over_p, q / p, 1e-4) << seed;
    if (!r.converged) continue;
    ++ready;
    EXPECT_LT(err, tol) << "seed " << seed;
    EXPECT_LT(q / p, 0.01) << "seed " << seed;
  }
  EXPECT_GE(ready, 4) << "a criterion that is never met would pass the checks above";
}
