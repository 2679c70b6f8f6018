// End to end: `graincal gmax STATE.h5` on a state that is a mechanism says so, prints no
// G_max for it, and exits 3 (README, "graincal gmax"). The state is the pre-sheared cubic
// lattice of tests/dem/test_linear_response.cpp written as a state file: 4³ equal spheres
// (periodic), lattice axes e1, e3 turned 45° about y, the e1 and e3 contacts carrying a
// tangential spring at the Coulomb limit (|f_t| = μ f_n, torque- and force-balanced) in the
// sense that the triaxial loading along z drives on. Sticking it has a finite G (the library
// test checks its value); once the 128 limit contacts slide, nothing resists the shear. The
// same lattice with the pre-shear reversed unloads elastically and is not a mechanism: it
// gets its G_max and exit 0, so the test can tell "mechanism" from "the command fails".
#include <unistd.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "dem_core/system.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "tests/tools/run_command.hpp"

namespace {
using namespace graincal;

// The lattice as a state file; `sign` +1: pre-shear with the loading (mechanism), −1 against.
std::string write_lattice_state(const std::filesystem::path& path, double sign) {
  const int n = 4;  // the engine's neighbour list needs a cell 3 cutoffs thick (the library test uses 3)
  const double R = 1e-3, delta = 2e-6, E = 5e9, nu = 0.12, mu = 0.23, a = 2 * R - delta;
  const double c = std::sqrt(0.5);
  const Eigen::Vector3d e[3] = {{c, 0, -c}, {0, 1, 0}, {c, 0, c}};
  dem::PeriodicCell cell;
  for (int k = 0; k < 3; ++k) cell.h.col(k) = n * a * e[k];
  dem::Particles p;
  p.resize(std::size_t(n * n * n));
  const auto id = [n](int i, int j, int k) { return std::size_t(((i + n) % n) * n * n + ((j + n) % n) * n + (k + n) % n); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d x = a * ((i + 0.5) * e[0] + (j + 0.5) * e[1] + (k + 0.5) * e[2]);
        const std::size_t q = id(i, j, k);
        p.x[q] = x.x();
        p.y[q] = x.y();
        p.z[q] = x.z();
        p.radius[q] = R;
      }
  dem::EngineSettings es;
  es.threads = 1;
  const dem::System sys(cell, std::move(p), {dem::Material{E, nu, mu, 2650.0}}, es);
  formats::DemState st = dem::to_state(sys);
  // the contact history: ξ of b relative to a, f_t (a on b) = −k_t ξ
  const double Es = effective_modulus(E, nu, E, nu), Gs = effective_shear_modulus(E, nu, E, nu);
  const double Rs = R / 2, ac = std::sqrt(Rs * delta);
  const double kt = 8 * Gs * ac, fn = 4.0 / 3.0 * Es * std::sqrt(Rs) * std::pow(delta, 1.5);
  st.contact_i.clear();
  st.contact_j.clear();
  st.contact_image.clear();
  st.contact_tangential_m.clear();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (int ax = 0; ax < 3; ++ax) {
          Eigen::Vector3d ft = Eigen::Vector3d::Zero();
          if (ax == 0) ft = -sign * mu * fn * e[2];
          if (ax == 2) ft = -sign * mu * fn * e[0];
          const Eigen::Vector3d xi = -ft / kt;
          st.contact_i.push_back(id(i, j, k));
          st.contact_j.push_back(id(i + (ax == 0), j + (ax == 1), k + (ax == 2)));
          for (int d = 0; d < 3; ++d) {
            st.contact_image.push_back(0);
            st.contact_tangential_m.push_back(xi[d]);
          }
        }
  formats::write_dem_state(path.string(), st);
  return path.string();
}

}  // namespace

TEST(GmaxCliMechanism, PreShearedLatticeStateIsReportedAsAMechanismWithNoNumberAndExit3) {
  const auto dir = std::filesystem::temp_directory_path() / ("graincal_test_gmax_cli_mechanism_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string mech = write_lattice_state(dir / "lattice_mechanism.h5", +1.0);
  const std::string stable = write_lattice_state(dir / "lattice_reversed.h5", -1.0);

  // the file really holds the lattice with its limit contacts (what gmax will read)
  {
    const dem::System sys = dem::system_from_state(formats::read_dem_state(mech), 1);
    const dem::ContactNetwork net = dem::contact_network(sys);
    ASSERT_EQ(net.contacts.size(), 192u);
    std::size_t at_limit = 0;
    for (const auto& c : net.contacts) at_limit += c.ft.norm() >= (1 - 1e-6) * c.mu * c.fn;
    ASSERT_EQ(at_limit, 128u);
  }

  const auto r = graincal::testing::run_graincal("gmax '" + mech + "' --out '" + (dir / "m").string() + "'");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("NO G_max — MECHANISM"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("MECHANISM: no G_max"), std::string::npos) << r.output;
  // the summary row: no G number, "none" in the G_max column
  const std::regex row(R"(\n\s*[0-9.e+-]+\s+[0-9.]+\s+[0-9.]+\s+none\s+MECHANISM)");
  EXPECT_TRUE(std::regex_search(r.output, row)) << r.output;
  std::ifstream f(dir / "m" / "gmax.json");
  ASSERT_TRUE(f.good());
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["points"].size(), 1u);
  EXPECT_TRUE(j["points"][0]["mechanism"].get<bool>());
  EXPECT_FALSE(j["points"][0].contains("G_max_Pa") && j["points"][0]["G_max_Pa"].is_number()) << j["points"][0].dump();
  EXPECT_EQ(j["points"][0]["linear"]["sliding_contacts"].get<int>(), 128);

  // the control: pre-shear reversed, the same lattice is stiff and gets its number
  const auto s = graincal::testing::run_graincal("gmax '" + stable + "' --out '" + (dir / "s").string() + "'");
  EXPECT_EQ(s.exit_code, 0) << s.output;
  EXPECT_EQ(s.output.find("MECHANISM"), std::string::npos) << s.output;
  std::ifstream g(dir / "s" / "gmax.json");
  ASSERT_TRUE(g.good());
  const nlohmann::json k = nlohmann::json::parse(g);
  EXPECT_FALSE(k["points"][0]["mechanism"].get<bool>());
  EXPECT_GT(k["points"][0]["G_max_Pa"].get<double>(), 0.0);
  EXPECT_EQ(k["points"][0]["linear"]["sliding_contacts"].get<int>(), 0);
  std::filesystem::remove_all(dir);
}
