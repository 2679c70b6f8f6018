// Reversible part of a normal test's asperity layer (lib/pipeline/asperity_reversibility):
// a crushed layer (the virtual apparatus: crushing is permanent) reads ≈ 0, an elastic one
// (loading and unloading on the same rough-Hertz curve) reads 1.
#include <gtest/gtest.h>

#include <cmath>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/rough_hertz.hpp"
#include "lib/pipeline/asperity_reversibility.hpp"

using namespace graincal;

TEST(PipelineAsperityReversibility, ACrushedLayerComesBackNotAtAll) {
  apparatus::Config c = apparatus::lbs_normal_test(4);
  c.grain.plastic_offset_m = 0.45e-6;
  c.grain.asperity_crush_force_N = 0.25;
  c.normal.max_force_N = 8.0;
  const auto run = apparatus::simulate_apparatus(c);
  const auto r = pipeline::measure_asperity_reversibility(run.log, 0.45e-6, 0.25);
  ASSERT_TRUE(r.usable) << r.note;
  // plastic: the unloading branch sits δ0(e^{-1} − e^{-32}) = 0.166 µm to the right at F_y
  EXPECT_NEAR(r.hysteresis_if_plastic_m, 0.45e-6 * (std::exp(-1.0) - std::exp(-r.max_force_N / 0.25)), 1e-12);
  EXPECT_NEAR(r.reversible_fraction, 0.0, 0.15);  // noise 3.5 nm and 10 nm resolution on 166 nm
}

TEST(PipelineAsperityReversibility, AnElasticLayerComesBackInFull) {
  const double E_star = effective_modulus(62e9, 0.12), R_star = effective_radius(0.72e-3, 0.81e-3);
  ApparatusLog log;
  log.test = TestKind::normal;
  auto add = [&](double F, double t) {
    log.time_s.push_back(t);
    log.normal_force_N.push_back(F);
    log.normal_disp_m.push_back(2e-6 + laws::rough_hertz_displacement(F, E_star, R_star, 0.45e-6, 0.25));
  };
  double t = 0;
  for (int i = 0; i <= 800; ++i) add(8.0 * i / 800.0, t++);
  for (int i = 799; i >= 0; --i) add(8.0 * i / 800.0, t++);
  const auto r = pipeline::measure_asperity_reversibility(log, 0.45e-6, 0.25);
  ASSERT_TRUE(r.usable) << r.note;
  EXPECT_NEAR(r.reversible_fraction, 1.0, 0.02);
}

TEST(PipelineAsperityReversibility, SaysWhyWhenItCannotTell) {
  ApparatusLog log;
  for (int i = 0; i <= 100; ++i) log.normal_force_N.push_back(0.005 * i), log.normal_disp_m.push_back(1e-8 * i);
  EXPECT_FALSE(pipeline::measure_asperity_reversibility(log, 0.45e-6, 0.25).usable);  // peak 0.5 N < 3 F_y
  EXPECT_FALSE(pipeline::measure_asperity_reversibility(log, 0.0, 0.25).usable);
}
