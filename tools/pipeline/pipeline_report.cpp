#include "tools/pipeline/pipeline_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "lib/laws/contact_geometry.hpp"
#include "lib/version.hpp"
#include "tools/plot/fit_plots.hpp"
#include "tools/plot/gnuplot.hpp"
#include "tools/report/html_report.hpp"

namespace graincal::pipeline_tool {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json finite(double v) { return std::isfinite(v) ? json(v) : json(); }

json comparison_json(const pipeline::GmaxComparison& c) {
  return {{"p_Pa", c.p_Pa}, {"void_ratio", c.void_ratio}, {"G_sim_Pa", c.G_sim_Pa}, {"G_target_Pa", c.G_target_Pa},
          {"rms_log_error", c.rms_log_error}, {"n_sim", c.n_sim}, {"n_target", c.n_target},
          {"n_target_nominal", c.n_target_nominal}, {"n_error", c.n_error},
          {"power_law", {{"A_Pa_at_100kPa", c.sim_fit.A_Pa}, {"n", c.sim_fit.n},
                         {"rms_log_residual", c.sim_fit.rms_log_residual}}}};
}

json stiffness_json(const pipeline::StiffnessParameters& p) {
  return {{"E_Pa", p.E_Pa}, {"poisson", p.poisson}, {"kt_ratio", p.kt_ratio}, {"roughness_m", p.roughness_m},
          {"roughness_force_N", p.roughness_m > 0 ? json(p.roughness_force_N) : json()},
          {"law", p.roughness_m > 0 ? "rough_hertz" : "hertz"}};
}

json calibration_json(const calibration::GmaxCalibrationResult& c) {
  json ps = json::array();
  for (const auto& p : c.parameters)
    ps.push_back({{"name", p.name}, {"lower", p.lower}, {"upper", p.upper}, {"start", p.start}, {"value", p.value},
                  {"bounds_from", p.source}, {"at_lower_bound", p.at_lower_bound},
                  {"at_upper_bound", p.at_upper_bound},
                  {"reading", p.at_lower_bound || p.at_upper_bound
                                  ? std::string("ON ITS ") + (p.at_lower_bound ? "LOWER" : "UPPER") +
                                        " BOUND: the target wants it beyond the grain tests' range; the value is "
                                        "that bound, not a calibrated value"
                                  : std::string("inside its bounds")}});
  json hist = json::array();
  for (const auto& h : c.history) hist.push_back({{"x", h.x}, {"error", h.error}});
  return {{"algorithm", c.algorithm}, {"evaluations", c.evaluations}, {"initial_error", c.initial_error},
          {"final_error", c.final_error}, {"nlopt_code", c.nlopt_code}, {"stop_reason", c.stop_reason},
          {"parameters", ps}, {"history", hist}};
}

// READY when the sample met every stop criterion of dem_core/prepare/isotropic_compression;
// otherwise NOT READY and which criterion it missed.
std::string ready_text(const json& report) {
  const long steps = report.value("steps", 0L);
  const int attempts = report.value("attempts", 1);
  const std::string how = std::to_string(steps) + " steps, " + std::to_string(attempts) + " attempt" +
                          (attempts > 1 ? "s" : "");
  if (report.value("converged", false)) return "READY (" + how + ")";
  return "NOT READY (" + how + "): " + report.value("failure", std::string("?"));
}

std::string fmt(double v, int prec = 4) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}

// What the calibration result means, in words, from its numbers (a parameter on its bound
// is reported as such, never as a finding).
std::string calibration_reading(const PipelineResults& r) {
  std::string t;
  const auto& ps = r.calibration.parameters;
  if (ps.size() < 2) return t;
  const auto& E = ps[0];
  const auto& d = ps[1];
  if (E.at_upper_bound || E.at_lower_bound)
    t += "E ends ON ITS " + std::string(E.at_upper_bound ? "UPPER" : "LOWER") + " BOUND (" + fmt(E.value / 1e9) +
         " GPa, the " + (E.at_upper_bound ? "largest" : "smallest") +
         " E the grain tests allow): the target wants E beyond the fitted range, so E is not calibrated and the "
         "roughness found with it (" + fmt(d.value * 1e6) + " um) only says what the slope allows at that bound. ";
  else
    t += "E " + fmt(E.value / 1e9) + " GPa lies inside the grain tests' range. ";
  if (d.at_lower_bound || d.at_upper_bound)
    t += "The roughness is ON ITS " + std::string(d.at_upper_bound ? "UPPER" : "LOWER") + " BOUND. ";
  if (!r.E_free_calibration.parameters.empty()) {
    const auto& Ef = r.E_free_calibration.parameters[0];
    const auto& df = r.E_free_calibration.parameters[1];
    t += "With E free (0.5..3x the fitted mean) the target is met at E " + fmt(Ef.value / 1e9) + " GPa and roughness " +
         fmt(df.value * 1e6) + " um (RMS ln G error " + fmt(r.E_free_calibration.final_error) + ")" +
         (Ef.value > r.E_bounds[1] ? ", E above every grain tested: the target is NOT reachable inside the fitted E range "
                                     "at this error"
                                   : "") + ". ";
  }
  if (std::isfinite(r.asperity_offset_m) && r.asperity_offset_m > 0)
    t += "The grain tests' asperity offset is " + fmt(r.asperity_offset_m * 1e6) + " um" +
         (d.at_lower_bound || !(d.value > 0)
              ? std::string(" (the calibration uses none of it)")
              : " (" + fmt(r.asperity_offset_m / d.value, 3) + "x the calibrated roughness)");
  if (std::isfinite(r.reversible_fraction))
    t += "; on unloading " + fmt(100 * r.reversible_fraction, 3) +
         " % of it comes back, so the grain tests support an elastic roughness of about " +
         fmt(std::max(0.0, r.reversible_fraction) * r.asperity_offset_m * 1e6, 3) +
         " um for a small-strain law: the layer they measure is mostly crushed on first loading and cannot "
         "supply the softening that n = 0.5 needs";
  t += ".";
  return t;
}

void write_json(const fs::path& p, const json& j) {
  std::ofstream out(p, std::ios::binary);
  out << j.dump(1) << "\n";
  if (!out) throw std::runtime_error("cannot write " + p.string());
}

double pvalue(const json& doc, const std::string& name) {
  if (doc.contains("parameters_after") && doc["parameters_after"].contains(name) &&
      doc["parameters_after"][name]["value"].is_number())
    return doc["parameters_after"][name]["value"].get<double>();
  if (doc.contains("parameters") && doc["parameters"].contains(name) && doc["parameters"][name]["value"].is_number())
    return doc["parameters"][name]["value"].get<double>();
  return NAN;
}

// Quartile box of one set (gnuplot candlesticks: x box_min whisker_min whisker_max box_max).
std::array<double, 5> five_numbers(std::vector<double> v) {
  if (v.empty()) return {NAN, NAN, NAN, NAN, NAN};
  std::sort(v.begin(), v.end());
  auto q = [&](double f) {
    const double i = f * double(v.size() - 1);
    const std::size_t lo = std::size_t(std::floor(i));
    const std::size_t hi = std::min(v.size() - 1, lo + 1);
    return v[lo] + (i - double(lo)) * (v[hi] - v[lo]);
  };
  return {v.front(), q(0.25), q(0.5), q(0.75), v.back()};
}

std::string render_boxes(const std::vector<double>& x, const std::vector<std::array<double, 5>>& boxes,
                         const std::string& xlabel, const std::string& ylabel, const std::string& title,
                         const fs::path& png) {
  const fs::path dat = png.string() + ".dat", gp = png.string() + ".gp";
  {
    std::ofstream d(dat);
    for (std::size_t k = 0; k < x.size(); ++k)
      d << x[k] << ' ' << boxes[k][0] << ' ' << boxes[k][1] << ' ' << boxes[k][2] << ' ' << boxes[k][3] << ' '
        << boxes[k][4] << '\n';
  }
  {
    std::ofstream g(gp);
    g << "set terminal pngcairo size 900,500 noenhanced\nset output '" << png.string() << "'\n"
      << "set title \"" << title << "\"\nset xlabel \"" << xlabel << "\"\nset ylabel \"" << ylabel << "\"\n"
      << "set boxwidth 0.5 relative\nset style fill empty\nset key off\nset xtics (";
    for (std::size_t k = 0; k < x.size(); ++k) g << (k ? ", " : "") << "'" << fmt(x[k], 4) << "' " << k;
    g << ")\nset xrange [-0.6:" << double(x.size()) - 0.4 << "]\n"
      << "plot '" << dat.string() << "' using 0:3:2:6:5 with candlesticks whiskerbars lw 1.5, '' using 0:4:4:4:4 "
      << "with candlesticks lw 2.5 lc rgb '#c03030'\n";
  }
  const std::string cmd = "gnuplot '" + gp.string() + "' > '" + png.string() + ".log' 2>&1";
  if (std::system(cmd.c_str()) != 0 || !fs::exists(png)) {
    fs::remove(png);  // a half-written image must not be linked
    return "gnuplot failed, see " + png.string() + ".log";
  }
  return "";
}

// A log's diagnosis verdict in a word or a line: white, explained by X, explained only by
// an implausible X (check the apparatus), unexplained structure; "-" without a diagnosis.
std::string diagnosis_verdict(const json& d) {
  if (!d.is_object() || !d.value("usable", false)) return "-";
  if (d.contains("verdict_text")) return d.value("verdict_text", std::string("-"));
  return d.value("unexplained_structure", false) ? "unexplained structure" : "white";  // a diagnosis before verdicts
}

void note_plot(const std::string& msg, const std::string& what) {
  if (!msg.empty()) std::fprintf(stderr, "graincal pipeline: plot %s: %s\n", what.c_str(), msg.c_str());
}

}  // namespace

std::string unusable_reason(const json& doc) {
  if (!doc.is_object()) return "no result";
  if (doc.contains("usable")) return doc.value("usable", false) ? "" : doc.value("message", std::string("not usable"));
  std::string why;
  for (const char* section : {"normal", "tangential"})
    if (doc.contains(section) && !doc[section].value("usable", false))
      why += (why.empty() ? "" : "; ") + doc[section].value("message", std::string(section) + ": not usable");
  return why;
}

std::vector<std::string> left_out_of_params(const PipelineResults& r) {
  std::vector<std::string> names;
  for (const auto& l : r.logs)
    if (!unusable_reason(l.fit).empty() && !unusable_reason(l.diagnosis).empty()) names.push_back(l.name);
  return names;
}

json results_json(const PipelineResults& r) {
  json j;
  j["schema"] = "graincal-pipeline/1";
  j["tool_version"] = version();
  j["config"] = r.config_file;
  j["stages"] = r.stages;
  json logs = json::array();
  for (const auto& l : r.logs) {
    json e = {{"name", l.name}, {"sha256", l.sha256}, {"test", l.test}, {"fit_usable", l.fit.value("usable", false)}};
    if (l.diagnosis.is_object()) {
      e["effects_found"] = l.diagnosis.value("effects_found", json::array());
      e["unexplained_structure"] = l.diagnosis.value("unexplained_structure", false);
      e["verdict"] = diagnosis_verdict(l.diagnosis);
      e["error_before"] = l.diagnosis.value("error_before", json());
      e["error_after"] = l.diagnosis.value("error_after", json());
    }
    json ps;
    for (const char* n : {"E_Pa", "plastic_offset_m", "soft_start_force_N", "mu", "delta_slip_m", "kt0_N_per_m"})
      if (std::isfinite(pvalue(l.diagnosis.is_object() ? l.diagnosis : l.fit, n)) || std::isfinite(pvalue(l.fit, n)))
        ps[n] = finite(std::isfinite(pvalue(l.diagnosis, n)) ? pvalue(l.diagnosis, n) : pvalue(l.fit, n));
    e["parameters"] = ps;
    logs.push_back(e);
  }
  j["logs"] = logs;
  j["rejected"] = r.rejected;
  j["params"] = {{"file", "params.toml"}, {"E_mean_Pa", r.params.E.mean_Pa}, {"E_std_Pa", r.params.E.std_Pa},
                 {"E_distribution", formats::to_string(r.params.E.kind)}, {"poisson", r.params.poisson},
                 {"mu", r.params.mu}, {"kt_ratio", r.params.tangential.kt_ratio},
                 {"density_kg_m3", r.params.density_kg_m3}, {"warnings", r.ranges.warnings},
                 {"left_out", left_out_of_params(r)}};
  json samples = json::array();
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    const auto& s = r.samples[k];
    json e = s.report;
    e["contacts"] = s.network.contacts.size();
    e["ready"] = s.report.value("converged", false);
    e["state_file"] = "dem/sample_p" + std::to_string(k) + ".h5";
    samples.push_back(e);
  }
  j["dem"] = {{"particles", r.particles}, {"engine", "graincal::dem (Hertz-Mindlin, periodic cell, stress servo)"},
              {"seconds_this_run", r.dem_seconds}, {"samples", samples},
              {"gmax_method",
               "dem_core/gmax/linear_response (the engine's stiffness matrix of the frozen packing: rattlers "
               "removed, geometric pre-stress terms, relaxation of translations and rotations, sticking "
               "contacts), with k_n and k_t from the contact law at each contact's engine force "
               "(tools/pipeline/sample_gmax.hpp)"}};
  j["dem"]["gmax_cross_check"] = r.cross_check;
  json target = {{"kind", r.target.kind == pipeline::GmaxTarget::Kind::hardin ? "hardin" : "points"},
                 {"name", r.target.name}};
  if (r.target.kind == pipeline::GmaxTarget::Kind::hardin)
    target["hardin"] = {{"A", r.target.A}, {"B", r.target.B}, {"n", r.target.n},
                        {"formula", "G_max = A (B - e)^2/(1 + e) p'^n, G_max and p' in kPa"}};
  if (r.target.kind == pipeline::GmaxTarget::Kind::points) {
    json p_Pa = json::array(), G_Pa = json::array(), e = json::array();
    for (const auto& pt : r.target.points) {
      p_Pa.push_back(pt.p_Pa);
      G_Pa.push_back(pt.G_Pa);
      e.push_back(pt.void_ratio ? json(*pt.void_ratio) : json(nullptr));
    }
    target["points"] = {{"p_Pa", p_Pa}, {"G_Pa", G_Pa}, {"void_ratio", e},
                        {"interpolation", "log-log between the points, along the end segments beyond them"}};
  }
  j["target"] = target;
  j["gmax"] = {{"smooth_hertz_mindlin", comparison_json(r.smooth)},
               {"smooth_parameters", stiffness_json(r.smooth_parameters)},
               {"smooth_E_calibrated", comparison_json(r.smooth_E_only)},
               {"smooth_E_calibration", calibration_json(r.smooth_E_only_calibration)}};
  json loop = {{"available", r.loop_available},
               {"error_before", r.smooth.rms_log_error},
               {"n_before", r.smooth.n_sim},
               {"n_target", r.smooth.n_target},
               {"n_target_nominal", r.smooth.n_target_nominal},
               {"error_metric", "RMS over the pressures of ln(G_sim / G_target)"},
               {"residual", {{"n_error_before", r.smooth.n_error},
                             {"reading", r.smooth.n_error < 0
                                             ? "smooth Hertz-Mindlin G_max grows too slowly with p' (n below target)"
                                             : "smooth Hertz-Mindlin n is not below the target"}}},
               {"trace", {{"mean_contact_force_N", r.trace_mean_force_N},
                          {"kn_measured_over_hertz_at_mean_force", r.trace_kn_ratio},
                          {"asperity_offset_m", finite(r.asperity_offset_m)},
                          {"asperity_force_N", finite(r.asperity_force_N)},
                          {"asperity_found_by_diagnosis", r.asperity_found_by_diagnosis},
                          {"source", "normal tests' fitted asperity layer (hertz_plastic_offset: plastic_offset_m, "
                                     "soft_start_force_N), diagnosis parameters_after where usable"}}}};
  if (r.loop_available) {
    // after = the dynamic DEM rerun with the calibrated rough law when it ran; the
    // force-matched evaluation on the smooth samples (what the calibration used) beside it
    const pipeline::GmaxComparison& after = r.rough_dynamic ? *r.rough_dynamic : *r.rough;
    loop["error_after"] = after.rms_log_error;
    loop["n_after"] = after.n_sim;
    loop["after_from"] = !r.rough_dynamic ? "rough_hertz force-matched on the smooth samples"
                         : r.rough_dem_start == "gas"
                             ? "rough_hertz in the dynamic DEM (new samples prepared with it from the loose gas)"
                             : "rough_hertz in the dynamic DEM (each smooth sample re-equilibrated at its p' with it)";
    loop["error_after_force_matched"] = r.rough->rms_log_error;
    loop["n_after_force_matched"] = r.rough->n_sim;
    if (r.rough_dynamic) {
      loop["rough_dem"] = comparison_json(*r.rough_dynamic);
      json rs = json::array();
      for (std::size_t k = 0; k < r.rough_samples.size(); ++k) {
        json e = r.rough_samples[k].report;
        e["contacts"] = r.rough_samples[k].network.contacts.size();
        e["ready"] = r.rough_samples[k].report.value("converged", false);
        e["state_file"] = "dem_rough/sample_p" + std::to_string(k) + ".h5";
        rs.push_back(e);
      }
      loop["rough_dem_samples"] = rs;
      loop["rough_dem_start"] = r.rough_dem_start;
      loop["rough_dem_seconds_this_run"] = r.rough_dem_seconds;
    }
    loop["law_after"] = stiffness_json(r.rough_parameters);
    loop["law_after_file"] = r.calibrated_params_file;
    loop["rough_with_measured_roughness"] = comparison_json(r.rough_measured);
    loop["rough_calibrated"] = comparison_json(*r.rough);
    loop["calibration"] = calibration_json(r.calibration);
    loop["dem_evaluations"] = r.calibration.evaluations;  // G_max of every sample, per evaluation
    loop["gmax_evaluations_total"] = r.gmax_evaluations;  // + the smooth E-only calibration
    loop["final_error"] = r.calibration.final_error;
    loop["calibration_reading"] = calibration_reading(r);
    loop["E_free_check"] = calibration_json(r.E_free_calibration);
    json mapping = {{"grain_test_asperity_offset_m", finite(r.asperity_offset_m)},
                    {"grain_test_soft_start_force_N", finite(r.asperity_force_N)},
                    {"per_log", r.reversibility},
                    {"reversible_fraction_mean", finite(r.reversible_fraction)},
                    {"units", "delta_r = plastic_offset_m (m) and F_r = soft_start_force_N (N) one to one: the "
                              "same curve delta(F) (lib/laws/rough_hertz.hpp calls hertz_plastic_offset's "
                              "kernel); the DEM grains have the tested grains' size (mean contact forces "
                              "0.1..1.2 N at 50..400 kPa, F_r 0.25 N), so no rescaling is due"},
                    {"why_it_matters", "G_max probes an unload-reload stiffness at the prevailing force; "
                                       "rough_hertz's delta_r is an ELASTIC layer; the grain tests fit the "
                                       "FIRST LOADING, where a crushed (plastic) layer looks the same. Only the "
                                       "part that comes back on unloading may enter a small-strain law."}};
    if (r.rough_reversible) {
      mapping["roughness_supported_m"] = r.rough_reversible_parameters.roughness_m;
      mapping["with_supported_roughness"] = comparison_json(*r.rough_reversible);
    }
    loop["roughness_mapping"] = mapping;
  } else {
    loop["unavailable_because"] = r.loop_unavailable_reason;
  }
  loop["E_bounds_Pa"] = r.E_bounds;
  loop["E_bounds_from"] = r.E_bounds_source;
  j["sample_scale_loop"] = loop;
  if (r.band_draws >= 2)
    j["uncertainty"] = {{"draws", r.band_draws}, {"mode", r.band_mode},
                        {"E_distribution", {{"kind", formats::to_string(r.band_E_distribution.kind)},
                                            {"mean_Pa", r.band_E_distribution.mean_Pa},
                                            {"std_Pa", r.band_E_distribution.std_Pa}}},
                        {"p_Pa", r.smooth.p_Pa}, {"G_low_Pa", r.band_low_Pa}, {"G_median_Pa", r.band_median_Pa},
                        {"G_high_Pa", r.band_high_Pa},
                        {"why", r.band_mode == "per_particle"
                                    ? "E is a property of each grain: the between-grain spread the normal tests show "
                                      "is drawn per particle (a sample of N grains averages it, as a real one does); "
                                      "the band is the spread over draws"
                                    : "one E per sample drawn from the between-grain distribution: an upper bound of "
                                      "the band (a real sample averages its grains)"},
                        {"G_draws_Pa", r.band_G_draws_Pa},
                        {"mu", {{"mode", r.band_mu_mode},
                                {"draws", r.band_mu},
                                {"between_test_std", r.band_mu_std},
                                {"samples_not_ready", r.band_not_ready},
                                {"note", r.band_mu_note},
                                {"why", "mu is drawn per sample: the tests measure mu per grain pair and the engine "
                                        "gives a pair min(mu_i, mu_j), so per-particle draws would shift the "
                                        "contacts' mu below the fits'. A frozen packing's G_max (no sliding at small "
                                        "strain) does not depend on mu; mu acts through the fabric, so every draw "
                                        "re-equilibrates the smooth samples at its p' with its mu (as the seed "
                                        "re-equilibrates at a new mu) and the calibrated law is evaluated "
                                        "force-matched on them"}}}};
  else
    j["uncertainty"] = {{"draws", 0}, {"available", false}};
  return j;
}

void write_results(const PipelineResults& r) {
  const fs::path dir = r.out_dir;
  const fs::path plots = dir / "plots";
  fs::create_directories(plots);
  const json j = results_json(r);
  write_json(dir / "pipeline.json", j);
  std::vector<report::Section> sections;

  // --- overview
  {
    report::Section s;
    s.title = "Summary";
    const auto& L = j["sample_scale_loop"];
    s.paragraphs.push_back("Config " + r.config_file + "; " + std::to_string(r.logs.size()) + " apparatus logs; DEM " +
                           std::to_string(r.particles) + " spheres at " + std::to_string(r.samples.size()) +
                           " pressures. Every number on this page is in pipeline.json.");
    const bool stopped_on_bound = r.calibrated_params_file.find("_at_bound") != std::string::npos;
    report::Table t{"Sample-scale loop",
                    {"quantity", "smooth Hertz-Mindlin",
                     stopped_on_bound ? "rough Hertz (stopped on a bound: not calibrated)" : "rough Hertz (calibrated)",
                     "target"},
                    {}, "pipeline.json"};
    t.rows.push_back({"RMS ln G_max error", fmt(r.smooth.rms_log_error),
                      r.loop_available ? fmt(r.rough->rms_log_error) : "unavailable", "0"});
    t.rows.push_back({"exponent n", fmt(r.smooth.n_sim), r.loop_available ? fmt(r.rough->n_sim) : "unavailable",
                      fmt(r.smooth.n_target)});
    if (r.rough_dynamic) {
      t.rows.push_back({"RMS ln G_max error, DEM rerun with the rough law", "", fmt(r.rough_dynamic->rms_log_error), "0"});
      t.rows.push_back({"exponent n, DEM rerun with the rough law", "", fmt(r.rough_dynamic->n_sim), fmt(r.smooth.n_target)});
    }
    auto bound_note = [](const calibration::CalibratedParameter& p) {
      return p.at_upper_bound ? std::string(" (ON ITS UPPER BOUND: not a finding)")
                              : p.at_lower_bound ? std::string(" (ON ITS LOWER BOUND: not a finding)") : std::string();
    };
    if (r.loop_available) {
      t.rows.push_back({"E (GPa)", fmt(r.smooth_parameters.E_Pa / 1e9),
                        fmt(r.rough_parameters.E_Pa / 1e9) + bound_note(r.calibration.parameters[0]),
                        "grain tests: " + fmt(r.E_bounds[0] / 1e9) + " .. " + fmt(r.E_bounds[1] / 1e9)});
      t.rows.push_back({"roughness delta_r (um)", "0",
                        fmt(r.rough_parameters.roughness_m * 1e6) + bound_note(r.calibration.parameters[1]),
                        "grain tests: " + fmt(r.asperity_offset_m * 1e6)});
      t.rows.push_back({"G_max evaluations (NLopt " + r.calibration.algorithm + ")", "",
                        std::to_string(r.calibration.evaluations), ""});
    }
    std::size_t ready = 0, ready_rough = 0;
    for (const auto& smp : r.samples) ready += smp.report.value("converged", false);
    for (const auto& smp : r.rough_samples) ready_rough += smp.report.value("converged", false);
    t.rows.push_back({"DEM samples READY", std::to_string(ready) + " of " + std::to_string(r.samples.size()),
                      r.rough_samples.empty() ? std::string("-")
                                              : std::to_string(ready_rough) + " of " +
                                                    std::to_string(r.rough_samples.size()) + " (DEM rerun)",
                      std::to_string(r.samples.size())});
    s.tables.push_back(t);
    report::Table st{"Stages", {"stage", "this run"}, {}, ""};
    for (const auto& [k, v] : r.stages) st.rows.push_back({k, v});
    s.tables.push_back(st);
    for (const auto& x : r.rejected)
      s.paragraphs.push_back("REJECTED: " + x.value("log", std::string()) + " (" + x.value("stage", std::string()) +
                             "): " + x.value("reason", std::string()));
    for (const auto& name : left_out_of_params(r))
      s.paragraphs.push_back("Left out of params.toml: " + name + " (neither a usable fit nor a usable diagnosis).");
    if (!r.loop_available) s.paragraphs.push_back("Sample-scale loop unavailable: " + r.loop_unavailable_reason);
    if (r.loop_available) s.paragraphs.push_back("Reading of the calibration: " + calibration_reading(r));
    const bool on_bound = r.calibrated_params_file.find("_at_bound") != std::string::npos;
    if (!r.calibrated_params_file.empty())
      s.paragraphs.push_back(
          (on_bound ? "NOT a calibrated law: a parameter ended on its bound, so the result is written to " +
                          r.calibrated_params_file + " beside this page for inspection only (its first note says which)."
                    : "The calibrated law is written to " + r.calibrated_params_file +
                          " beside this page: graincal dem prepare --params " + r.calibrated_params_file +
                          " runs it in graincal's DEM (the LAMMPS, LIGGGHTS and YADE decks have no rough law)."));
    if (r.band_draws >= 2)
      s.paragraphs.push_back(
          "The G_max band draws E (" + r.band_mode + ")" +
          (r.band_mu_mode == "per_sample"
               ? " and mu (one per sample, between-test std " + fmt(r.band_mu_std, 3) +
                     "): each draw re-equilibrates the smooth samples at its p' with its mu, because G_max of a "
                     "frozen packing does not depend on mu and mu acts through the fabric."
               : "; mu is not drawn: " + r.band_mu_note + "."));
    (void)L;
    sections.push_back(s);
  }

  // --- grain tests: fits, residuals before/after diagnosis
  {
    report::Section s;
    s.title = "Grain tests: fits and diagnosis";
    report::Table t{"Per log", {"log", "test", "E (GPa)", "delta0 (um)", "F_y (N)", "mu", "effects found",
                                "RMSE before (N)", "RMSE after (N)", "verdict"}, {}, "pipeline.json"};
    for (const auto& l : r.logs) {
      const json& d = l.diagnosis.is_object() ? l.diagnosis : l.fit;
      std::string eff;
      for (const auto& e : l.diagnosis.value("effects_found", json::array())) {
        if (!eff.empty()) eff += '+';
        eff += e.get<std::string>();
      }
      const auto rb = l.diagnosis.contains("error_before") ? l.diagnosis["error_before"].value("rmse_N", NAN) : NAN;
      const auto ra = l.diagnosis.contains("error_after") ? l.diagnosis["error_after"].value("rmse_N", NAN) : NAN;
      t.rows.push_back({l.name, l.test, fmt(pvalue(d, "E_Pa") / 1e9), fmt(pvalue(d, "plastic_offset_m") * 1e6),
                        fmt(pvalue(d, "soft_start_force_N")), fmt(pvalue(d, "mu")), eff.empty() ? "-" : eff, fmt(rb),
                        fmt(ra), diagnosis_verdict(l.diagnosis)});
      // fit plot (when fitted in this run, or already there from the run that fitted)
      const std::string fit_png = "plots/" + l.name + ".fit.png";
      if (l.normal && l.normal->summary.usable) note_plot(plot::plot_normal_fit(*l.normal, dir / fit_png, l.name), fit_png);
      if (l.tangential && !l.tangential->legs.empty())
        note_plot(plot::plot_tangential_fit(*l.tangential, dir / fit_png, l.name), fit_png);
      const std::string fit_json = "plots/" + l.name + ".fit.json";
      write_json(dir / fit_json, l.fit);
      if (fs::exists(dir / fit_png)) s.figures.push_back({fit_png, fit_json, l.name + ": fit of the " + l.test + " test"});
      // residuals before / after diagnosis
      // a rejected log's diagnosis has no residual to draw (it is named in the summary)
      if (l.diagnosis.contains("residual_rows") && unusable_reason(l.diagnosis).empty()) {
        const auto& rr = l.diagnosis["residual_rows"];
        plot::Figure f;
        f.title = l.name + ": residual before / after diagnosis";
        f.height_px = 500;
        plot::Panel a{"time (s)", "residual before (N)", {}, 1.0, false, {}};
        const auto tt = rr["time_s"].get<std::vector<double>>();
        a.series.push_back({"base law", tt, rr["residual_before_N"].get<std::vector<double>>(), "points pt 7 ps 0.3"});
        plot::Panel b{"time (s)", "residual after (N)", {}, 1.0, false, {}};
        b.series.push_back({eff.empty() ? "no effect found" : eff, tt, rr["residual_after_N"].get<std::vector<double>>(),
                            "points pt 7 ps 0.3 lc rgb '#c03030'"});
        f.panels = {a, b};
        const std::string png = "plots/" + l.name + ".residuals.png", js = "plots/" + l.name + ".diagnosis.json";
        note_plot(plot::render_png(f, dir / png), png);
        write_json(dir / js, l.diagnosis);
        if (fs::exists(dir / png)) s.figures.push_back({png, js, l.name + ": residuals before / after diagnosis (" +
                                                                     (eff.empty() ? "no effect" : eff) + ")"});
      }
    }
    s.tables.insert(s.tables.begin(), t);
    sections.push_back(s);
  }

  // --- k_n(δ) and δ_slip, k_t0 vs N
  {
    report::Section s;
    s.title = "Contact stiffness from the grain tests";
    plot::Figure f;
    f.title = "normal tangent stiffness kn = dF/d(delta): data, fitted law, smooth Hertz 2E*a";
    plot::Panel p{"normal displacement (um)", "kn (N/m)", {}, 1.0, true, {}};
    json kj = json::object();
    for (const auto& l : r.logs) {
      if (!l.fit.contains("stiffness")) continue;
      const auto& st = l.fit["stiffness"];
      std::vector<double> x = st["disp_m"].get<std::vector<double>>();
      for (auto& v : x) v *= 1e6;
      auto pos = [&](const char* key) {
        std::vector<double> xx, yy;
        const auto y = st[key].get<std::vector<double>>();
        for (std::size_t k = 0; k < x.size() && k < y.size(); ++k)
          if (y[k] > 0) xx.push_back(x[k]), yy.push_back(y[k]);
        return std::pair{xx, yy};
      };
      auto [x1, y1] = pos("data_N_per_m");
      auto [x2, y2] = pos("law_N_per_m");
      auto [x3, y3] = pos("hertz_2Ea_N_per_m");
      p.series.push_back({l.name + " data", x1, y1, "points pt 7 ps 0.3"});
      p.series.push_back({l.name + " law", x2, y2, "lines lw 2"});
      p.series.push_back({l.name + " Hertz 2E*a", x3, y3, "lines dt 2"});
      kj[l.name] = st;
    }
    if (!p.series.empty()) {
      f.panels = {p};
      note_plot(plot::render_png(f, plots / "kn_delta.png"), "kn_delta");
      write_json(plots / "kn_delta.json", kj);
      if (fs::exists(plots / "kn_delta.png"))
        s.figures.push_back({"plots/kn_delta.png", "plots/kn_delta.json",
                             "k_n(delta): softer than Hertz while the asperity layer gives way"});
    }
    std::vector<double> N, ds, kt;
    for (const auto& l : r.logs)
      for (const auto& leg : l.fit.value("legs", json::array())) {
        if (!leg.value("usable", false)) continue;
        const double dsv = pvalue(leg, "delta_slip_m"), ktv = pvalue(leg, "kt0_N_per_m");
        if (!std::isfinite(dsv) || !std::isfinite(ktv)) continue;
        N.push_back(leg.value("normal_force_N", NAN)), ds.push_back(dsv * 1e6), kt.push_back(ktv);
      }
    if (!N.empty()) {
      plot::Figure g;
      g.title = "tangential tests: slip displacement and initial stiffness vs normal force";
      g.panels = {plot::Panel{"normal force N (N)", "delta-slip (um)", {{"legs", N, ds, "points pt 7 ps 1.2"}}, 1.0,
                              false, {}},
                  plot::Panel{"normal force N (N)", "kt0 (N/m)", {{"legs", N, kt, "points pt 5 ps 1.2"}}, 1.0, false,
                              {}}};
      note_plot(plot::render_png(g, plots / "slip_vs_N.png"), "slip_vs_N");
      write_json(plots / "slip_vs_N.json", {{"normal_force_N", N}, {"delta_slip_um", ds}, {"kt0_N_per_m", kt}});
      if (fs::exists(plots / "slip_vs_N.png"))
        s.figures.push_back({"plots/slip_vs_N.png", "plots/slip_vs_N.json", "delta_slip and k_t0 vs N, every shear leg"});
    }
    sections.push_back(s);
  }

  // --- G_max–p′
  {
    report::Section s;
    s.title = "G_max - p' against the target";
    s.paragraphs.push_back(
        "G_max of each DEM sample by linear response of its frozen contact network; target: " +
        (r.target.name.empty() ? std::string("config [target]") : r.target.name) +
        ", evaluated at each sample's void ratio. The band: E drawn from its fitted distribution (" + r.band_mode +
        ", " + std::to_string(r.band_draws) + " draws)" +
        (r.band_mu_mode == "per_sample" ? " and mu (per sample, each draw re-equilibrated)" : "") +
        " with the calibrated law.");
    std::vector<double> pk;
    for (double p : r.smooth.p_Pa) pk.push_back(p / 1e3);
    auto mpa = [](const std::vector<double>& v) {
      std::vector<double> o;
      for (double x : v) o.push_back(x / 1e6);
      return o;
    };
    plot::Figure f;
    f.title = "Gmax - p' (DEM linear response vs target)";
    plot::Panel p{"p' (kPa)", "Gmax (MPa)", {}, 1.0, true, {}};
    p.series.push_back({"target", pk, mpa(r.smooth.G_target_Pa), "linespoints lw 2 pt 6 lc rgb 'black'"});
    p.series.push_back({"smooth Hertz-Mindlin, fitted E (n " + fmt(r.smooth.n_sim, 3) + ")", pk, mpa(r.smooth.G_sim_Pa),
                        "linespoints pt 7 lc rgb '#3060c0'"});
    p.series.push_back({"smooth, E calibrated (n " + fmt(r.smooth_E_only.n_sim, 3) + ")", pk,
                        mpa(r.smooth_E_only.G_sim_Pa), "linespoints dt 2 pt 7 lc rgb '#3060c0'"});
    if (r.loop_available)
      p.series.push_back({"rough Hertz, calibrated (n " + fmt(r.rough->n_sim, 3) + ")", pk, mpa(r.rough->G_sim_Pa),
                          "linespoints lw 2 pt 5 lc rgb '#c03030'"});
    if (r.rough_dynamic) {
      std::vector<double> pr;
      for (double x : r.rough_dynamic->p_Pa) pr.push_back(x / 1e3);
      p.series.push_back({"rough Hertz, DEM rerun (n " + fmt(r.rough_dynamic->n_sim, 3) + ")", pr,
                          mpa(r.rough_dynamic->G_sim_Pa), "linespoints lw 2 pt 9 lc rgb '#e08000'"});
    }
    if (r.band_draws >= 2) {
      p.series.push_back({"band low", pk, mpa(r.band_low_Pa), "lines dt 3 lc rgb '#c03030'"});
      p.series.push_back({"band high", pk, mpa(r.band_high_Pa), "lines dt 3 lc rgb '#c03030'"});
    }
    f.panels = {p};
    note_plot(plot::render_png(f, plots / "gmax_p.png"), "gmax_p");
    write_json(plots / "gmax_p.json", {{"gmax", j["gmax"]}, {"sample_scale_loop", j["sample_scale_loop"]},
                                       {"uncertainty", j["uncertainty"]}});
    if (fs::exists(plots / "gmax_p.png"))
      s.figures.push_back({"plots/gmax_p.png", "plots/gmax_p.json", "G_max - p' (log scale): target, DEM, band"});
    report::Table t{"Per pressure", {"p' (kPa)", "sample", "e", "Z", "contacts", "G target (MPa)", "G smooth (MPa)",
                                     "G rough (MPa)", "band (MPa)"}, {}, "pipeline.json"};
    for (std::size_t k = 0; k < r.samples.size(); ++k)
      t.rows.push_back({fmt(pk[k]), ready_text(r.samples[k].report), fmt(r.samples[k].void_ratio),
                        fmt(r.samples[k].report.value("Z", NAN)),
                        std::to_string(r.samples[k].network.contacts.size()), fmt(r.smooth.G_target_Pa[k] / 1e6),
                        fmt(r.smooth.G_sim_Pa[k] / 1e6), r.loop_available ? fmt(r.rough->G_sim_Pa[k] / 1e6) : "-",
                        r.band_draws >= 2 ? fmt(r.band_low_Pa[k] / 1e6) + " .. " + fmt(r.band_high_Pa[k] / 1e6) : "-"});
    s.tables.push_back(t);
    if (r.rough_dynamic) {
      report::Table tr{std::string("DEM rerun with the calibrated rough law (engine normal law rough_hertz; ") +
                           (r.rough_dem_start == "gas" ? "new samples from the loose gas"
                                                       : "each smooth sample re-equilibrated at its p' under it") +
                           ")",
                       {"p' (kPa)", "sample", "e", "Z", "G target (MPa)", "G rough DEM (MPa)"}, {}, "pipeline.json"};
      for (std::size_t k = 0; k < r.rough_samples.size(); ++k)
        tr.rows.push_back({fmt(r.rough_dynamic->p_Pa[k] / 1e3), ready_text(r.rough_samples[k].report),
                           fmt(r.rough_samples[k].void_ratio), fmt(r.rough_samples[k].report.value("Z", NAN)),
                           fmt(r.rough_dynamic->G_target_Pa[k] / 1e6), fmt(r.rough_dynamic->G_sim_Pa[k] / 1e6)});
      s.tables.push_back(tr);
    }
    sections.push_back(s);
  }

  // --- contact-scale statistics of the samples: k_n histogram, f_s/f_n boxes
  if (!r.samples.empty()) {
    report::Section s;
    s.title = "Contacts in the DEM samples";
    const auto& mid = r.samples[r.samples.size() / 2];
    auto histogram = [&](const pipeline::StiffnessParameters& sp) {
      std::vector<double> lk;
      for (const auto& c : mid.network.contacts) {
        const auto k = pipeline::contact_stiffness(
            c.fn, effective_radius(mid.network.radius[c.a], mid.network.radius[c.b]), c.a, c.b, sp);
        if (k.kn_N_per_m > 0) lk.push_back(std::log10(k.kn_N_per_m));
      }
      return lk;
    };
    const auto ls = histogram(r.smooth_parameters);
    const auto lr = r.loop_available ? histogram(r.rough_parameters) : std::vector<double>{};
    double lo = 1e300, hi = -1e300;
    for (double v : ls) lo = std::min(lo, v), hi = std::max(hi, v);
    for (double v : lr) lo = std::min(lo, v), hi = std::max(hi, v);
    const int bins = 30;
    auto bin = [&](const std::vector<double>& v) {
      std::vector<double> x(bins), y(bins, 0.0);
      for (int b = 0; b < bins; ++b) x[b] = std::pow(10.0, lo + (b + 0.5) * (hi - lo) / bins);
      for (double u : v) y[std::min(bins - 1, int((u - lo) / (hi - lo + 1e-300) * bins))] += 1;
      return std::pair{x, y};
    };
    if (!ls.empty() && hi > lo) {
      auto [xs, ys] = bin(ls);
      plot::Figure f;
      f.title = "kn of the contacts at p' " + fmt(mid.p_target_Pa / 1e3) + " kPa";
      plot::Panel p{"kn (N/m)", "contacts", {{"smooth Hertz", xs, ys, "histeps lw 2 lc rgb '#3060c0'"}}, 1.0, false, {}};
      json hj = {{"p_Pa", mid.p_target_Pa}, {"kn_bin_centre_N_per_m", xs}, {"smooth_count", ys}};
      if (!lr.empty()) {
        auto [xr, yr] = bin(lr);
        p.series.push_back({"rough Hertz (calibrated)", xr, yr, "histeps lw 2 lc rgb '#c03030'"});
        hj["rough_count"] = yr;
      }
      f.panels = {p};
      note_plot(plot::render_png(f, plots / "kn_histogram.png"), "kn_histogram");
      write_json(plots / "kn_histogram.json", hj);
      if (fs::exists(plots / "kn_histogram.png"))
        s.figures.push_back({"plots/kn_histogram.png", "plots/kn_histogram.json",
                             "histogram of contact k_n (bins equal in log10 k_n)"});
    }
    std::vector<double> px;
    std::vector<std::array<double, 5>> boxes;
    json bj = json::array();
    for (const auto& smp : r.samples) {
      std::vector<double> ratio;
      for (std::size_t c = 0; c < smp.network.contacts.size() && c < smp.tangential_force_N.size(); ++c)
        if (smp.network.contacts[c].fn > 0) ratio.push_back(smp.tangential_force_N[c] / smp.network.contacts[c].fn);
      const auto b = five_numbers(ratio);
      px.push_back(smp.p_target_Pa / 1e3);
      boxes.push_back(b);
      bj.push_back({{"p_Pa", smp.p_target_Pa}, {"min", b[0]}, {"q1", b[1]}, {"median", b[2]}, {"q3", b[3]},
                    {"max", b[4]}, {"contacts", ratio.size()}});
    }
    note_plot(render_boxes(px, boxes, "p' (kPa)", "f_s / f_n", "mobilised friction f_s/f_n of the contacts (mu " +
                                                                   fmt(r.params.mu, 3) + ")",
                           plots / "fs_fn_boxes.png"),
              "fs_fn_boxes");
    write_json(plots / "fs_fn_boxes.json", bj);
    if (fs::exists(plots / "fs_fn_boxes.png"))
      s.figures.push_back({"plots/fs_fn_boxes.png", "plots/fs_fn_boxes.json",
                           "f_s/f_n per pressure: min, quartiles (box, median in red), max"});
    sections.push_back(s);
  }
  report::write_report(dir, "GrainCal pipeline report", sections);
}

}  // namespace graincal::pipeline_tool
