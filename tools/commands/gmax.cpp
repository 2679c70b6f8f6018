// graincal gmax — small-strain shear modulus G_max of DEM samples, and Hardin's law over p′.
//   graincal gmax STATE.h5...                     measure prepared states
//   graincal gmax --params P.toml --pressures 25,50,100 --out DIR
//                 one sample prepared and taken through the pressures in turn (kPa), as a
//                 laboratory specimen is loaded in stages
// Methods: `linear` (stiffness matrix, dem_core/gmax/linear_response.hpp), `probe` (a small
// drained triaxial load–unload with a no-strain control, dem_core/gmax/strain_probe.hpp),
// `both`. What is reported as G_max (printed beside each number):
//   linear → the all-sticking linear response: the elastic response on reversal. Bender
//            elements and resonant columns strain the sample by ~1e-6 and back, cycle after
//            cycle; on each reversal every contact sticks again (Mindlin–Deresiewicz), so
//            they see the sticking stiffness, not the first-loading one where contacts at
//            the Coulomb limit slide. The active-set (first-loading) value is printed beside.
//   probe  → the unload slope of the load–unload pair (the reversal).
// Outputs in DIR: gmax.json, gmax_p.png (G_max–p′, log axes, the fitted law), probe_<p>.png
// (q–ε_q with the fitted slope), and the states state_<p>kPa.h5 when prepared here. The
// JSON, plots and --table rows are written atomically (data_formats/text/atomic_write.hpp); a
// DIR made by a run that fails before its first output is removed again.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "data_formats/params/dem_params.hpp"
#include "data_formats/state/dem_state.hpp"
#include "data_formats/text/output_folder.hpp"
#include "data_formats/text/text_output.hpp"
#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/gmax/contact_statistics.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/gmax/strain_probe.hpp"
#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "dem_core/prepare/sample_recipe.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "lib/fit/hardin.hpp"
#include "tools/commands/command.hpp"
#include "tools/plot/gnuplot.hpp"
#include "tools/progress/progress.hpp"

namespace graincal::cli {
namespace {

struct GmaxOptions {
  std::vector<std::string> states;
  std::string params, out;
  std::vector<double> pressures_kPa;
  std::string method = "linear";
  bool stick = false;
  std::size_t particles = 1000;
  std::uint64_t seed = 1;
  int threads = 1;
  double probe_strain = 1e-6;
  long probe_steps = 10000;
  double reference_pressure_Pa = 1.0e5;
  std::string label, table, hardin_table;  // rows appended to TSV tables (examples/seed-study)
};

nlohmann::json timings_json(const dem::SolveTimings& t) {
  return {{"assembly_s", t.assembly_s}, {"analysis_s", t.analysis_s}, {"factorisation_s", t.factorisation_s},
          {"solve_s", t.solve_s}, {"iterations", t.iterations}, {"factorisations", t.factorisations},
          {"factor_entries", t.factor_entries}, {"factor_nonzeros", t.factor_nonzeros},
          {"factor_flops", t.factor_flops}, {"solver", t.solver}};
}

// The last preparation stage recorded in the state: converged and creep-free?
std::string readiness(const formats::DemState& st) {
  const auto it = st.text.find("statistics_json");
  if (it == st.text.end()) return "unknown";
  const nlohmann::json j = nlohmann::json::parse(it->second, nullptr, false);
  if (!j.is_array() || j.empty()) return "unknown";
  const nlohmann::json& last = j.back();
  if (last.value("converged", false)) return "ready";
  return "NOT READY: " + last.value("failure", std::string("?"));
}

// Whether a measured point may enter the Hardin fit: its preparation converged (the record
// written by this run, else the state's own). "unknown" (a state without a record) enters,
// and says so in the point's readiness.
bool prepared_ready(const nlohmann::json& point) {
  if (point.contains("preparation")) return point["preparation"].value("converged", false);
  return point.value("readiness", std::string("unknown")).rfind("NOT READY", 0) != 0;
}

nlohmann::json moduli_json(const dem::Moduli& m) {
  return {{"valid", m.valid}, {"note", m.note}, {"G_triaxial_Pa", m.G_triaxial_Pa},
          {"G_isotropic_Pa", m.G_isotropic_Pa}, {"K_isotropic_Pa", m.K_isotropic_Pa},
          {"lateral_ratio", m.lateral_ratio}};
}

// A TSV table gets one more row (its header first when it is new or empty). The table is
// read, extended and written whole: appending in place would leave a cut row on a full disk.
void append_row(const std::string& table, const std::string& header, const std::string& row) {
  std::ifstream in(table, std::ios::binary);
  std::ostringstream old;
  if (in) old << in.rdbuf();
  formats::write_file_atomically(table, (old.str().empty() ? header : old.str()) + row);
}

struct Point {
  double p_Pa = 0, G_max_Pa = 0;
  double G_active_Pa = 0;  // the first-loading (active-set) value, when valid
  bool ok = false, active_ok = false;
  std::string label;
  nlohmann::json json;
};

Point measure(const formats::DemState& st, const GmaxOptions& o, const std::string& name) {
  Point pt;
  dem::System sys = dem::system_from_state(st, o.threads);
  const dem::PackingMeasures pm = sys.packing_measures();
  const dem::ContactNetwork net = dem::contact_network(sys);
  const dem::ContactStatistics cs = dem::contact_statistics(net, 20);
  const dem::WaltonModuli w = dem::walton_moduli(net);
  pt.p_Pa = pm.step.mean_stress_Pa;
  nlohmann::json j = {{"state", name}, {"p_Pa", pt.p_Pa}, {"q_Pa", pm.step.deviator_stress_Pa},
                      {"void_ratio", 1.0 / pm.solid_fraction - 1.0}, {"solid_fraction", pm.solid_fraction},
                      {"Z", pm.step.coordination}, {"Z_mechanical", pm.mechanical_coordination},
                      {"rattler_fraction", pm.rattler_fraction}, {"particles", sys.particles().size()},
                      {"stick", o.stick}};
  j["walton"] = {{"K_Pa", w.K_Pa}, {"G_frictionless_Pa", w.G_frictionless_Pa}, {"G_no_slip_Pa", w.G_no_slip_Pa}};
  j["contacts"] = {{"count", cs.contacts}, {"kn_mean_N_m", cs.kn_mean_N_m},
                   {"kn_bin_edges_N_m", cs.kn_bin_edges_N_m}, {"kn_counts", cs.kn_counts},
                   {"ft_fn_min_q1_median_q3_max", std::vector<double>(cs.ft_fn_quartiles, cs.ft_fn_quartiles + 5)},
                   {"near_limit_fraction", cs.near_limit_fraction}};
  std::printf("%s: p' %.4g kPa  e %.4f  Z %.3f (Z_mech %.3f, rattlers %.1f%%)  contacts near the Coulomb limit %.1f%%\n",
              name.c_str(), pt.p_Pa / 1e3, 1.0 / pm.solid_fraction - 1.0, pm.step.coordination,
              pm.mechanical_coordination, 100 * pm.rattler_fraction, 100 * cs.near_limit_fraction);
  std::printf("  k_n mean %.4g N/m (%.3g..%.3g)  f_s/f_n quartiles %.3f %.3f %.3f  Walton no-slip G %.4g MPa, frictionless %.4g MPa\n",
              cs.kn_mean_N_m, cs.kn_min_N_m, cs.kn_max_N_m, cs.ft_fn_quartiles[1], cs.ft_fn_quartiles[2],
              cs.ft_fn_quartiles[3], w.G_no_slip_Pa / 1e6, w.G_frictionless_Pa / 1e6);
  const bool lin = o.method != "probe", prb = o.method != "linear";
  if (lin) {
    dem::LinearResponseSettings ls;
    ls.active_set = !o.stick;
    const dem::LinearResponseResult lr = dem::linear_response(net, ls);
    j["linear"] = {{"affine", moduli_json(lr.affine)}, {"stick", moduli_json(lr.stick)},
                   {"active_set", lr.has_active ? moduli_json(lr.active) : nlohmann::json(nullptr)},
                   {"particles", lr.particles}, {"rattlers", lr.rattlers}, {"contacts", lr.contacts},
                   {"dofs", lr.dofs}, {"near_limit_contacts", lr.near_limit_contacts},
                   {"sliding_contacts", lr.sliding_contacts}, {"zero_modes_stick", lr.zero_modes_stick},
                   {"zero_modes_active", lr.zero_modes_active}, {"active_iterations", lr.active_iterations},
                   {"active_settled", lr.active_settled}, {"alternating_contacts", lr.alternating_contacts},
                   {"seconds", lr.seconds}, {"stick_timings", timings_json(lr.stick_timings)},
                   {"active_timings", timings_json(lr.active_timings)}};
    std::printf("  solver: %s; stick: assembly %.3g s, ordering %.3g s, factorisation %.3g s (nnz(L) %zu), solves %.3g s (%ld iterations); zero modes %zu\n",
                lr.stick_timings.solver.c_str(), lr.stick_timings.assembly_s, lr.stick_timings.analysis_s,
                lr.stick_timings.factorisation_s,
                lr.stick_timings.factor_nonzeros, lr.stick_timings.solve_s, lr.stick_timings.iterations,
                lr.zero_modes_stick);
    std::printf("  linear response (%zu dof, %.2f s): G stick %.4g MPa  active set %s  affine %.4g MPa  K %.4g MPa\n",
                lr.dofs, lr.seconds, lr.stick.G_triaxial_Pa / 1e6,
                !lr.has_active ? "(--stick)"
                : lr.active.valid ? (std::to_string(lr.active.G_triaxial_Pa / 1e6) + " MPa (" +
                                     std::to_string(lr.sliding_contacts) + " contacts slide)").c_str()
                                  : lr.active.note.c_str(),
                lr.affine.G_triaxial_Pa / 1e6, lr.stick.K_isotropic_Pa / 1e6);
    const bool active_mechanism = lr.has_active && lr.active_mechanism;  // (unsettled: no active G, G_max stands)
    pt.active_ok = lr.has_active && lr.active.valid;
    pt.G_active_Pa = pt.active_ok ? lr.active.G_triaxial_Pa : 0.0;
    j["mechanism"] = !lr.stick.valid || active_mechanism;
    if (lr.stick.valid && !active_mechanism) {
      pt.ok = true;
      pt.G_max_Pa = lr.stick.G_triaxial_Pa;
      pt.label = "linear response, all contacts sticking (elastic response on reversal)";
    } else {
      // A state that gives way under the first increment has no small-strain modulus to
      // report: the reversal value of a sample that is about to rearrange means nothing.
      pt.label = "MECHANISM";
      std::printf("  NO G_max — MECHANISM: %s\n", (lr.stick.valid ? lr.active.note : lr.stick.note).c_str());
    }
  }
  if (prb) {
    dem::StrainProbeSettings ps;
    ps.stick = o.stick;
    ps.axial_strain = o.probe_strain;
    ps.steps_per_ramp = o.probe_steps;
    ps.threads = o.threads;
    tools::ProgressBar bar("probe " + name, 1.0);
    ps.progress = [&](double f, const std::string& s) { bar.update(f, s); };
    ps.stop_requested = [] { return tools::StopSignal::stop_requested(); };
    const dem::StrainProbeResult pr = dem::strain_probe(st, ps);
    j["probe"] = {{"valid", pr.valid}, {"note", pr.note}, {"G_Pa", pr.G_Pa}, {"G_load_Pa", pr.G_load_Pa},
                  {"G_unload_Pa", pr.G_unload_Pa}, {"max_shear_strain", pr.max_shear_strain},
                  {"drift_q_Pa_per_s", pr.drift_q_Pa_per_s}, {"max_lateral_error_Pa", pr.max_lateral_error_Pa},
                  {"max_sliding_contacts", pr.max_sliding_contacts}, {"steps", pr.steps}, {"seconds", pr.seconds}};
    std::printf("  strain probe (%ld steps, %.1f s, max eps_q %.2g): G load %.4g MPa  unload %.4g MPa  %s\n",
                pr.steps, pr.seconds, pr.max_shear_strain, pr.G_load_Pa / 1e6, pr.G_unload_Pa / 1e6,
                pr.valid ? "" : pr.note.c_str());
    if (!o.out.empty() && !pr.eps_q.empty()) {
      plot::Panel pan;
      pan.xlabel = "eps_q";
      pan.ylabel = "q - q0 (Pa)";
      for (int r = 0; r < 2; ++r) {
        plot::Series s{r == 0 ? "load" : "unload", {}, {}, "points pt 7 ps 0.3"};
        for (std::size_t i = 0; i < pr.eps_q.size(); ++i)
          if (pr.ramp[i] == r) { s.x.push_back(pr.eps_q[i]); s.y.push_back(pr.q_Pa[i] - pr.q0_Pa); }
        pan.series.push_back(s);
      }
      plot::Series fit{"3 G_unload eps_q (fitted slope)", {0, pr.max_shear_strain},
                       {0, 3 * pr.G_unload_Pa * pr.max_shear_strain}, "lines lw 2"};
      pan.series.push_back(fit);
      const std::string msg = plot::render_png(plot::Figure{"strain probe " + name, {pan}},
                                               std::filesystem::path(o.out) / ("probe_" + name + ".png"));
      if (!msg.empty()) std::fprintf(stderr, "graincal gmax: plot: %s\n", msg.c_str());
    }
    if (!lin && pr.valid) {
      pt.ok = true;
      pt.G_max_Pa = pr.G_unload_Pa;
      pt.label = "strain probe, unload slope (elastic response on reversal)";
    }
  }
  j["G_max_Pa"] = pt.ok ? nlohmann::json(pt.G_max_Pa) : nlohmann::json(nullptr);
  j["G_max_definition"] = pt.label;
  if (pt.ok) std::printf("  G_max %.4g MPa  [%s]\n", pt.G_max_Pa / 1e6, pt.label.c_str());
  j["readiness"] = readiness(st);
  pt.json = j;
  if (!o.table.empty()) {
    std::ostringstream t;
    const auto run = [&](const char* k) {
      const auto it = st.run.find(k);
      return it == st.run.end() ? std::nan("") : it->second;
    };
    const double E = st.E_Pa.empty() ? run("E_Pa") : st.E_Pa.front();
    const double mu = st.mu.empty() ? run("mu") : st.mu.front();
    const auto num = [](double v, int prec) {
      std::ostringstream os;
      os.precision(prec);
      os << v;
      return os.str();
    };
    const nlohmann::json& lin = j.contains("linear") ? j["linear"] : nlohmann::json::object();
    const auto mpa = [&](const char* which) {
      if (!lin.contains(which) || lin[which].is_null()) return std::string("-");
      return lin[which]["valid"].get<bool>() ? num(lin[which]["G_triaxial_Pa"].get<double>() / 1e6, 4)
                                             : std::string("mechanism");
    };
    t << o.label << '\t' << name << '\t' << num(E / 1e9, 4) << '\t' << num(mu, 3) << '\t'
      << num(pt.p_Pa / 1e3, 4) << '\t' << num(j["void_ratio"].get<double>(), 4) << '\t'
      << num(j["Z"].get<double>(), 4) << '\t' << num(j["Z_mechanical"].get<double>(), 4) << '\t'
      << num(100 * j["rattler_fraction"].get<double>(), 3) << '\t'
      << num(100 * j["contacts"]["near_limit_fraction"].get<double>(), 3) << '\t' << mpa("affine") << '\t'
      << mpa("stick") << '\t' << mpa("active_set") << '\t'
      << (lin.contains("sliding_contacts") ? std::to_string(lin["sliding_contacts"].get<std::size_t>()) : "-") << '\t'
      << (lin.contains("zero_modes_stick")
              ? std::to_string(lin["zero_modes_stick"].get<std::size_t>()) + "/" +
                    std::to_string(lin["zero_modes_active"].get<std::size_t>())
              : "-")
      << '\t' << (pt.ok ? num(pt.G_max_Pa / 1e6, 4) : std::string("MECHANISM (no G_max)")) << '\t'
      << j["readiness"].get<std::string>() << '\n';
    append_row(o.table,
               "label\tstate\tE_GPa\tmu\tp_kPa\te\tZ\tZ_mech\trattlers_pct\tnear_limit_pct\tG_affine_MPa\t"
               "G_stick_MPa\tG_active_MPa\tsliding_contacts\tzero_modes_stick_active\tG_max_MPa\tsample\n",
               t.str());
  }
  return pt;
}

// One row of the Hardin table: the fit over the points given.
void hardin_row(const GmaxOptions& o, const std::string& which, const std::vector<double>& P,
                const std::vector<double>& G) {
  if (o.hardin_table.empty() || P.size() < 2) return;
  const fit::HardinFit h = fit::fit_hardin(P, G, o.reference_pressure_Pa);
  char buf[512];
  std::snprintf(buf, sizeof buf, "%s\t%s\t%zu\t%.4g-%.4g\t%.4g\t%.4g\t%.4g\t%.4f\t%.4f\t%.4f\t%.3g\n",
                o.label.c_str(), which.c_str(), h.points, *std::min_element(P.begin(), P.end()) / 1e3,
                *std::max_element(P.begin(), P.end()) / 1e3, h.A_Pa / 1e6, h.A_low_Pa / 1e6, h.A_high_Pa / 1e6,
                h.n, h.n_low, h.n_high, h.relative_scatter);
  append_row(o.hardin_table, "label\tG_used\tpoints\tp_kPa_range\tA_MPa\tA_low_MPa\tA_high_MPa\tn\tn_low\tn_high\tscatter_lnG\n",
             buf);
}

int run_gmax(const GmaxOptions& o) {
  if (o.method != "linear" && o.method != "probe" && o.method != "both") {
    std::fprintf(stderr, "graincal gmax: --method must be probe, linear or both, got '%s'\n", o.method.c_str());
    return 2;
  }
  if (o.states.empty() == o.params.empty()) {
    std::fprintf(stderr, "graincal gmax: give either state files or --params with --pressures\n");
    return 2;
  }
  if (!o.params.empty() && (o.pressures_kPa.empty() || o.out.empty())) {
    std::fprintf(stderr, "graincal gmax: --params needs --pressures (kPa) and --out\n");
    return 2;
  }
  // Made here, the folder goes again if the run fails before writing into it.
  std::optional<formats::OutputFolder> folder;
  if (!o.out.empty()) folder.emplace(o.out);
  tools::StopSignal stop;
  std::vector<Point> points;
  if (!o.states.empty()) {
    for (const auto& path : o.states)
      points.push_back(measure(formats::read_dem_state(path), o, std::filesystem::path(path).stem().string()));
  } else {
    // The sample the parameter file describes (dem_core/prepare/sample_recipe.hpp: its E or
    // E distribution, μ_prep then μ, damping and normal law), as `dem prepare --params` makes it.
    const dem::SampleRecipe recipe =
        dem::sample_recipe_from_params(formats::read_dem_params(o.params), o.particles, o.seed, o.threads);
    for (const auto& note : recipe.notes) std::fprintf(stderr, "graincal gmax: %s: %s\n", o.params.c_str(), note.c_str());
    const double mu = recipe.mu;
    dem::System sys = dem::prepare_sample(recipe);
    std::printf("graincal gmax: sample of %zu spheres from %s: E %.4g Pa%s, normal law %s, mu_prep %.3g, mu %.3g\n",
                recipe.particles, o.params.c_str(), recipe.E_Pa,
                recipe.particle_E_Pa.empty() ? "" : " (mean; drawn per particle)",
                dem::to_string(recipe.engine.normal_law.kind), recipe.mu_prep, recipe.mu);
    std::uint64_t base_step = 0;
    double base_time = 0;
    std::vector<double> ps = o.pressures_kPa;
    std::sort(ps.begin(), ps.end());
    bool switched = recipe.mu_prep == mu;
    nlohmann::json stages = nlohmann::json::array();
    for (double pk : ps) {
      dem::CompressionSettings cs;
      cs.target_pressure_Pa = pk * 1e3;
      cs.inertial_number = 8e-4;
      tools::ProgressBar bar("prepare " + std::to_string(long(pk)) + " kPa", 1.0);
      cs.progress = [&](double f, const std::string& s) { bar.update(f, s); };
      cs.stop_requested = [] { return tools::StopSignal::stop_requested(); };
      dem::CompressionReport r = dem::compress_isotropic(sys, cs);
      if (!switched && !r.stopped) {  // preparation friction done: the test friction from here on
        dem::switch_friction(sys, mu, o.threads, base_step, base_time);
        switched = true;
        r = dem::compress_isotropic(sys, cs);
      }
      if (r.stopped) return tools::StopSignal::exit_code();
      const std::string name = "p" + std::to_string(long(std::lround(pk))) + "kPa";
      formats::DemState st = dem::checkpoint_state(sys, base_step, base_time);
      // The preparation record, as `dem prepare` keeps it: a later `gmax STATE` reads its readiness.
      stages.push_back({{"target_pressure_Pa", cs.target_pressure_Pa}, {"converged", r.converged},
                        {"failure", r.failure}, {"p_Pa", r.p_Pa}, {"void_ratio", r.void_ratio},
                        {"creep_relative_change", r.creep_relative_change}, {"steps", r.steps},
                        {"mu_prep", recipe.mu_prep}, {"mu", mu}});
      st.seed = recipe.seed;
      st.run["mu_prep"] = recipe.mu_prep;
      st.run["local_damping"] = recipe.local_damping;
      st.text["statistics_json"] = stages.dump();
      formats::write_dem_state((std::filesystem::path(o.out) / ("state_" + name + ".h5")).string(), st);
      if (!r.converged) std::printf("%s: sample NOT READY (%s) — measured anyway, see gmax.json\n", name.c_str(), r.failure.c_str());
      Point pt = measure(st, o, name);
      pt.json["preparation"] = {{"converged", r.converged}, {"failure", r.failure},
                                {"creep_relative_change", r.creep_relative_change}, {"steps", r.steps}};
      points.push_back(pt);
    }
  }
  nlohmann::json out = {{"reference_pressure_Pa", o.reference_pressure_Pa}, {"method", o.method},
                        {"points", nlohmann::json::array()}};
  std::vector<double> P, G, Pa, Ga;
  nlohmann::json left_out = nlohmann::json::array();  // measured, but not a prepared sample
  std::printf("\n%10s %8s %7s %12s  %s\n", "p' (kPa)", "e", "Z", "G_max (MPa)", "definition");
  for (const auto& pt : points) {
    out["points"].push_back(pt.json);
    std::printf("%10.4g %8.4f %7.3f %12s  %s\n", pt.p_Pa / 1e3, pt.json["void_ratio"].get<double>(),
                pt.json["Z"].get<double>(), pt.ok ? std::to_string(pt.G_max_Pa / 1e6).c_str() : "none",
                pt.ok ? pt.label.c_str() : pt.label == "MECHANISM" ? "MECHANISM: no G_max (see notes)" : "no G_max (see notes)");
    if (pt.ok && !prepared_ready(pt.json)) {
      left_out.push_back({{"state", pt.json["state"]}, {"p_Pa", pt.p_Pa},
                          {"why", "its preparation did not reach the stop criteria; G_max is in its point"}});
      continue;
    }
    if (pt.ok) { P.push_back(pt.p_Pa); G.push_back(pt.G_max_Pa); }
    if (pt.active_ok) { Pa.push_back(pt.p_Pa); Ga.push_back(pt.G_active_Pa); }
  }
  if (points.size() >= 2) {
    hardin_row(o, "G_max (sticking)", P, G);
    if (Pa.size() == P.size()) hardin_row(o, "G_active (first loading)", Pa, Ga);
  }
  if (P.size() >= 2) {
    const fit::HardinFit h = fit::fit_hardin(P, G, o.reference_pressure_Pa);
    out["hardin"] = {{"A_Pa", h.A_Pa}, {"A_interval_Pa", {h.A_low_Pa, h.A_high_Pa}}, {"n", h.n},
                     {"n_interval", {h.n_low, h.n_high}}, {"confidence", h.confidence},
                     {"has_intervals", h.has_intervals}, {"relative_scatter", h.relative_scatter},
                     {"points", h.points}, {"reference_pressure_Pa", h.reference_pressure_Pa},
                     {"law", "G_max = A (p'/p_a)^n"}, {"left_out", left_out}};
    for (const auto& l : left_out)
      std::printf("Hardin fit leaves out %s (p' %.4g kPa): %s\n", l["state"].get<std::string>().c_str(),
                  l["p_Pa"].get<double>() / 1e3, l["why"].get<std::string>().c_str());
    std::printf("Hardin: G_max = A (p'/%.0f kPa)^n, A = %.4g MPa [%.4g, %.4g], n = %.4f [%.4f, %.4f] (%.0f%%)%s\n",
                o.reference_pressure_Pa / 1e3, h.A_Pa / 1e6, h.A_low_Pa / 1e6, h.A_high_Pa / 1e6, h.n, h.n_low,
                h.n_high, 100 * h.confidence, h.has_intervals ? "" : " — 2 points, no interval");
    if (!o.out.empty()) {
      plot::Panel pan;
      pan.xlabel = "log10(p'/p_a), p_a = " + std::to_string(long(o.reference_pressure_Pa / 1e3)) + " kPa";
      pan.ylabel = "G_max (Pa)";
      pan.logscale_y = true;
      plot::Series pts{"G_max", {}, G, "points pt 7 ps 1.2"};
      for (double p : P) pts.x.push_back(std::log10(p / o.reference_pressure_Pa));
      plot::Series law{"A (p'/p_a)^n", {}, {}, "lines lw 2"};
      const double lo = *std::min_element(P.begin(), P.end()) * 0.8, hi = *std::max_element(P.begin(), P.end()) * 1.25;
      for (int k = 0; k <= 40; ++k) {
        const double p = lo * std::pow(hi / lo, k / 40.0);
        law.x.push_back(std::log10(p / o.reference_pressure_Pa));
        law.y.push_back(fit::hardin_G(h, p));
      }
      pan.series = {pts, law};
      const std::string msg = plot::render_png(plot::Figure{"G_max - p'", {pan}}, std::filesystem::path(o.out) / "gmax_p.png");
      if (!msg.empty()) std::fprintf(stderr, "graincal gmax: plot: %s\n", msg.c_str());
    }
  }
  if (!o.out.empty()) formats::write_json_file(std::filesystem::path(o.out) / "gmax.json", out, 2);
  for (const auto& pt : points)
    if (!pt.ok) return 3;
  return 0;
}

}  // namespace

Action configure_gmax(CLI::App& app) {
  static GmaxOptions o;
  app.add_option("states", o.states, "prepared state files (HDF5)")->check(CLI::ExistingFile);
  app.add_option("--params", o.params, "DEM parameter file (graincal-dem-params): the sample is made as dem prepare --params makes it (E or its distribution, mu_prep then mu, damping, normal law)")->check(CLI::ExistingFile);
  app.add_option("--pressures", o.pressures_kPa, "p' stages in kPa, e.g. 25,50,100,200,300")->delimiter(',');
  app.add_option("--out", o.out, "output folder (gmax.json, plots, states)");
  app.add_option("--method", o.method, "probe | linear | both")->capture_default_str();
  app.add_flag("--stick", o.stick, "no sliding at any contact (mu -> infinity)");
  app.add_option("--particles", o.particles, "spheres in the sample prepared from --params")->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the sample")->capture_default_str();
  app.add_option("--threads", o.threads, "OpenMP threads of the probe, 0 (as stored / all) .. 1024")->capture_default_str()->check(CLI::Range(0, 1024));
  app.add_option("--probe-strain", o.probe_strain, "axial strain of each probe ramp")->capture_default_str();
  app.add_option("--probe-steps", o.probe_steps, "steps per probe ramp")->capture_default_str();
  app.add_option("--label", o.label, "label of this set in --table/--hardin-table rows");
  app.add_option("--table", o.table, "append one TSV row per state (header when new)");
  app.add_option("--hardin-table", o.hardin_table, "append the Hardin fit(s) of this set as TSV rows");
  return [] { return run_gmax(o); };
}

}  // namespace graincal::cli
