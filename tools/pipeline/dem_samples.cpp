#include "tools/pipeline/dem_samples.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <unordered_map>

#include "data_formats/state/dem_state.hpp"
#include "data_formats/state/grading_table.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::pipeline_tool {

namespace {

nlohmann::json report_json(const dem::CompressionReport& r, double target) {
  return {{"target_pressure_Pa", target}, {"converged", r.converged}, {"failure", r.failure}, {"p_Pa", r.p_Pa},
          {"q_Pa", r.q_Pa}, {"max_stress_error", r.max_stress_error}, {"void_ratio", r.void_ratio},
          {"solid_fraction", r.solid_fraction}, {"Z", r.Z}, {"Z_mechanical", r.Z_mechanical},
          {"rattler_fraction", r.rattler_fraction}, {"unbalanced_force_ratio", r.unbalanced_force_ratio},
          {"sliding_fraction", r.sliding_fraction}, {"creep_ok", r.creep_ok}, {"steps", r.steps},
          {"seconds_wall", r.seconds_wall}};
}

// The frozen network of the System's current state: minimum-image branch vectors from the
// positions, the Hertz force from the overlap with the engine's E*, |f_t| = k_t |ξ|.
SampleAtPressure freeze(const dem::System& sys, double target, const dem::CompressionReport& r) {
  SampleAtPressure s;
  s.p_target_Pa = target;
  s.report = report_json(r, target);
  s.void_ratio = r.void_ratio;
  const auto& p = sys.particles();
  const auto& m = sys.materials().at(0);
  s.E_engine_Pa = m.E_Pa;
  s.poisson = m.poisson;
  const std::size_t n = p.size();
  s.network.cell_h = sys.cell().h;
  s.network.radius_m.assign(n, 0.0);
  std::vector<Eigen::Vector3d> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    s.network.radius_m[p.id[i]] = p.radius[i];
    x[p.id[i]] = Eigen::Vector3d(p.x[i], p.y[i], p.z[i]);
  }
  const Eigen::Matrix3d h = sys.cell().h, hinv = h.inverse();
  const double E_star = effective_modulus(m.E_Pa, m.poisson);
  const double G_star = effective_shear_modulus(m.E_Pa, m.poisson);
  for (const auto& c : sys.contacts()) {
    const std::size_t a = c.id_a, b = c.id_b;
    Eigen::Vector3d ds = hinv * (x[b] - x[a]);
    for (int k = 0; k < 3; ++k) ds[k] -= std::round(ds[k]);
    const Eigen::Vector3d l = h * ds;
    const double ra = s.network.radius_m[a], rb = s.network.radius_m[b];
    const double delta = ra + rb - l.norm();
    if (!(delta > 0)) continue;  // history kept for a pair that has just separated
    pipeline::NetworkContact nc;
    nc.i = a, nc.j = b;
    nc.branch_m = {l[0], l[1], l[2]};
    nc.R_star_m = effective_radius(ra, rb);
    nc.force_N = laws::hertz_force(delta, E_star, nc.R_star_m);
    s.network.contacts.push_back(nc);
    const double a_c = laws::hertz_contact_radius(delta, nc.R_star_m);
    const double xi = std::sqrt(c.xi_x * c.xi_x + c.xi_y * c.xi_y + c.xi_z * c.xi_z);
    s.tangential_force_N.push_back(std::min(laws::mindlin_no_slip_stiffness(G_star, a_c) * xi, m.friction * nc.force_N));
  }
  // Second method for the smooth case: the engine's own linear response (dem_core/gmax,
  // with geometric and history terms) — the mean of its three shear moduli C44..C66.
  try {
    dem::LinearResponseSettings ls;
    ls.active_set = false;
    const auto lr = dem::linear_response(sys, ls);
    if (lr.stick.valid)
      s.report["G_dem_linear_response_Pa"] = (lr.stick.C(3, 3) + lr.stick.C(4, 4) + lr.stick.C(5, 5)) / 3.0;
    else
      s.report["G_dem_linear_response_note"] = lr.stick.note;
  } catch (const std::exception& e) {
    s.report["G_dem_linear_response_note"] = std::string("dem_core/gmax linear_response failed: ") + e.what();
  }
  return s;
}

}  // namespace

nlohmann::json network_to_json(const SampleAtPressure& s) {
  nlohmann::json j;
  j["p_target_Pa"] = s.p_target_Pa;
  j["report"] = s.report;
  j["void_ratio"] = s.void_ratio;
  j["E_engine_Pa"] = s.E_engine_Pa;
  j["poisson"] = s.poisson;
  std::vector<double> h(9);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h[3 * r + c] = s.network.cell_h(r, c);
  j["cell_h_m"] = h;
  j["radius_m"] = s.network.radius_m;
  std::vector<std::size_t> ci, cj;
  std::vector<double> l, f, rs;
  for (const auto& c : s.network.contacts) {
    ci.push_back(c.i), cj.push_back(c.j), f.push_back(c.force_N), rs.push_back(c.R_star_m);
    l.insert(l.end(), c.branch_m.begin(), c.branch_m.end());
  }
  j["contact_i"] = ci;
  j["contact_j"] = cj;
  j["branch_m"] = l;
  j["force_N"] = f;
  j["R_star_m"] = rs;
  j["tangential_force_N"] = s.tangential_force_N;
  return j;
}

SampleAtPressure network_from_json(const nlohmann::json& j) {
  SampleAtPressure s;
  s.p_target_Pa = j.at("p_target_Pa");
  s.report = j.at("report");
  s.void_ratio = j.at("void_ratio");
  s.E_engine_Pa = j.at("E_engine_Pa");
  s.poisson = j.at("poisson");
  const auto h = j.at("cell_h_m").get<std::vector<double>>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s.network.cell_h(r, c) = h.at(3 * r + c);
  s.network.radius_m = j.at("radius_m").get<std::vector<double>>();
  const auto ci = j.at("contact_i").get<std::vector<std::size_t>>();
  const auto cj = j.at("contact_j").get<std::vector<std::size_t>>();
  const auto l = j.at("branch_m").get<std::vector<double>>();
  const auto f = j.at("force_N").get<std::vector<double>>();
  const auto rs = j.at("R_star_m").get<std::vector<double>>();
  for (std::size_t k = 0; k < ci.size(); ++k) {
    pipeline::NetworkContact c;
    c.i = ci[k], c.j = cj[k], c.force_N = f[k], c.R_star_m = rs[k];
    c.branch_m = {l[3 * k], l[3 * k + 1], l[3 * k + 2]};
    s.network.contacts.push_back(c);
  }
  s.tangential_force_N = j.at("tangential_force_N").get<std::vector<double>>();
  return s;
}

std::vector<SampleAtPressure> prepare_samples(
    const SampleSettings& o, const std::filesystem::path& state_dir,
    const std::function<std::optional<SampleAtPressure>(std::size_t k)>& cached,
    const std::function<void(std::size_t k, const SampleAtPressure&)>& done,
    const std::function<void(double fraction, const std::string& note)>& progress) {
  std::filesystem::create_directories(state_dir);
  const std::size_t np = o.pressures_Pa.size();
  std::vector<SampleAtPressure> out(np);
  // The latest pressure already done (cached result + its state file) is where we resume.
  std::size_t first = 0;
  for (std::size_t k = 0; k < np; ++k) {
    auto c = cached(k);
    const auto state = state_dir / ("sample_p" + std::to_string(k) + ".h5");
    if (!c || !std::filesystem::exists(state)) break;
    out[k] = *c;
    first = k + 1;
  }
  if (first == np) return out;
  std::optional<dem::System> sys;
  if (first > 0) {
    sys.emplace(dem::system_from_state(
        formats::read_dem_state((state_dir / ("sample_p" + std::to_string(first - 1) + ".h5")).string()), o.threads));
  } else {
    const formats::GradingTable grading =
        o.psd.empty() ? dem::default_grading() : formats::read_grading_table(o.psd.string());
    const auto diameters = dem::sample_diameters(grading, o.particles, o.seed);
    dem::LooseGas gas = dem::make_loose_gas(diameters, 0.3, o.seed);
    dem::EngineSettings engine;
    engine.threads = o.threads;
    sys.emplace(gas.cell, std::move(gas.particles),
                std::vector<dem::Material>{dem::Material{o.E_Pa, o.poisson, o.mu, o.density_kg_m3}}, engine);
  }
  for (std::size_t k = first; k < np; ++k) {
    dem::CompressionSettings cs;
    cs.target_pressure_Pa = o.pressures_Pa[k];
    cs.inertial_number = o.inertial_number;
    cs.max_steps = o.max_steps;
    cs.gas_strain_per_step = o.gas_strain_per_step;
    cs.progress = [&](double f, const std::string& stage) {
      progress((double(k) + f) / double(np), "p' " + std::to_string(long(o.pressures_Pa[k] / 1e3)) + " kPa: " + stage);
    };
    const dem::CompressionReport r = dem::compress_isotropic(*sys, cs);
    out[k] = freeze(*sys, o.pressures_Pa[k], r);
    formats::DemState st = dem::checkpoint_state(*sys);
    st.seed = o.seed;
    formats::write_dem_state((state_dir / ("sample_p" + std::to_string(k) + ".h5")).string(), st);
    done(k, out[k]);
  }
  return out;
}

}  // namespace graincal::pipeline_tool
