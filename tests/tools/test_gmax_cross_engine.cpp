// G_max of one packing from OUR DEM core in LAMMPS, LIGGGHTS and YADE against GrainCal's
// linear response on the identical state (issue 6: "with --stick, within 5% of LAMMPS on
// the same packing with the probe of in.gmax3 and μ raised to 1000 after preparation";
// issue 7: "the exported LAMMPS deck's G_max agrees with the DEM core's on the same state
// within 5% with sliding suppressed in both; with friction on, report the difference").
//
// The packings are committed states made by `graincal dem prepare` (tests/data/dem/README.md
// gives the commands). What makes the comparison fair: an engine's data file carries no
// contact history, so an exported packing starts with every tangential spring at zero and
// is out of balance by the tangential forces it had. Each deck therefore relaxes the
// packing at fixed volume first and writes the relaxed packing (relaxed.data) before the
// probe; GrainCal's linear response is computed on THAT state, read back, with sliding
// suppressed (the --stick linear response), in the same strain mode as the engine's probe:
//   LAMMPS, YADE  simple shear xy:   G = C_66 (Voigt xy, engineering shear)
//   LIGGGHTS      pure shear x–y:    G = (C_11 + C_22 − C_12 − C_21)/4
// The engines probe with μ = 1000 (sliding suppressed) after relaxing at the file's μ. The
// linear response on the original state (with its own springs) is printed beside, to show
// what the lost history changes. With friction on (LAMMPS, μ = 0.23 in the probe), the
// difference to the sticking value is reported and only checked for its sign.
// A missing engine fails under ./tools/check and skips, saying which, elsewhere
// (GRAINCAL_REQUIRE_PEER, tests/test_data.hpp).
#include <gtest/gtest.h>

#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "data_formats/lammps/lammps_data_reader.hpp"
#include "data_formats/state/dem_state.hpp"
#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/gmax/strain_probe.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "tests/dem/rattlers_reference.hpp"
#include "tests/tools/run_command.hpp"
#include "tests/test_data.hpp"

namespace graincal {
namespace {

namespace fs = std::filesystem;
using testing::run_shell;

const std::string kData = std::string(GRAINCAL_SOURCE_DIR) + "/tests/data/dem/";
const std::string kMpi = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np 2 ";


std::string tail(const std::string& s, std::size_t n = 4000) { return s.size() > n ? s.substr(s.size() - n) : s; }

std::map<std::string, double> parse_marker(const std::string& out, const std::string& marker) {
  return graincal::testing::parse_marker_line(out, marker);
}

std::string marker_word(const std::string& out, const std::string& marker) {
  const auto at = out.find(marker + " ");
  if (at == std::string::npos) return "";
  std::istringstream in(out.substr(at + marker.size() + 1));
  std::string w;
  in >> w;
  return w;
}

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal_xengine_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

double run_value(const formats::DemState& s, const char* key) {
  const auto it = s.run.find(key);
  if (it == s.run.end()) throw std::runtime_error(std::string("state has no run parameter ") + key);
  return it->second;
}

// The parameter file of the state's own material: the deck then runs the law the state was made with.
std::string params_of(const formats::DemState& s, const fs::path& dir) {
  const fs::path p = dir / "p.toml";
  std::ofstream(p) << "format = \"graincal-dem-params\"\nversion = 1\n[material]\nE_Pa = " << run_value(s, "E_Pa")
                   << "\npoisson = " << run_value(s, "poisson") << "\ndensity_kg_m3 = " << s.density_kg_m3.at(0)
                   << "\n[friction]\nmu = " << run_value(s, "mu") << "\n[damping]\nrestitution = "
                   << run_value(s, "restitution") << "\n";
  return p.string();
}

// GrainCal's linear response (all contacts sticking) of a packing written by an engine.
dem::LinearResponseResult ours_on_data_file(const fs::path& data, const formats::DemState& original, double* p_Pa) {
  formats::LammpsData d = formats::read_lammps_data(data.string());
  d.state.run = original.run;
  d.state.dt_s = original.dt_s;
  const dem::System sys = dem::system_from_state(d.state, 1);
  const dem::ContactNetwork net = dem::contact_network(sys);
  if (p_Pa) *p_Pa = dem::network_stress(net).trace() / 3.0;
  dem::LinearResponseSettings s;
  s.active_set = false;
  return dem::linear_response(net, s);
}

// ... and of the committed 2,000-sphere state itself, with its own springs (computed once).
const dem::LinearResponseResult& ours_on_p2000() {
  static const dem::LinearResponseResult r = [] {
    const dem::System sys = dem::system_from_state(formats::read_dem_state(kData + "p2000_100kPa.h5"), 1);
    dem::LinearResponseSettings s;
    s.active_set = false;
    return dem::linear_response(sys, s);
  }();
  return r;
}

double simple_shear_xy(const dem::Voigt6& C) { return C(5, 5); }
double pure_shear_xy(const dem::Voigt6& C) { return 0.25 * (C(0, 0) + C(1, 1) - C(0, 1) - C(1, 0)); }

struct EngineGmax {
  std::map<std::string, double> g;
  std::string mode;
};

EngineGmax run_deck(const std::string& command) {
  const auto r = run_shell(command);
  EngineGmax e;
  EXPECT_EQ(r.exit_code, 0) << command << "\n" << tail(r.output);
  e.g = parse_marker(r.output, "GRAINCAL_GMAX");
  e.mode = marker_word(r.output, "GRAINCAL_GMAX_MODE");
  EXPECT_TRUE(e.g.count("G_Pa")) << command << "\n" << tail(r.output);
  return e;
}

std::string export_deck(const std::string& state, const std::string& engine, const fs::path& dir, long relax, long ramp,
                        const formats::DemState& st) {
  std::ostringstream c;
  c << "'" << GRAINCAL_EXE << "' export " << params_of(st, dir) << " --engine " << engine << " --state " << state
    << " --out " << (dir / engine).string() << " --relax-steps " << relax << " --ramp-steps " << ramp;
  const auto r = run_shell(c.str());
  EXPECT_EQ(r.exit_code, 0) << c.str() << "\n" << r.output;
  return (dir / engine).string();
}

// ---------------------------------------------------------------------------------------
// LAMMPS, 2,000 spheres at 100 kPa (E 50 GPa, μ 0.23): one test for issue 6 and issue 7.
TEST(GmaxCrossEngine, LammpsStickWithinFivePercentOfOurLinearResponseOnTheSameState) {
  GRAINCAL_REQUIRE_PEER("lmp");
  const std::string state_path = kData + "p2000_100kPa.h5";
  const formats::DemState st = formats::read_dem_state(state_path);
  ASSERT_EQ(st.particles(), 2000u);
  // a cuboid cell: LAMMPS' box axes are the state's (no rotation of C needed)
  for (int k : {1, 2, 3, 5, 6, 7}) ASSERT_EQ(st.cell_m[k], 0.0);
  const fs::path dir = scratch("lammps");
  const std::string deck = export_deck(state_path, "lammps", dir, 3000, 3000, st);

  // sliding suppressed in the probe (μ 1000), 2 MPI ranks
  const std::string no_mpi = graincal::test::missing_peer("mpirun");
  if (!no_mpi.empty() && graincal::test::peers_required()) ADD_FAILURE() << no_mpi;
  if (!no_mpi.empty()) std::printf("[  SKIPPED ] 2 MPI ranks: %s; LAMMPS runs serially\n", no_mpi.c_str());
  const std::string launcher = no_mpi.empty() ? kMpi : "";
  const EngineGmax stick =
      run_deck("cd " + deck + " && " + launcher + "lmp -in in.graincal -var mu_probe 1000 -log none -echo none");
  ASSERT_TRUE(stick.g.count("G_Pa"));
  EXPECT_EQ(stick.mode, "simple_shear_xy");
  EXPECT_EQ(stick.g.at("atoms"), 2000);
  double p_relaxed = 0;
  const dem::LinearResponseResult relaxed = ours_on_data_file(fs::path(deck) / "relaxed.data", st, &p_relaxed);
  ASSERT_TRUE(relaxed.stick.valid) << relaxed.stick.note;
  // the same state: our contact stress of LAMMPS' relaxed packing is LAMMPS' pressure
  EXPECT_NEAR(p_relaxed, stick.g.at("p_Pa"), 0.01 * stick.g.at("p_Pa"));
  const double G_ours = simple_shear_xy(relaxed.stick.C), G_lammps = stick.g.at("G_Pa");
  EXPECT_NEAR(G_lammps / G_ours, 1.0, 0.05);
  // the load and unload legs agree when nothing slides (no drift, no creep)
  EXPECT_NEAR(stick.g.at("G_load_Pa") / stick.g.at("G_unload_Pa"), 1.0, 0.05);

  // the original state, with its own tangential springs: what the lost history changes
  const dem::LinearResponseResult& orig = ours_on_p2000();
  ASSERT_TRUE(orig.stick.valid) << orig.stick.note;
  std::printf("[lammps %s, mu 1000] G %.5g MPa (load %.5g, unload %.5g)  p %.5g kPa  Z %.3f\n",
              launcher.empty() ? "serial" : "mpirun -np 2", G_lammps / 1e6, stick.g.at("G_load_Pa") / 1e6,
              stick.g.at("G_unload_Pa") / 1e6, stick.g.at("p_Pa") / 1e3, stick.g.at("Z"));
  std::printf("[ours --stick, linear] relaxed state: G_xy %.5g MPa (LAMMPS/ours %.4f)  p %.5g kPa  G_triaxial %.5g  G_iso %.5g MPa\n",
              G_ours / 1e6, G_lammps / G_ours, p_relaxed / 1e3, relaxed.stick.G_triaxial_Pa / 1e6,
              relaxed.stick.G_isotropic_Pa / 1e6);
  std::printf("[ours --stick, linear] original state (with its springs): G_xy %.5g MPa  G_triaxial %.5g  G_iso %.5g MPa\n",
              simple_shear_xy(orig.stick.C) / 1e6, orig.stick.G_triaxial_Pa / 1e6, orig.stick.G_isotropic_Pa / 1e6);

  // friction on (the file's μ in the probe), serially: the difference is reported; sliding
  // and creep at near-limit contacts can only soften the response
  const EngineGmax fric = run_deck("cd " + deck + " && lmp -in in.graincal -log none -echo none");
  ASSERT_TRUE(fric.g.count("G_Pa"));
  EXPECT_LT(fric.g.at("G_Pa"), 1.02 * G_lammps);
  EXPECT_GT(fric.g.at("G_Pa"), 0.0);
  std::printf("[lammps serial, mu %.3g] G %.5g MPa (load %.5g, unload %.5g): %.1f%% of LAMMPS' sticking G, %.1f%% of ours\n",
              run_value(st, "mu"), fric.g.at("G_Pa") / 1e6, fric.g.at("G_load_Pa") / 1e6, fric.g.at("G_unload_Pa") / 1e6,
              100 * fric.g.at("G_Pa") / G_lammps, 100 * fric.g.at("G_Pa") / G_ours);
  fs::remove_all(dir);
}

// Issue 6's references on the same 2,000-sphere state, without a peer engine:
//  - the affine tensor against its definition: the isotropic (Voigt) average is Walton's
//    (1987) moduli at the contacts, and the simple-shear component the engines probe is the
//    contact sum C66 = (1/V) Σ |l|² [(k_n − k_t) n_x² n_y² + k_t (n_x² + n_y²)/4] over the
//    non-rattlers (k_t = 0 frictionless), written out here;
//  - the relaxed (sticking) G against the second method on the same state: our strain probe
//    (a drained triaxial load–unload in the DEM with μ → ∞), within the probe's 3%
//    (tests/dem/test_strain_probe.cpp);
//  - the relaxed tensor of the bare network lies below the affine one in the Loewner order
//    (minimum potential energy: C_affine − C_relaxed positive semi-definite).
TEST(GmaxCrossEngine, AffineIsItsContactSumAndRelaxedMatchesOurStrainProbeOnTheLammpsState) {
  const formats::DemState st = formats::read_dem_state(kData + "p2000_100kPa.h5");
  const dem::System sys = dem::system_from_state(st, 1);
  const dem::ContactNetwork net = dem::contact_network(sys);
  const dem::WaltonModuli w = dem::walton_moduli(net);
  dem::LinearResponseSettings bare;
  bare.geometric_terms = false;
  bare.engine_tangential_terms = false;  // Walton's contacts: k_n and k_t springs only
  bare.active_set = false;
  const dem::LinearResponseResult b = dem::linear_response(net, bare);
  ASSERT_TRUE(b.stick.valid) << b.stick.note;
  EXPECT_NEAR(b.affine.G_isotropic_Pa, w.G_no_slip_Pa, 1e-9 * w.G_no_slip_Pa);
  EXPECT_NEAR(b.affine.K_isotropic_Pa, w.K_Pa, 1e-9 * w.K_Pa);
  bare.frictionless = true;
  const dem::LinearResponseResult f = dem::linear_response(net, bare);
  ASSERT_TRUE(f.affine.valid) << f.affine.note;
  EXPECT_NEAR(f.affine.G_isotropic_Pa, w.G_frictionless_Pa, 1e-9 * w.G_frictionless_Pa);
  // the simple-shear affine component, summed here over the contacts between non-rattlers
  const std::vector<bool> keep = test::non_rattlers(net);
  double c66_frictionless = 0, c66_no_slip = 0;
  for (const auto& c : net.contacts) {
    if (!keep[c.a] || !keep[c.b]) continue;
    const double l2 = c.l.squaredNorm(), nx2 = c.n.x() * c.n.x(), ny2 = c.n.y() * c.n.y();
    c66_frictionless += l2 * c.kn * nx2 * ny2;
    c66_no_slip += l2 * ((c.kn - c.kt) * nx2 * ny2 + c.kt * (nx2 + ny2) / 4);
  }
  c66_frictionless /= net.volume_m3;
  c66_no_slip /= net.volume_m3;
  EXPECT_NEAR(simple_shear_xy(f.affine.C), c66_frictionless, 1e-9 * c66_frictionless);
  EXPECT_NEAR(simple_shear_xy(b.affine.C), c66_no_slip, 1e-9 * c66_no_slip);
  // the bare network relaxes below its affine tensor for every strain
  const dem::Voigt6 D = b.affine.C - b.stick.C;
  const Eigen::SelfAdjointEigenSolver<dem::Voigt6> eig(0.5 * (D + D.transpose()));
  EXPECT_GT(eig.eigenvalues().minCoeff(), -1e-9 * b.affine.C.cwiseAbs().maxCoeff()) << eig.eigenvalues().transpose();

  // the second method: our strain probe, sliding suppressed, on the very state
  const dem::LinearResponseResult& r = ours_on_p2000();
  ASSERT_TRUE(r.stick.valid) << r.stick.note;
  dem::StrainProbeSettings ps;
  ps.stick = true;
  const dem::StrainProbeResult pr = dem::strain_probe(st, ps);
  ASSERT_TRUE(pr.valid) << pr.note;
  EXPECT_EQ(pr.max_sliding_contacts, 0u);
  // (measured 1.0268, the same with 2× and 4× longer ramps: not the probe's rate error but a
  // difference the two methods keep on this state; 1.012 on tests/dem's 300-sphere sample)
  EXPECT_NEAR(pr.G_Pa / r.stick.G_triaxial_Pa, 1.0, 0.03);
  EXPECT_NEAR(pr.G_load_Pa / pr.G_unload_Pa, 1.0, 0.01);  // nothing slides: no hysteresis
  std::printf("[walton] no-slip %.5g MPa  frictionless %.5g MPa  K %.5g MPa | affine frictionless G_xy %.5g MPa (%.3f x)  "
              "relaxed stick G_iso %.5g MPa (%.3f of no-slip)\n",
              w.G_no_slip_Pa / 1e6, w.G_frictionless_Pa / 1e6, w.K_Pa / 1e6, simple_shear_xy(f.affine.C) / 1e6,
              simple_shear_xy(f.affine.C) / w.G_frictionless_Pa, r.stick.G_isotropic_Pa / 1e6,
              r.stick.G_isotropic_Pa / w.G_no_slip_Pa);
  std::printf("[probe --stick] G %.5g MPa (load %.5g, unload %.5g; %ld steps, %.1f s) / linear G_triaxial %.5g MPa = %.4f\n",
              pr.G_Pa / 1e6, pr.G_load_Pa / 1e6, pr.G_unload_Pa / 1e6, pr.steps, pr.seconds,
              r.stick.G_triaxial_Pa / 1e6, pr.G_Pa / r.stick.G_triaxial_Pa);
}

// ---------------------------------------------------------------------------------------
// LIGGGHTS and YADE, 500 spheres at 100 kPa: the G_max probe of their decks, sliding
// suppressed, against our linear response on the packing they relaxed.
struct EngineCase {
  std::string engine, binary, mode;
  double tolerance;
};

void PrintTo(const EngineCase& c, std::ostream* os) { *os << c.engine << " (" << c.mode << ")"; }

class GmaxCrossEngineSmall : public ::testing::TestWithParam<EngineCase> {};

TEST_P(GmaxCrossEngineSmall, StickProbeMatchesOurLinearResponseOnTheRelaxedState) {
  const EngineCase c = GetParam();
  GRAINCAL_REQUIRE_PEER(c.binary);
  const std::string state_path = kData + "p500_100kPa.h5";
  const formats::DemState st = formats::read_dem_state(state_path);
  const fs::path dir = scratch(c.engine);
  const std::string deck = export_deck(state_path, c.engine, dir, 3000, 2000, st);
  const std::string cmd =
      c.engine == "yade" ? "cd " + deck + " && GRAINCAL_MU_PROBE=1000 " + c.binary + " -n -x graincal.py"
                         : "cd " + deck + " && " + c.binary + " -in in.graincal -var mu_probe 1000 -log none -echo none";
  const EngineGmax e = run_deck(cmd);
  ASSERT_TRUE(e.g.count("G_Pa"));
  EXPECT_EQ(e.mode, c.mode);
  double p_relaxed = 0;
  const dem::LinearResponseResult r = ours_on_data_file(fs::path(deck) / "relaxed.data", st, &p_relaxed);
  ASSERT_TRUE(r.stick.valid) << r.stick.note;
  EXPECT_NEAR(p_relaxed, e.g.at("p_Pa"), 0.01 * e.g.at("p_Pa"));
  const double G_ours = c.mode == "pure_shear_xy" ? pure_shear_xy(r.stick.C) : simple_shear_xy(r.stick.C);
  EXPECT_NEAR(e.g.at("G_Pa") / G_ours, 1.0, c.tolerance) << c.engine;
  std::printf("[%s, mu 1000, %s] G %.5g MPa (load %.5g, unload %.5g)  p %.5g kPa | ours --stick on its relaxed state %.5g MPa "
              "(p %.5g kPa): ratio %.4f\n",
              c.engine.c_str(), c.mode.c_str(), e.g.at("G_Pa") / 1e6, e.g.at("G_load_Pa") / 1e6, e.g.at("G_unload_Pa") / 1e6,
              e.g.at("p_Pa") / 1e3, G_ours / 1e6, p_relaxed / 1e3, e.g.at("G_Pa") / G_ours);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Engines, GmaxCrossEngineSmall,
                         ::testing::Values(EngineCase{"liggghts", "liggghts", "pure_shear_xy", 0.05},
                                           EngineCase{"yade", "yade", "simple_shear_xy", 0.05}),
                         [](const auto& info) { return info.param.engine; });

}  // namespace
}  // namespace graincal
