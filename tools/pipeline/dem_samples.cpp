#include "tools/pipeline/dem_samples.hpp"

#include <cmath>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/prepare/contact_change.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/system_state.hpp"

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

// The System's current state as the engine's contact network, plus the engine's own
// linear response (unmodified: Hertz, its history terms) as the cross-check number.
SampleAtPressure freeze(const dem::System& sys, double target, nlohmann::json report, double void_ratio) {
  SampleAtPressure s;
  s.p_target_Pa = target;
  s.report = std::move(report);
  s.void_ratio = void_ratio;
  const auto& m = sys.materials().at(0);
  s.E_engine_Pa = m.E_Pa;
  s.poisson = m.poisson;
  s.network = dem::contact_network(sys);
  for (const auto& c : s.network.contacts) s.tangential_force_N.push_back(c.ft.norm());
  try {
    dem::LinearResponseSettings ls;
    ls.active_set = false;
    const auto lr = dem::linear_response(s.network, ls);
    if (lr.stick.valid)
      s.report["G_dem_linear_response_Pa"] = (lr.stick.C(3, 3) + lr.stick.C(4, 4) + lr.stick.C(5, 5)) / 3.0;
    else
      s.report["G_dem_linear_response_note"] = lr.stick.note;
  } catch (const std::exception& e) {
    s.report["G_dem_linear_response_note"] = std::string("dem_core/gmax linear_response failed: ") + e.what();
  }
  return s;
}

std::filesystem::path state_file(const std::filesystem::path& dir, std::size_t k) {
  return dir / ("sample_p" + std::to_string(k) + ".h5");
}

// Servo to p′_k (up to `attempts` times), checkpoint to `file`, continue from the file just
// written (as a resumed run does: the same bits either way) and freeze the network.
SampleAtPressure equilibrate(std::optional<dem::System>& sys, const SampleSettings& o, std::size_t k,
                             const std::filesystem::path& file,
                             const std::function<void(double, const std::string&)>& progress) {
  const std::size_t np = o.pressures_Pa.size();
  dem::CompressionSettings cs;
  cs.target_pressure_Pa = o.pressures_Pa[k];
  cs.inertial_number = o.inertial_number;
  cs.max_steps = o.max_steps;
  cs.gas_strain_per_step = o.gas_strain_per_step;
  dem::CompressionReport r;
  nlohmann::json misses = nlohmann::json::array();
  long steps = 0;
  double seconds = 0;
  int attempt = 0;
  for (; attempt < std::max(1, o.attempts); ++attempt) {
    cs.progress = [&](double f, const std::string& stage) {
      progress((double(k) + f) / double(np), "p' " + std::to_string(long(o.pressures_Pa[k] / 1e3)) + " kPa: " + stage);
    };
    r = dem::compress_isotropic(*sys, cs);
    steps += r.steps;
    seconds += r.seconds_wall;
    if (r.converged || r.stopped) break;
    misses.push_back({{"steps", r.steps}, {"failure", r.failure}, {"max_stress_error", r.max_stress_error},
                      {"unbalanced_force_ratio", r.unbalanced_force_ratio}, {"creep_ok", r.creep_ok}});
  }
  nlohmann::json rep = report_json(r, o.pressures_Pa[k]);
  rep["steps"] = steps;  // all attempts together
  rep["seconds_wall"] = seconds;
  rep["attempts"] = std::min(attempt + 1, std::max(1, o.attempts));
  rep["attempts_allowed"] = std::max(1, o.attempts);
  rep["steps_per_attempt"] = o.max_steps;
  rep["missed_attempts"] = misses;
  formats::DemState st = dem::checkpoint_state(*sys);
  st.seed = o.recipe.seed;
  formats::write_dem_state(file.string(), st);
  sys.emplace(dem::system_from_state(formats::read_dem_state(file.string()), o.recipe.engine.threads));
  return freeze(*sys, o.pressures_Pa[k], std::move(rep), r.void_ratio);
}

}  // namespace

nlohmann::json network_to_json(const SampleAtPressure& s) {
  const dem::ContactNetwork& n = s.network;
  nlohmann::json j;
  j["p_target_Pa"] = s.p_target_Pa;
  j["report"] = s.report;
  j["void_ratio"] = s.void_ratio;
  j["E_engine_Pa"] = s.E_engine_Pa;
  j["poisson"] = s.poisson;
  std::vector<double> h(9);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h[3 * r + c] = n.h(r, c);
  j["cell_h_m"] = h;
  j["volume_m3"] = n.volume_m3;
  j["solid_fraction"] = n.solid_fraction;
  j["radius_m"] = n.radius;
  std::vector<std::size_t> ca, cb;
  std::vector<double> l, delta, arm_a, arm_b, kn, kt, fn, ft, mu;
  for (const auto& c : n.contacts) {
    ca.push_back(c.a), cb.push_back(c.b), delta.push_back(c.delta), arm_a.push_back(c.arm_a);
    arm_b.push_back(c.arm_b), kn.push_back(c.kn), kt.push_back(c.kt), fn.push_back(c.fn), mu.push_back(c.mu);
    for (int k = 0; k < 3; ++k) l.push_back(c.l[k]), ft.push_back(c.ft[k]);
  }
  j["contact_a"] = ca;
  j["contact_b"] = cb;
  j["branch_m"] = l;
  j["overlap_m"] = delta;
  j["arm_a_m"] = arm_a;
  j["arm_b_m"] = arm_b;
  j["kn_N_per_m"] = kn;
  j["kt_N_per_m"] = kt;
  j["fn_N"] = fn;
  j["ft_N"] = ft;
  j["mu"] = mu;
  return j;
}

SampleAtPressure network_from_json(const nlohmann::json& j) {
  SampleAtPressure s;
  s.p_target_Pa = j.at("p_target_Pa");
  s.report = j.at("report");
  s.void_ratio = j.at("void_ratio");
  s.E_engine_Pa = j.at("E_engine_Pa");
  s.poisson = j.at("poisson");
  dem::ContactNetwork& n = s.network;
  const auto h = j.at("cell_h_m").get<std::vector<double>>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) n.h(r, c) = h.at(3 * r + c);
  n.volume_m3 = j.at("volume_m3");
  n.solid_fraction = j.at("solid_fraction");
  n.radius = j.at("radius_m").get<std::vector<double>>();
  n.particles = n.radius.size();
  const auto ca = j.at("contact_a").get<std::vector<std::size_t>>();
  const auto cb = j.at("contact_b").get<std::vector<std::size_t>>();
  const auto l = j.at("branch_m").get<std::vector<double>>();
  const auto delta = j.at("overlap_m").get<std::vector<double>>();
  const auto arm_a = j.at("arm_a_m").get<std::vector<double>>();
  const auto arm_b = j.at("arm_b_m").get<std::vector<double>>();
  const auto kn = j.at("kn_N_per_m").get<std::vector<double>>();
  const auto kt = j.at("kt_N_per_m").get<std::vector<double>>();
  const auto fn = j.at("fn_N").get<std::vector<double>>();
  const auto ft = j.at("ft_N").get<std::vector<double>>();
  const auto mu = j.at("mu").get<std::vector<double>>();
  for (std::size_t k = 0; k < ca.size(); ++k) {
    dem::NetworkContact c;
    c.a = ca[k], c.b = cb[k];
    c.l = Eigen::Vector3d(l.at(3 * k), l.at(3 * k + 1), l.at(3 * k + 2));
    c.n = c.l.normalized();
    c.delta = delta.at(k), c.arm_a = arm_a.at(k), c.arm_b = arm_b.at(k);
    c.kn = kn.at(k), c.kt = kt.at(k), c.fn = fn.at(k), c.mu = mu.at(k);
    c.ft = Eigen::Vector3d(ft.at(3 * k), ft.at(3 * k + 1), ft.at(3 * k + 2));
    n.contacts.push_back(c);
    s.tangential_force_N.push_back(c.ft.norm());
  }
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
    if (!c || !std::filesystem::exists(state_file(state_dir, k))) break;
    out[k] = *c;
    first = k + 1;
  }
  if (first == np) return out;
  std::optional<dem::System> sys;
  if (first > 0) {
    sys.emplace(dem::system_from_state(formats::read_dem_state(state_file(state_dir, first - 1).string()), o.recipe.engine.threads));
  } else {
    sys.emplace(dem::prepare_sample(o.recipe));
  }
  for (std::size_t k = first; k < np; ++k) {
    out[k] = equilibrate(sys, o, k, state_file(state_dir, k), progress);
    done(k, out[k]);
  }
  return out;
}

std::vector<SampleAtPressure> reequilibrate_samples(
    const SampleSettings& o, const std::filesystem::path& from_dir, const dem::ContactChange& change,
    const std::filesystem::path& state_dir, const std::function<std::optional<SampleAtPressure>(std::size_t k)>& cached,
    const std::function<void(std::size_t k, const SampleAtPressure&)>& done,
    const std::function<void(double fraction, const std::string& note)>& progress) {
  std::filesystem::create_directories(state_dir);
  std::vector<SampleAtPressure> out(o.pressures_Pa.size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (auto c = cached(k); c && std::filesystem::exists(state_file(state_dir, k))) {
      out[k] = *c;
      continue;
    }
    formats::DemState st = formats::read_dem_state(state_file(from_dir, k).string());
    dem::apply_contact_change(st, change);
    std::optional<dem::System> sys;
    sys.emplace(dem::system_from_state(st, o.recipe.engine.threads));
    out[k] = equilibrate(sys, o, k, state_file(state_dir, k), progress);
    done(k, out[k]);
  }
  return out;
}

}  // namespace graincal::pipeline_tool

