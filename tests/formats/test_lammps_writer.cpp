// LAMMPS writers: the restricted triclinic box keeps the cell's geometry, the data file and
// dump frames have LAMMPS' layout, and the exported deck runs in /usr/bin/lmp and gives
// the same step-0 contact pressure as the GrainCal engine on the same state.
// The data-file reader reads back what we write and what LAMMPS' own write_data writes
// (the same packing, in LAMMPS' box frame), and names line and column of a bad entry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "data_formats/lammps/lammps_data_reader.hpp"
#include "data_formats/lammps/lammps_writer.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "tests/test_data.hpp"

using namespace graincal::formats;

namespace {
std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("graincal_lmp_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::create_directories(d);
  return d;
}
}  // namespace

TEST(LammpsWriterBox, RestrictedTriclinicKeepsLengthsAnglesVolume) {
  // A sheared, rotated cell: a, b, c as columns.
  const std::array<double, 9> h = {1.0, 0.3, 0.1, 0.2, 0.9, -0.2, 0.05, 0.1, 1.1};
  const LammpsBox b = lammps_box_from_cell(h);
  const double a[3] = {h[0], h[3], h[6]}, bb[3] = {h[1], h[4], h[7]}, c[3] = {h[2], h[5], h[8]};
  auto dot = [](const double* x, const double* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  EXPECT_NEAR(b.lx, std::sqrt(dot(a, a)), 1e-12);
  EXPECT_NEAR(b.xy * b.xy + b.ly * b.ly, dot(bb, bb), 1e-12);
  EXPECT_NEAR(b.xz * b.xz + b.yz * b.yz + b.lz * b.lz, dot(c, c), 1e-12);
  EXPECT_NEAR(b.lx * b.xy, dot(a, bb), 1e-12);
  EXPECT_NEAR(b.xy * b.xz + b.ly * b.yz, dot(bb, c), 1e-12);
  const double det = a[0] * (bb[1] * c[2] - bb[2] * c[1]) - a[1] * (bb[0] * c[2] - bb[2] * c[0]) +
                     a[2] * (bb[0] * c[1] - bb[1] * c[0]);
  EXPECT_NEAR(b.lx * b.ly * b.lz, det, 1e-12);
  // a point at fractional (0.25, 0.5, 0.75) maps to the same fractional point of the box
  const double s[3] = {0.25, 0.5, 0.75};
  const double x[3] = {h[0] * s[0] + h[1] * s[1] + h[2] * s[2], h[3] * s[0] + h[4] * s[1] + h[5] * s[2],
                       h[6] * s[0] + h[7] * s[1] + h[8] * s[2]};
  const auto r = b.rotate(x);
  EXPECT_NEAR(r[2], b.lz * 0.75, 1e-12);
  EXPECT_NEAR(r[1], b.ly * 0.5 + b.yz * 0.75, 1e-12);
  EXPECT_NEAR(r[0], b.lx * 0.25 + b.xy * 0.5 + b.xz * 0.75, 1e-12);
  EXPECT_FALSE(lammps_box_from_cell({1, 0, 0, 0, 1, 0, 0, 0, 1}).triclinic());
}

TEST(LammpsWriterFiles, DataDumpAndDeckLayout) {
  DemState s;
  s.radius_m = {1e-3, 0.6e-3};
  s.density_kg_m3 = {2650, 2650};
  s.position_m = {1e-3, 2e-3, 3e-3, 11e-3, -1e-3, 4e-3};  // second one outside: wrapped
  s.velocity_m_s = {0.1, 0, 0, 0, 0.2, 0};
  s.spin_rad_s = {0, 0, 1, 0, 0, 0};
  s.cell_m = {10e-3, 0, 0, 0, 10e-3, 0, 0, 0, 10e-3};
  const auto dir = temp_dir("layout");
  write_lammps_data((dir / "d.data").string(), s, false);
  const std::string data = slurp((dir / "d.data").string());
  EXPECT_NE(data.find("2 atoms\n1 atom types\n"), std::string::npos);
  EXPECT_NE(data.find("0 0.01 xlo xhi"), std::string::npos);
  EXPECT_EQ(data.find("xy xz yz"), std::string::npos);
  {
    std::istringstream in(data.substr(data.find("Atoms # sphere") + 15));
    long id, type;
    double dia, rho, x, y, z;
    in >> id >> type >> dia >> rho >> x >> y >> z;
    EXPECT_EQ(id, 1); EXPECT_EQ(type, 1);
    EXPECT_DOUBLE_EQ(dia, 2e-3); EXPECT_DOUBLE_EQ(rho, 2650); EXPECT_DOUBLE_EQ(x, 1e-3); EXPECT_DOUBLE_EQ(z, 3e-3);
    in >> id >> type >> dia >> rho >> x >> y >> z;  // 11 mm → 1 mm, −1 mm → 9 mm (wrapped)
    EXPECT_EQ(id, 2); EXPECT_NEAR(x, 1e-3, 1e-15); EXPECT_NEAR(y, 9e-3, 1e-15); EXPECT_DOUBLE_EQ(dia, 1.2e-3);
  }
  EXPECT_NE(data.find("Velocities\n\n1 0.10000000000000001 0 0 0 0 1\n"), std::string::npos) << data;

  std::ostringstream dump;
  const std::vector<double> f = {1, 2, 3, 4, 5, 6};
  write_lammps_dump_frame(dump, {7, &s.position_m, &s.radius_m, &s.velocity_m_s, &f, s.cell_m});
  const std::string d = dump.str();
  EXPECT_EQ(d.rfind("ITEM: TIMESTEP\n7\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n", 0), 0u) << d;
  {
    std::istringstream in(d.substr(d.find("fx fy fz\n") + 9));
    double v[11];
    for (double& x : v) in >> x;
    const double want[11] = {1, 1e-3, 1e-3, 2e-3, 3e-3, 0.1, 0, 0, 1, 2, 3};
    for (int c = 0; c < 11; ++c) EXPECT_NEAR(v[c], want[c], 1e-15) << c;
  }

  LammpsDeck deck;
  deck.E_Pa = 5e10; deck.poisson = 0.12; deck.mu = 0.23; deck.restitution = 0.5;
  deck.dt_s = 1e-7; deck.steps = 100; deck.skin_m = 2e-4;
  write_lammps_input((dir / "in.x").string(), deck);
  const std::string in = slurp((dir / "in.x").string());
  const auto pc = in.find("pair_coeff      * * hertz/material 50000000000 0.5 0.12 ");
  ASSERT_NE(pc, std::string::npos) << in;
  const std::string line = in.substr(pc, in.find('\n', pc) - pc);
  EXPECT_NE(line.find(" tangential mindlin NULL 1.0 0.23000000000000001 damping tsuji"), std::string::npos) << line;
  EXPECT_NE(in.find("pair_style      granular\n"), std::string::npos);
  EXPECT_NE(in.find("timestep        9.9999999999999995e-08\n"), std::string::npos) << in;
  deck.dt_s = 0;
  EXPECT_THROW(write_lammps_input((dir / "in.y").string(), deck), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

TEST(LammpsWriterPeer, ExportedDeckRunsInLammpsWithTheSameStepZeroPressure) {
  GRAINCAL_REQUIRE_PEER("lmp");
  using namespace graincal::dem;
  // 512 spheres on a jittered cubic lattice, overlapping: a static, loaded state.
  const int k = 8;
  const double a = 1.6e-3;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  Particles p;
  p.resize(std::size_t(k * k * k));
  std::size_t i = 0;
  for (int x = 0; x < k; ++x)
    for (int y = 0; y < k; ++y)
      for (int z = 0; z < k; ++z, ++i) {
        p.x[i] = (x + 0.5 + 0.03 * u(rng)) * a; p.y[i] = (y + 0.5 + 0.03 * u(rng)) * a;
        p.z[i] = (z + 0.5 + 0.03 * u(rng)) * a;
        p.radius[i] = 0.5 * a * (1.002 + 0.001 * u(rng));
      }
  EngineSettings e;
  e.threads = 1;
  System sys(PeriodicCell::cuboid(k * a, k * a, k * a), std::move(p), {Material{5e10, 0.12, 0.23, 2650}}, e);
  const double p_ours = sys.measures().mean_stress_Pa;
  ASSERT_GT(p_ours, 0);
  const DemState st = to_state(sys);
  const auto dir = temp_dir("peer");
  write_lammps_data((dir / "state.data").string(), st, true);
  LammpsDeck deck;
  deck.E_Pa = 5e10; deck.poisson = 0.12; deck.mu = 0.23; deck.restitution = 0.5;
  deck.dt_s = sys.time_step(); deck.steps = 100; deck.skin_m = 1.6e-4; deck.thermo_every = 50;
  write_lammps_input((dir / "in.graincal").string(), deck);
  const std::string cmd = "cd " + dir.string() + " && lmp -in in.graincal -log log.lammps -screen none";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp((dir / "log.lammps").string());
  // thermo: step atoms press v_ppair pxx ... ; first data row after the header is step 0
  std::istringstream log(slurp((dir / "log.lammps").string()));
  std::string line;
  double p_lmp = NAN;
  bool header = false;
  while (std::getline(log, line)) {
    if (line.find("Step") != std::string::npos && line.find("v_ppair") != std::string::npos) { header = true; continue; }
    if (header) {
      std::istringstream row(line);
      long step = -1, atoms = 0;
      double press = 0, ppair = 0;
      row >> step >> atoms >> press >> ppair;
      ASSERT_EQ(step, 0) << line;
      ASSERT_EQ(atoms, k * k * k);
      p_lmp = ppair;
      break;
    }
  }
  EXPECT_NEAR(p_lmp, p_ours, 0.01 * p_ours) << "LAMMPS " << p_lmp << " Pa, GrainCal " << p_ours << " Pa";
  std::filesystem::remove_all(dir);
}

namespace {
DemState sheared_pair_state() {
  DemState s;
  s.radius_m = {1e-3, 0.6e-3, 0.8e-3};
  s.density_kg_m3 = {2650, 2500, 2650};
  s.position_m = {1e-3, 2e-3, 3e-3, 6e-3, 7e-3, 4e-3, 9e-3, 1e-3, 8e-3};
  s.velocity_m_s = {0.1, 0, 0, 0, 0.2, 0, 0, 0, -0.3};
  s.spin_rad_s = {0, 0, 1, 0, 2, 0, 3, 0, 0};
  s.cell_m = {10e-3, 1e-3, 0, 0, 10e-3, 0, 0, 0, 11e-3};  // tilted: b = (1, 10, 0) mm
  return s;
}
}  // namespace

TEST(LammpsDataReader, ReadsBackWhatTheWriterWrote) {
  const DemState s = sheared_pair_state();
  const auto dir = temp_dir("reader");
  write_lammps_data((dir / "d.data").string(), s, false);
  const LammpsData d = read_lammps_data((dir / "d.data").string());
  ASSERT_EQ(d.state.particles(), 3u);
  EXPECT_EQ(d.atom_types, 1);
  EXPECT_EQ(d.id, (std::vector<std::int64_t>{1, 2, 3}));
  const LammpsBox box = lammps_box_from_cell(s.cell_m);
  const std::array<double, 9> want_cell = {box.lx, box.xy, box.xz, 0, box.ly, box.yz, 0, 0, box.lz};
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(d.state.cell_m[k], want_cell[k], 1e-18) << k;
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(d.state.radius_m[i], s.radius_m[i]);
    EXPECT_DOUBLE_EQ(d.state.density_kg_m3[i], s.density_kg_m3[i]);
    const auto x = box.wrap(box.rotate(&s.position_m[3 * i]));
    const auto w = box.rotate(&s.spin_rad_s[3 * i]);
    for (int k = 0; k < 3; ++k) {
      EXPECT_DOUBLE_EQ(d.state.position_m[3 * i + k], x[k]);
      EXPECT_DOUBLE_EQ(d.state.spin_rad_s[3 * i + k], w[k]);
    }
  }
  EXPECT_TRUE(d.state.contacts() == 0);  // a data file has no contact history
  std::filesystem::remove_all(dir);
}

TEST(LammpsDataReader, BadEntriesNameLineAndColumn) {
  const auto dir = temp_dir("reader_bad");
  const auto write = [&](const std::string& text) {
    std::ofstream((dir / "bad.data").string()) << text;
    return (dir / "bad.data").string();
  };
  const std::string head = "title\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n";
  auto message = [&](const std::string& text) {
    try {
      read_lammps_data(write(text));
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(head + "1 1 0.1 2650 0.5 0.5 0.5\n2 1 0.1 2650 0.2 x 0.2\n").find("bad.data:12:18: expected a number"),
            std::string::npos)
      << message(head + "1 1 0.1 2650 0.5 0.5 0.5\n2 1 0.1 2650 0.2 x 0.2\n");
  EXPECT_NE(message(head + "1 1 0.1 2650 0.5 0.5 0.5\n").find("header says 2 atoms, the Atoms section holds 1"), std::string::npos);
  EXPECT_NE(message(head + "1 1 0.1 2650 0.5 0.5 0.5\n2 2 0.1 2650 0.2 0.2 0.2\n").find(":12:3: expected an atom type in 1..1"),
            std::string::npos);
  EXPECT_NE(message(head + "1 1 0 2650 0.5 0.5 0.5\n2 1 0.1 2650 0.2 0.2 0.2\n").find(":11:5: expected a diameter > 0"),
            std::string::npos);
  EXPECT_NE(message("title\n\n2 atoms\n0 1 xlo xhi\n0 1 zlo zhi\n\nAtoms\n\n").find("no 'ylo yhi' line"), std::string::npos);
  std::string bond_style = head;
  bond_style.replace(bond_style.find("# sphere"), 8, "# bond");
  EXPECT_NE(message(bond_style + "1 1 0.1 2650 0.5 0.5 0.5\n").find("expected atom style sphere or granular, got 'bond'"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(LammpsDataReader, ReadsLammpsOwnWriteData) {
  GRAINCAL_REQUIRE_PEER("lmp");
  const DemState s = sheared_pair_state();
  const auto dir = temp_dir("reader_lmp");
  write_lammps_data((dir / "in.data").string(), s, false);
  std::ofstream((dir / "in.rw").string()) << "units si\natom_style sphere\natom_modify map array\nboundary p p p\n"
                                             "box tilt large\nread_data in.data\nwrite_data out.data nocoeff\n";
  const std::string cmd = "cd " + dir.string() + " && lmp -in in.rw -log none -screen none";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const LammpsData ours = read_lammps_data((dir / "in.data").string());
  const LammpsData theirs = read_lammps_data((dir / "out.data").string());
  ASSERT_EQ(theirs.state.particles(), 3u);
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(theirs.state.cell_m[k], ours.state.cell_m[k], 1e-15) << k;
  for (std::size_t i = 0; i < 9; ++i) {
    EXPECT_NEAR(theirs.state.position_m[i], ours.state.position_m[i], 1e-15) << i;
    EXPECT_NEAR(theirs.state.velocity_m_s[i], ours.state.velocity_m_s[i], 1e-15) << i;
    EXPECT_NEAR(theirs.state.spin_rad_s[i], ours.state.spin_rad_s[i], 1e-12) << i;
  }
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(theirs.state.radius_m[i], ours.state.radius_m[i], 1e-18);
    EXPECT_NEAR(theirs.state.density_kg_m3[i], ours.state.density_kg_m3[i], 1e-9);
  }
  std::filesystem::remove_all(dir);
}
