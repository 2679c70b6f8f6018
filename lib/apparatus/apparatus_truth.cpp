#include "lib/apparatus/apparatus_truth.hpp"

#include <charconv>

#include "lib/apparatus/virtual_apparatus.hpp"
#include "lib/laws/contact_geometry.hpp"

namespace graincal::apparatus {

namespace {

std::string shortest(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

nlohmann::json optional_json(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); }

}  // namespace

nlohmann::json make_truth(const Config& c, const TruthExtras& x, const std::vector<Phase>& phases) {
  using nlohmann::json;
  const ContactGeometry geometry(c.pair.radius1_m, c.pair.radius2_m, c.pair.poisson);
  json t;
  // The keys of tests/data/bench/truth.json, then the rest.
  t["test"] = to_string(c.test);
  t["specimen"] = c.pair.specimen;
  t["material"] = c.pair.material;
  t["E_Pa"] = c.pair.E_Pa;
  t["poisson"] = c.pair.poisson;
  t["radius1_m"] = c.pair.radius1_m;
  t["radius2_m"] = c.pair.radius2_m;
  t["plastic_offset_m"] = c.grain.plastic_offset_m;
  t["asperity_crush_force_N"] = c.grain.asperity_crush_force_N;
  t["mu"] = c.grain.mu;
  t["slip_factor"] = c.grain.slip_factor;
  t["contact_point_m"] = c.normal.approach_m;
  t["E_star_Pa"] = effective_modulus(c.pair.E_Pa, c.pair.poisson);
  t["G_star_Pa"] = effective_shear_modulus(c.pair.E_Pa, c.pair.poisson);
  t["R_star_m"] = geometry.R_star();
  t["sample_rate_Hz"] = c.sample_rate_Hz;
  t["seed"] = c.seed;
  t["rows"] = x.rows;
  if (c.test == TestKind::normal) t["max_force_N"] = c.normal.max_force_N;
  if (c.test != TestKind::normal) {
    const double N = c.tangential.normal_force_N;
    t["normal_force_N"] = N;
    t["delta_slip_m"] = slip_displacement_m(c, N);
    t["kt0_N_per_m"] = initial_tangential_stiffness_N_per_m(c, N);
    t["reversal"] = x.reversals > 0;
    t["reversals"] = x.reversals;
  }
  // What the run did to the contact beyond the declared values.
  t["final_plastic_offset_m"] = x.final_plastic_offset_m;
  t["largest_normal_force_N"] = x.largest_normal_force_N;
  t["creep_total_m"] = x.creep_total_m;
  t["slip_accumulated_m"] = x.slip_accumulated_m;
  t["final_mu"] = x.final_mu;
  t["step_row"] = x.step_row >= 0 ? json(x.step_row) : json();
  t["popin_rows"] = x.popin_rows;
  t["rows_not_recorded"] = x.rows_not_recorded;

  const NormalProtocol& n = c.normal;
  t["protocol"]["normal"] = {{"approach_m", n.approach_m},
                             {"rate_m_per_s", n.rate_m_per_s},
                             {"unload_rate_m_per_s", n.unload_rate_m_per_s},
                             {"max_force_N", n.max_force_N},
                             {"hold_top_s", n.hold_top_s},
                             {"cycles", n.cycles},
                             {"cycle_unload_force_N", n.cycle_unload_force_N},
                             {"hold_bottom_s", n.hold_bottom_s},
                             {"retract_past_separation_m", n.retract_past_separation_m},
                             {"step_forces_N", n.step_forces_N},
                             {"step_hold_s", n.step_hold_s}};
  const TangentialProtocol& tp = c.tangential;
  t["protocol"]["tangential"] = {{"normal_force_N", tp.normal_force_N},
                                 {"shear_rate_m_per_s", tp.shear_rate_m_per_s},
                                 {"legs_m", tp.legs_m},
                                 {"hold_before_shear_s", tp.hold_before_shear_s}};
  const ApparatusEffects& e = c.effects;
  t["effects"] = {{"normal_compliance_m_per_N", e.normal_compliance_m_per_N},
                  {"tangential_compliance_m_per_N", e.tangential_compliance_m_per_N},
                  {"normal_drift_m_per_s", e.normal_drift_m_per_s},
                  {"tangential_drift_m_per_s", e.tangential_drift_m_per_s},
                  {"normal_force_baseline_N", e.normal_force_baseline_N},
                  {"tangential_force_baseline_N", e.tangential_force_baseline_N},
                  {"sled_friction_N", e.sled_friction_N},
                  {"servo_wobble_amplitude_N", e.servo_wobble_amplitude_N},
                  {"servo_wobble_frequency_Hz", e.servo_wobble_frequency_Hz},
                  {"slip_hardening_per_m", e.slip_hardening_per_m},
                  {"creep_law", to_string(e.creep_law)},
                  {"creep_amplitude_m", e.creep_amplitude_m},
                  {"creep_time_s", e.creep_time_s}};
  const Disturbances& d = c.disturbances;
  t["disturbances"] = {{"ripple_amplitude_N", d.ripple_amplitude_N},
                       {"ripple_period_s", d.ripple_period_s},
                       {"step_m", d.step_m},
                       {"step_at_force_N", optional_json(d.step_at_force_N)},
                       {"step_at_time_s", optional_json(d.step_at_time_s)},
                       {"popin_m", d.popin_m},
                       {"popin_at_force_N", d.popin_at_force_N}};
  const Recording& rec = c.recording;
  t["recording"] = {{"start_at_force_N", optional_json(rec.start_at_force_N)},
                    {"normal_disp_sign", rec.normal_disp_sign},
                    {"time_restarts_each_phase", rec.time_restarts_each_phase},
                    {"disp_zero_before_contact", rec.disp_zero_before_contact}};
  t["noise"] = {{"force_sigma_N", c.noise.force_sigma_N},
                {"disp_sigma_m", c.noise.disp_sigma_m},
                {"held_force_sigma_N", c.noise.held_force_sigma_N},
                {"force_resolution_N", c.noise.force_resolution_N},
                {"disp_resolution_m", c.noise.disp_resolution_m}};
  json list = json::array();
  for (const Phase& p : phases)
    list.push_back({{"kind", to_string(p.kind)}, {"begin", p.begin}, {"end", p.end}, {"direction", p.direction}});
  t["phases"] = std::move(list);
  return t;
}

std::map<std::string, std::string> bench_metadata(const Config& c) {
  std::map<std::string, std::string> m;
  m["apparatus"] = "graincal virtual apparatus";
  m["sample_rate_Hz"] = shortest(c.sample_rate_Hz);
  if (c.noise.force_resolution_N > 0) m["force_resolution_N"] = shortest(c.noise.force_resolution_N);
  if (c.noise.disp_resolution_m > 0) m["disp_resolution_um"] = shortest(c.noise.disp_resolution_m * 1e6);
  return m;
}

}  // namespace graincal::apparatus
