// `graincal export` end to end: the decks run in the real engines and give our law.
//  - two-sphere check: two spheres pressed to a known overlap and sheared by a known
//    tangential displacement; LAMMPS, LIGGGHTS and YADE forces equal the DEM core's contact
//    kernel (replaying the same kinematics) and the closed forms of lib/laws within 1 %;
//  - a k_t ratio is written exactly for LAMMPS, and for LIGGGHTS / YADE the export says it
//    cannot and writes Mindlin's stiffness (the forces show which);
//  - the G_max deck with a state runs under `lmp -in` and `mpirun -np 2` on a simple cubic
//    lattice whose shear modulus is known in closed form: every sphere rotates by γ/2
//    (torque balance of its four in-plane contacts), so each x- and y-bond carries a
//    tangential spring of s γ/2 and G = k_t/(2 s) (+ a pre-stress term F_n/s² ~ 0.1 %).
// A missing engine fails under ./tools/check and skips, saying which, elsewhere
// (GRAINCAL_REQUIRE_PEER, tests/test_data.hpp).
#include <gtest/gtest.h>

#include "tests/tools/run_command.hpp"
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/contact/hertz_mindlin_contact.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"
#include "tests/test_data.hpp"

namespace graincal {
namespace {

namespace fs = std::filesystem;

struct ShellRun {
  int rc = -1;
  std::string output;
};

ShellRun shell(const std::string& cmd) {
  auto r = graincal::testing::run_shell(cmd);
  ShellRun s;
  s.rc = r.exit_code;
  s.output = r.output;
  return s;
}


std::map<std::string, double> parse_marker(const std::string& out, const std::string& marker) {
  return graincal::testing::parse_marker_line(out, marker);
}

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("graincal_export_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

constexpr double kE = 6.2e10, kNu = 0.12, kRho = 2650.0, kMu = 0.5;
constexpr double kR1 = 0.72e-3, kR2 = 0.81e-3, kOverlap = 1e-6, kShear = 1e-7;

std::string write_params(const fs::path& dir, double kt_ratio, const std::string& extra = "") {
  const fs::path p = dir / "p.toml";
  std::ofstream(p) << "format = \"graincal-dem-params\"\nversion = 1\n[material]\nE_Pa = " << kE << "\npoisson = " << kNu
                   << "\ndensity_kg_m3 = " << kRho << "\n[friction]\nmu = " << kMu << "\n[tangential]\nkt_ratio = "
                   << kt_ratio << "\n[damping]\nrestitution = 0.5\n"
                   << extra;
  return p.string();
}

// Ours: the DEM core's contact kernel driven through the same kinematics as the decks
// (sphere 2 moved along x at constant speed for `steps` steps, then read at rest).
std::array<double, 2> dem_core_forces(std::size_t steps) {
  dem::PairState s{};
  s.R_star = effective_radius(kR1, kR2);
  s.E_star = effective_modulus(kE, kNu);
  s.G_star = effective_shear_modulus(kE, kNu);
  s.mu = kMu;
  s.damping_factor = 0;
  const double dt = 1e-9, v = kShear / (static_cast<double>(steps) * dt);
  dem::ContactModel model{1.0, dt};
  double x2 = 0;
  const double z2 = kR1 + kR2 - kOverlap;
  dem::ContactResult r{};
  for (std::size_t k = 0; k <= steps; ++k) {
    const double d = std::hypot(x2, z2);
    const double n[3] = {x2 / d, 0, z2 / d};
    const double vr[3] = {k < steps ? v : 0.0, 0, 0};
    if (k == steps) model.dt = 0;  // read at rest: no increment
    r = dem::hertz_mindlin_contact(n, kR1 + kR2 - d, vr, s, model);
    x2 += vr[0] * dt;
  }
  const double ft = std::sqrt(r.ft[0] * r.ft[0] + r.ft[1] * r.ft[1] + r.ft[2] * r.ft[2]);
  return {r.fn_elastic, ft};
}

struct Closed {
  double Fn, Ft;
};
Closed closed_form(double kt_ratio) {
  const double Rs = effective_radius(kR1, kR2), Es = effective_modulus(kE, kNu), Gs = effective_shear_modulus(kE, kNu);
  const double a = laws::hertz_contact_radius(kOverlap, Rs);
  return {laws::hertz_force(kOverlap, Es, Rs), kt_ratio * laws::mindlin_no_slip_stiffness(Gs, a) * kShear};
}

ShellRun export_two_sphere(const fs::path& dir, const std::string& params, const std::string& engine) {
  std::ostringstream c;
  c << GRAINCAL_EXE << " export " << params << " --engine " << engine << " --probe two-sphere --radius1-m " << kR1
    << " --radius2-m " << kR2 << " --overlap-m " << kOverlap << " --shear-m " << kShear << " --out " << (dir / engine).string();
  return shell(c.str());
}

std::map<std::string, double> run_two_sphere(const fs::path& dir, const std::string& engine) {
  const std::string d = (dir / engine).string();
  std::string cmd;
  if (engine == "lammps") cmd = "cd " + d + " && lmp -in in.graincal -log none -echo none";
  if (engine == "liggghts") cmd = "cd " + d + " && liggghts -in in.graincal -log none -echo none";
  if (engine == "yade") cmd = "cd " + d + " && yade -n -x graincal.py";
  const ShellRun r = shell(cmd);
  EXPECT_EQ(r.rc, 0) << r.output;
  auto v = parse_marker(r.output, "GRAINCAL_CONTACT");
  EXPECT_TRUE(v.count("Fn_N") && v.count("Ft_N")) << r.output;
  return v;
}

const char* binary_of(const std::string& engine) {
  return engine == "lammps" ? "lmp" : engine == "liggghts" ? "liggghts" : "yade";
}

class TwoSphere : public ::testing::TestWithParam<std::string> {};

TEST_P(TwoSphere, EngineForcesEqualOurKernelWithinOnePercent) {
  const std::string engine = GetParam();
  GRAINCAL_REQUIRE_PEER(binary_of(engine));
  const fs::path dir = scratch("two_" + engine);
  const std::string params = write_params(dir, 1.0);
  const ShellRun e = export_two_sphere(dir, params, engine);
  ASSERT_EQ(e.rc, 0) << e.output;
  auto v = run_two_sphere(dir, engine);
  const auto ours = dem_core_forces(1000);
  const Closed c = closed_form(1.0);
  // the DEM core kernel and the closed forms agree (a check of the reference itself)
  EXPECT_NEAR(ours[0], c.Fn, 1e-4 * c.Fn);
  EXPECT_NEAR(ours[1], c.Ft, 1e-4 * c.Ft);
  EXPECT_NEAR(v["Fn_N"], ours[0], 0.01 * ours[0]) << engine;
  EXPECT_NEAR(v["Ft_N"], ours[1], 0.01 * ours[1]) << engine;
  EXPECT_NEAR(v["shear_m"], kShear, 1e-3 * kShear);
  std::printf("[two-sphere %s] Fn %.9g N (ours %.9g, rel %.2e)  Ft %.9g N (ours %.9g, rel %.2e)\n", engine.c_str(),
              v["Fn_N"], ours[0], v["Fn_N"] / ours[0] - 1, v["Ft_N"], ours[1], v["Ft_N"] / ours[1] - 1);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Engines, TwoSphere, ::testing::Values("lammps", "liggghts", "yade"));

TEST(ExportEngines, LammpsWritesTheStiffnessRatioExactly) {
  GRAINCAL_REQUIRE_PEER("lmp");
  const fs::path dir = scratch("ratio_lammps");
  const ShellRun e = export_two_sphere(dir, write_params(dir, 0.2), "lammps");
  ASSERT_EQ(e.rc, 0) << e.output;
  EXPECT_EQ(e.output.find("cannot express"), std::string::npos) << e.output;
  auto v = run_two_sphere(dir, "lammps");
  const Closed c = closed_form(0.2);
  EXPECT_NEAR(v["Ft_N"], c.Ft, 0.01 * c.Ft);
  EXPECT_NEAR(v["Fn_N"], c.Fn, 0.01 * c.Fn);
  fs::remove_all(dir);
}

class EngineWithoutRatio : public ::testing::TestWithParam<std::string> {};

TEST_P(EngineWithoutRatio, SaysSoAndWritesMindlin) {
  const std::string engine = GetParam();
  GRAINCAL_REQUIRE_PEER(binary_of(engine));
  {
    const fs::path dir = scratch("ratio_" + engine);
    const ShellRun e = export_two_sphere(dir, write_params(dir, 0.2, "[roughness]\nmodel = \"asperity_layer\"\nplastic_offset_m = 4e-7\n"), engine);
    ASSERT_EQ(e.rc, 0) << e.output;
    EXPECT_NE(e.output.find("cannot express tangential.kt_ratio"), std::string::npos) << e.output;
    EXPECT_NE(e.output.find("cannot express roughness asperity_layer"), std::string::npos) << e.output;
    std::ifstream deck(dir / engine / (engine == "yade" ? "graincal.py" : "in.graincal"));
    const std::string text((std::istreambuf_iterator<char>(deck)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("NOT EXPRESSIBLE"), std::string::npos);
    EXPECT_NE(text.find("kt_ratio = 0.2"), std::string::npos);
    auto v = run_two_sphere(dir, engine);
    const Closed mindlin = closed_form(1.0);  // the nearest written, as it says
    EXPECT_NEAR(v["Ft_N"], mindlin.Ft, 0.01 * mindlin.Ft) << engine;
    fs::remove_all(dir);
  }
}

INSTANTIATE_TEST_SUITE_P(Engines, EngineWithoutRatio, ::testing::Values("liggghts", "yade"));

// A simple cubic lattice n³ of equal spheres, spacing s = d − δ, at rest.
formats::DemState cubic_lattice(int n, double d, double overlap) {
  formats::DemState st;
  const double s = d - overlap, L = n * s;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        for (double x : {(i + 0.5) * s, (j + 0.5) * s, (k + 0.5) * s}) st.position_m.push_back(x);
        st.radius_m.push_back(0.5 * d);
        st.density_kg_m3.push_back(kRho);
      }
  const std::size_t N = st.radius_m.size();
  st.velocity_m_s.assign(3 * N, 0.0);
  st.spin_rad_s.assign(3 * N, 0.0);
  st.cell_m = {L, 0, 0, 0, L, 0, 0, 0, L};
  st.dt_s = 1e-8;
  return st;
}

TEST(ExportEngines, GmaxDeckWithStateRunsSeriallyAndUnderMpi) {
  GRAINCAL_REQUIRE_PEER("lmp");
  const fs::path dir = scratch("gmax");
  const double d = 1.5e-3, overlap = 1e-6;
  formats::write_dem_state((dir / "state.h5").string(), cubic_lattice(6, d, overlap));
  const std::string params = write_params(dir, 1.0);
  std::ostringstream c;
  c << GRAINCAL_EXE << " export " << params << " --engine lammps --state " << (dir / "state.h5").string() << " --out "
    << (dir / "deck").string() << " --relax-steps 200 --ramp-steps 2000";
  const ShellRun e = shell(c.str());
  ASSERT_EQ(e.rc, 0) << e.output;
  ASSERT_TRUE(fs::exists(dir / "deck" / "state.data"));

  // closed form for the lattice
  const double Rs = 0.25 * d, s = d - overlap;
  const double a = laws::hertz_contact_radius(overlap, Rs);
  const double kt = laws::mindlin_no_slip_stiffness(effective_shear_modulus(kE, kNu), a);
  const double G_expected = kt / (2 * s);
  const double p_expected = laws::hertz_force(overlap, effective_modulus(kE, kNu), Rs) / (s * s);

  const std::string deck = (dir / "deck").string();
  for (const std::string& launcher :
       {std::string(""), std::string("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np 2 ")}) {
    if (!launcher.empty()) {
      const std::string no_mpi = graincal::test::missing_peer("mpirun");
      if (!no_mpi.empty()) {
        if (graincal::test::peers_required()) ADD_FAILURE() << no_mpi << ": the MPI leg cannot run";
        else std::printf("[  SKIPPED ] MPI leg: %s\n", no_mpi.c_str());
        continue;
      }
    }
    const ShellRun r = shell("cd " + deck + " && " + launcher + "lmp -in in.graincal -log none -echo none");
    ASSERT_EQ(r.rc, 0) << launcher << "\n" << r.output.substr(r.output.size() > 4000 ? r.output.size() - 4000 : 0);
    auto g = parse_marker(r.output, "GRAINCAL_GMAX");
    ASSERT_TRUE(g.count("G_Pa")) << r.output.substr(r.output.size() > 4000 ? r.output.size() - 4000 : 0);
    EXPECT_EQ(g["atoms"], 216);
    EXPECT_NEAR(g["p_Pa"], p_expected, 0.01 * p_expected) << launcher;
    EXPECT_NEAR(g["G_Pa"], G_expected, 0.05 * G_expected) << launcher;
    std::printf("[gmax %s] G %.6g Pa (load %.6g, unload %.6g; closed form %.6g, rel %.2e)  p %.6g Pa (%.6g)\n",
                launcher.empty() ? "serial" : "mpirun -np 2", g["G_Pa"], g["G_load_Pa"], g["G_unload_Pa"], G_expected,
                g["G_Pa"] / G_expected - 1, g["p_Pa"], p_expected);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace graincal

namespace graincal {
namespace {

// The G_max decks of LIGGGHTS and YADE (run against our linear response in
// tests/tools/test_gmax_cross_engine.cpp) say what they cannot write: LIGGGHTS has no
// periodic triclinic box (simple shear → pure shear; a sheared state is refused), and
// neither generates a packing in the deck.
TEST(ExportEngines, GmaxDecksOfLiggghtsAndYadeSayWhatTheyCannotWrite) {
  const fs::path dir = scratch("gmax_limits");
  const std::string params = write_params(dir, 1.0);
  formats::DemState st = cubic_lattice(4, 1.5e-3, 1e-6);
  formats::write_dem_state((dir / "cubic.h5").string(), st);
  st.cell_m[1] = 0.1 * st.cell_m[0];  // a sheared cell: b tilted along x
  formats::write_dem_state((dir / "sheared.h5").string(), st);
  const auto run = [&](const std::string& engine, const std::string& state) {
    return shell(std::string(GRAINCAL_EXE) + " export " + params + " --engine " + engine +
                 (state.empty() ? "" : " --state " + (dir / state).string()) + " --out " + (dir / engine).string());
  };
  const ShellRun lig = run("liggghts", "cubic.h5");
  ASSERT_EQ(lig.rc, 0) << lig.output;
  EXPECT_NE(lig.output.find("cannot express G_max probe in simple shear"), std::string::npos) << lig.output;
  EXPECT_NE(lig.output.find("nearest written: pure shear in x-y"), std::string::npos) << lig.output;
  std::ifstream deck(dir / "liggghts" / "in.graincal");
  const std::string text((std::istreambuf_iterator<char>(deck)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("fix             4 all deform 1 x erate ${rate} y erate ${mrate} remap v"), std::string::npos);
  EXPECT_NE(text.find("write_data      relaxed.data"), std::string::npos);
  const ShellRun sheared = run("liggghts", "sheared.h5");
  EXPECT_NE(sheared.rc, 0);
  EXPECT_NE(sheared.output.find("loses its periodic ghost atoms in a triclinic box"), std::string::npos) << sheared.output;
  const ShellRun yade = run("yade", "sheared.h5");  // YADE's periodic Cell shears: accepted
  ASSERT_EQ(yade.rc, 0) << yade.output;
  EXPECT_NE(yade.output.find("nearest written: YADE's incremental Mindlin"), std::string::npos) << yade.output;
  for (const std::string engine : {"liggghts", "yade"}) {
    const ShellRun none = run(engine, "");
    EXPECT_EQ(none.rc, 2) << engine;
    EXPECT_NE(none.output.find("reads a packing: pass --state"), std::string::npos) << none.output;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace graincal
