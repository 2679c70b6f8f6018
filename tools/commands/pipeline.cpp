// graincal pipeline CONFIG.toml --out DIR: the whole way through the house, resumable.
//   logs → import (DIR/store.h5) → fit → diagnose → ranges → parameter file (DIR/params.toml)
//   → DEM samples at the target pressures → G_max–p′ (linear response) → comparison with the
//   target → sample-scale loop (smooth Hertz residual → rough Hertz, calibrated with NLopt)
//   → uncertainty band → DIR/pipeline.json and DIR/index.html.
// Every stage records the hash of its inputs in the store (/stages/<stage>); a rerun skips
// a stage whose inputs have not changed, and a killed run resumes at the stage (for the DEM:
// the pressure) where it stopped. One progress line per stage with an ETA. A log that the fit
// or the diagnosis gives no result is named on that stage's line and in pipeline.json
// ("rejected"; "params.left_out" when neither gave one), and the run exits 1.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iostream>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "data_formats/hash/sha256.hpp"
#include "data_formats/log/log_reader.hpp"
#include "data_formats/params/dem_params.hpp"
#include "data_formats/state/grading_table.hpp"
#include "data_formats/pipeline_config/pipeline_config.hpp"
#include "data_formats/store/store.hpp"
#include "dem_core/contact/normal_law_settings.hpp"
#include "lib/calibration/gmax_calibration.hpp"
#include "lib/calibration/parameter_ranges.hpp"
#include "lib/diagnosis/diagnosis.hpp"
#include "lib/diagnosis/diagnosis_json.hpp"
#include "lib/fit/fit_json.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "lib/laws/hertz_plastic_offset.hpp"
#include "lib/pipeline/asperity_reversibility.hpp"
#include "lib/pipeline/contact_stiffness.hpp"
#include "lib/pipeline/gmax_target.hpp"
#include "lib/version.hpp"
#include "tools/commands/command.hpp"
#include "tools/commands/fit_document.hpp"
#include "tools/pipeline/dem_samples.hpp"
#include "tools/pipeline/pipeline_report.hpp"
#include "tools/pipeline/sample_gmax.hpp"
#include "tools/progress/progress.hpp"

namespace graincal::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kStageVersion = "graincal-pipeline-stage/1";

struct PipelineOptions {
  std::string config, out;
  bool full = false, force = false;
  int threads = -1;
};

std::string hash_of(const json& j) { return sha256_hex(std::string(kStageVersion) + j.dump()); }

// One progress line per stage: "[k/N] name: what  (t s; ETA m:ss)". Weights are the
// expected share of the wall time (DEM dominates), refined by the time taken so far.
class StageClock {
 public:
  explicit StageClock(std::map<std::string, double> weights) : weights_(std::move(weights)) {
    for (const auto& [k, w] : weights_) total_ += w;
    start_ = std::chrono::steady_clock::now();
  }
  void done(const std::string& stage, const std::string& note) {
    done_ += weights_.count(stage) ? weights_[stage] : 0.0;
    ++count_;
    const double t = seconds();
    const double eta = done_ > 0 ? t / done_ * std::max(0.0, total_ - done_) : 0.0;
    std::printf("[%zu/%zu] %-14s %s  (%.1f s elapsed; ETA %d:%02d)\n", count_, weights_.size(), stage.c_str(),
                note.c_str(), t, int(eta) / 60, int(eta) % 60);
    std::fflush(stdout);
  }
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::map<std::string, double> weights_;
  double total_ = 0, done_ = 0;
  std::size_t count_ = 0;
  std::chrono::steady_clock::time_point start_;
};

// Reads a stage's recorded hash and document (nullopt if absent or with other inputs).
std::optional<json> cached(const fs::path& store_path, const std::string& stage, const std::string& key,
                           const std::string& hash, const std::string& group, const std::string& name) {
  if (!fs::exists(store_path)) return std::nullopt;
  const store::Store s = store::Store::open(store_path);
  const auto h = s.get_stage_hash(stage, key);
  if (!h || *h != hash) return std::nullopt;
  return s.get_document(group, name);
}

void commit(const fs::path& store_path, const std::string& stage, const std::string& key, const std::string& hash,
            const std::string& group, const std::string& name, const json& doc) {
  store::StoreTransaction tx(store_path);
  tx.put_document(group, name, doc);
  tx.put_stage_hash(stage, key, hash);
  tx.commit();
}

// The fit document of `graincal fit` (tools/commands/fit_document.hpp), the fits kept for
// the plots.
json fit_document(const ApparatusLog& log, std::optional<fit::NormalFitResult>* normal_out,
                  std::optional<fit::TangentialFitResult>* tangential_out) {
  FitSettings settings;
  settings.tool = "graincal pipeline";
  LogFit f = fit_log(log, settings);
  if (normal_out) *normal_out = std::move(f.normal);
  if (tangential_out) *tangential_out = std::move(f.tangential);
  return f.doc;
}

double param_value(const json& doc, const std::string& section, const std::string& name) {
  const json* d = &doc;
  if (!section.empty()) {
    if (!doc.contains(section)) return NAN;
    d = &doc[section];
  }
  if (!d->contains("parameters") || !(*d)["parameters"].contains(name)) return NAN;
  const auto& v = (*d)["parameters"][name]["value"];
  return v.is_number() ? v.get<double>() : NAN;
}

// "; REJECTED: A (why); B (why)" for the logs `stage` gave no result, "" when none.
std::string rejected_note(const json& rejected, const std::string& stage) {
  std::string note;
  for (const auto& x : rejected)
    if (x["stage"] == stage)
      note += (note.empty() ? "; REJECTED: " : "; ") + x["log"].get<std::string>() + " (" +
              x["reason"].get<std::string>() + ")";
  return note;
}

// The run goes on without a rejected log (the others still calibrate), but like `fit` and
// `diagnose` it exits 1, naming them: a result that silently lacks a log is not a success.
int exit_code(const pipeline_tool::PipelineResults& R) {
  if (R.rejected.empty()) return 0;
  std::set<std::string> names;
  for (const auto& x : R.rejected) names.insert(x["log"].get<std::string>());
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  std::fprintf(stderr, "graincal pipeline: %zu of %zu logs rejected (%s): see \"rejected\" in pipeline.json\n",
               names.size(), R.logs.size(), list.c_str());
  return 1;
}

double mean_of(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

int run_pipeline(const PipelineOptions& o) {
  const formats::PipelineConfig cfg = formats::read_pipeline_config(o.config);
  const fs::path dir(o.out);
  fs::create_directories(dir / "plots");
  const fs::path store_path = dir / "store.h5";
  const std::size_t particles = o.full ? cfg.dem.particles_full : cfg.dem.particles;
  const int threads = o.threads >= 0 ? o.threads : cfg.dem.threads;
  const std::size_t nlogs = cfg.log_files.size();
  const double dem_weight = 40.0 * double(particles) / 1000.0;
  StageClock clock({{"import", 1},
                    {"fit", 2.0 * nlogs},
                    {"diagnose", 6.0 * nlogs},
                    {"params", 1},
                    {"dem", dem_weight * cfg.dem.pressures_kPa.size()},
                    {"gmax", 1},
                    {"loop", 6},
                    {"dem_rough", dem_weight * cfg.dem.pressures_kPa.size()},
                    {"uncertainty", 4},
                    {"report", 4}});
  pipeline_tool::PipelineResults R;
  R.config_file = cfg.source.string();
  R.out_dir = dir;

  // --- import: every log into the store (deduplicated by the SHA-256 of its bytes)
  std::vector<ApparatusLog> logs;
  json import_key = json::array();
  for (const auto& f : cfg.log_files) {
    logs.push_back(read_apparatus_log(f));
    import_key.push_back({logs.back().source_sha256, logs.back().metadata});  // identity: bytes + metadata
  }
  {
    const std::string h = hash_of(import_key);
    bool skip = false;
    if (!o.force && fs::exists(store_path)) {
      const auto s = store::Store::open(store_path);
      skip = s.get_stage_hash("import", "logs") == h;
    }
    if (!skip) {
      store::StoreTransaction tx(store_path);
      for (const auto& log : logs) tx.put_log(log, version());
      tx.put_stage_hash("import", "logs", h);
      tx.commit();
    }
    R.stages["import"] = skip ? "skipped" : "ran";
    clock.done("import", std::to_string(logs.size()) + " logs" + (skip ? " (unchanged: skipped)" : ""));
  }

  // --- fit and diagnose, per log
  int ran_fit = 0, ran_diag = 0;
  int with_result[2] = {0, 0};  // logs the stage ran on this time and that got a result
  std::vector<calibration::RangeInput> range_inputs;
  for (std::size_t pass = 0; pass < 2; ++pass) {
    for (const auto& log : logs) {
      const std::string stem = fs::path(log.source_path).stem().string();
      const std::string stage = pass == 0 ? "fit" : "diagnose";
      const std::string h = hash_of({stage, log.source_sha256, log.metadata, version()});
      const std::string group = std::string(pass == 0 ? "/pipeline/fits/" : "/pipeline/diagnoses/") + log.source_sha256;
      const std::string name = pass == 0 ? "fit" : "diagnosis";
      std::optional<json> doc = o.force ? std::nullopt : cached(store_path, stage, log.source_sha256, h, group, name);
      const bool ran_now = !doc;
      pipeline_tool::LogResult* lr = nullptr;
      for (auto& x : R.logs)
        if (x.sha256 == log.source_sha256) lr = &x;
      if (!lr) {
        R.logs.push_back({});
        lr = &R.logs.back();
        lr->name = stem;
        lr->sha256 = log.source_sha256;
        lr->test = to_string(log.test);
      }
      if (pass == 0) {
        if (!doc) {
          doc = fit_document(log, &lr->normal, &lr->tangential);
          commit(store_path, stage, log.source_sha256, h, group, name, *doc);
          ++ran_fit;
        } else if (!fs::exists(dir / "plots" / (stem + ".fit.png"))) {
          fit_document(log, &lr->normal, &lr->tangential);  // only to draw the plot again
        }
        lr->fit = *doc;
      } else {
        if (!doc) {
          const auto r = diagnosis::diagnose(log);
          doc = diagnosis::to_json(r);
          (*doc)["log"] = stem;
          (*doc)["specimen"] = log.specimen;
          (*doc)["provenance"] = {{"source", log.source_path}, {"sha256", log.source_sha256},
                                  {"tool", "graincal pipeline"}, {"tool_version", version()}};
          (*doc)["residual_rows"] = {{"time_s", r.time_s}, {"residual_before_N", r.residual_before_N},
                                     {"residual_after_N", r.residual_after_N}};
          commit(store_path, stage, log.source_sha256, h, group, name, *doc);
          ++ran_diag;
        }
        lr->diagnosis = *doc;
      }
      const std::string why = pipeline_tool::unusable_reason(*doc);
      if (!why.empty()) R.rejected.push_back({{"log", stem}, {"stage", stage}, {"reason", why}});
      with_result[pass] += why.empty() && ran_now;
      calibration::RangeInput in;
      in.file = stem + (pass == 0 ? ".fit.json" : ".diagnosis.json");
      in.sha256 = sha256_hex(doc->dump());
      in.document = *doc;
      in.document.erase("residual_rows");
      range_inputs.push_back(std::move(in));
    }
    if (pass == 0)
      clock.done("fit", std::to_string(with_result[0]) + " of " + std::to_string(logs.size()) + " logs fitted" +
                            (ran_fit ? "" : " (unchanged: skipped)") + rejected_note(R.rejected, "fit"));
    else
      clock.done("diagnose", std::to_string(with_result[1]) + " of " + std::to_string(logs.size()) +
                                 " logs diagnosed" + (ran_diag ? "" : " (unchanged: skipped)") +
                                 rejected_note(R.rejected, "diagnose"));
    R.stages[pass == 0 ? "fit" : "diagnose"] = (pass == 0 ? ran_fit : ran_diag) ? "ran" : "skipped";
  }

  // --- ranges → parameter file (cheap: always derived, written only when it changed)
  calibration::RangeSettings rs;
  rs.density_kg_m3 = cfg.dem.density_kg_m3;
  rs.seed = cfg.dem.seed;
  const calibration::ParameterRanges ranges = calibration::derive_parameter_ranges(range_inputs, rs);
  formats::DemParams params = ranges.params;
  params.provenance.command = "graincal pipeline " + o.config + " --out " + o.out;
  const std::string params_text = formats::format_dem_params(params);
  {
    const fs::path p = dir / "params.toml";
    std::string old;
    if (fs::exists(p)) {
      std::ifstream in(p);
      std::ostringstream ss;
      ss << in.rdbuf();
      old = ss.str();
    }
    if (old != params_text) formats::write_dem_params(p.string(), params);
    R.stages["params"] = old == params_text ? "skipped" : "ran";
  }
  R.params = params;
  R.ranges = ranges;
  std::string left_out;
  for (const auto& name : pipeline_tool::left_out_of_params(R)) left_out += (left_out.empty() ? "" : ", ") + name;
  clock.done("params", "E " + std::to_string(params.E.mean_Pa / 1e9).substr(0, 5) + " GPa, mu " +
                           std::to_string(params.mu).substr(0, 5) + " -> params.toml" +
                           (left_out.empty() ? "" : "; LEFT OUT (no usable fit or diagnosis): " + left_out));

  // --- DEM samples at the target pressures (one sample loaded in stages)
  pipeline_tool::SampleSettings ss;
  ss.recipe = dem::sample_recipe_from_params(params, particles, cfg.dem.seed, threads);
  // The engine runs at the mean E and at the test friction: the spread of E between grains
  // enters the linear response at the engine's forces (sample_gmax, particle_E_Pa below), and
  // the loop compares G_max of samples prepared at μ.
  ss.recipe.particle_E_Pa.clear();
  ss.recipe.mu_prep = ss.recipe.mu;
  if (params.mu_prep && *params.mu_prep != params.mu)
    ss.recipe.notes.push_back("friction.mu_prep is not used: the pipeline prepares its samples at the test friction mu");
  for (const auto& note : ss.recipe.notes) std::printf("      params.toml: %s\n", note.c_str());
  for (double p : cfg.dem.pressures_kPa) ss.pressures_Pa.push_back(p * 1e3);
  ss.inertial_number = cfg.dem.inertial_number;
  ss.max_steps = cfg.dem.max_steps;
  ss.attempts = cfg.dem.attempts;
  ss.gas_strain_per_step = cfg.dem.gas_strain_per_step;
  ss.psd = cfg.dem.psd;
  if (!ss.psd.empty()) ss.recipe.grading = formats::read_grading_table(ss.psd.string());

  // The DEM stages: "dem" prepares the smooth-law sample through the pressures; "dem_rough"
  // (the calibrated rough law) and "band" (draws of μ) re-equilibrate prepared samples under
  // changed contact settings. Each pressure is committed to the store with the hash of
  // everything it depends on, so a rerun skips it and a killed run resumes there.
  auto sample_hash = [&](const pipeline_tool::SampleSettings& set, const std::string& stage, std::size_t k) {
    std::vector<double> upto(set.pressures_Pa.begin(), set.pressures_Pa.begin() + long(k) + 1);
    const dem::SampleRecipe& r = set.recipe;
    return hash_of({stage, r.particles, upto, r.E_Pa, r.poisson, r.mu, r.density_kg_m3, r.seed,
                    set.inertial_number, set.max_steps, set.attempts, set.gas_strain_per_step, set.psd.string(),
                    dem::to_string(r.engine.normal_law.kind), dem::normal_law_values(r.engine.normal_law),
                    r.engine.restitution, r.engine.tangential_damping_ratio});
  };
  struct StartFrom {
    std::string stage;                                   // the samples re-equilibrated
    std::function<std::string(std::size_t)> key_hash;  // that stage's hash at pressure k
    dem::ContactChange change;
    std::string change_key;
  };
  auto run_samples = [&](const pipeline_tool::SampleSettings& set, const std::string& stage, int& ran,
                         const std::optional<StartFrom>& from) {
    auto key_hash = [&](std::size_t k) {
      return from ? hash_of({stage, from->key_hash(k), from->change_key, set.max_steps, set.attempts})
                  : sample_hash(set, stage, k);
    };
    auto cached_k = [&](std::size_t k) -> std::optional<pipeline_tool::SampleAtPressure> {
      if (o.force) return std::nullopt;
      auto d = cached(store_path, stage, "p" + std::to_string(k), key_hash(k),
                      "/pipeline/" + stage + "/p" + std::to_string(k), "network");
      if (!d) return std::nullopt;
      return pipeline_tool::network_from_json(*d);
    };
    auto done_k = [&](std::size_t k, const pipeline_tool::SampleAtPressure& s) {
      commit(store_path, stage, "p" + std::to_string(k), key_hash(k), "/pipeline/" + stage + "/p" + std::to_string(k),
             "network", pipeline_tool::network_to_json(s));
      ++ran;
      const bool ready = s.report.value("converged", false);
      const int attempts = s.report.value("attempts", 1);
      const std::string why = ready ? "" : ": " + s.report.value("failure", std::string());
      std::printf("      %s: sample at p' %.0f kPa: %s, e %.4f, Z %.3f, %zu contacts, %ld steps (%d attempt%s)%s\n",
                  stage.c_str(), s.p_target_Pa / 1e3, ready ? "READY" : "NOT READY", s.void_ratio,
                  s.report.value("Z", 0.0), s.network.contacts.size(), s.report.value("steps", 0L), attempts,
                  attempts > 1 ? "s" : "", why.c_str());
      std::fflush(stdout);
    };
    // a bar with an ETA within the stage, on a terminal only (tools/progress)
    tools::ProgressBar bar(stage, 1.0);
    auto progress = [&](double f, const std::string& note) { bar.update(f, note); };
    const fs::path state_dir = dir / stage;
    return from ? pipeline_tool::reequilibrate_samples(set, dir / from->stage, from->change, state_dir, cached_k,
                                                       done_k, progress)
                : pipeline_tool::prepare_samples(set, state_dir, cached_k, done_k, progress);
  };
  int dem_ran = 0;
  const auto t_dem = std::chrono::steady_clock::now();
  R.samples = run_samples(ss, "dem", dem_ran, std::nullopt);
  R.dem_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_dem).count();
  R.particles = particles;
  R.stages["dem"] = dem_ran ? "ran" : "skipped";
  std::size_t not_ready = 0;
  for (const auto& s : R.samples) not_ready += !s.report.value("converged", false);
  clock.done("dem", std::to_string(dem_ran) + " of " + std::to_string(R.samples.size()) + " pressures prepared, " +
                        std::to_string(particles) + " spheres" + (dem_ran ? "" : " (unchanged: skipped)") +
                        (not_ready ? ", " + std::to_string(not_ready) + " NOT READY (see pipeline.json)" : ""));

  // --- G_max–p′ of the smooth Hertz–Mindlin samples, compared with the target
  pipeline::GmaxTarget target;
  if (cfg.target.kind == "hardin") {
    target.kind = pipeline::GmaxTarget::Kind::hardin;
    target.A = cfg.target.A, target.B = cfg.target.B, target.n = cfg.target.n;
  } else {
    target.kind = pipeline::GmaxTarget::Kind::points;
    for (std::size_t k = 0; k < cfg.target.p_kPa.size(); ++k)
      target.points.push_back({cfg.target.p_kPa[k] * 1e3, cfg.target.G_MPa[k] * 1e6, std::nullopt});
  }
  target.name = cfg.target.name;
  target.validate();
  R.target = target;
  std::vector<double> p_meas, e_meas;
  for (const auto& s : R.samples) {
    p_meas.push_back(s.report.value("p_Pa", s.p_target_Pa));
    e_meas.push_back(s.void_ratio);
  }
  auto gmax_all = [&](const pipeline::StiffnessParameters& sp) {
    std::vector<double> G;
    for (const auto& s : R.samples) G.push_back(pipeline_tool::sample_shear_modulus(s.network, sp).G_Pa);
    return G;
  };
  int evaluations = 0;
  auto error_of = [&](const pipeline::StiffnessParameters& sp) {
    ++evaluations;
    return pipeline::compare_with_target(target, p_meas, e_meas, gmax_all(sp)).rms_log_error;
  };
  pipeline::StiffnessParameters smooth;
  smooth.E_Pa = params.E.mean_Pa;
  smooth.poisson = params.poisson;
  smooth.kt_ratio = params.tangential.kt_ratio;
  R.smooth = pipeline::compare_with_target(target, p_meas, e_meas, gmax_all(smooth));
  R.smooth_parameters = smooth;
  // consistency: the law re-evaluated at the engine's forces (engine E, Mindlin as the engine
  // has it: kt_ratio 1) against the engine's unmodified linear response of the same state
  for (const auto& s : R.samples) {
    pipeline::StiffnessParameters eng = smooth;
    eng.E_Pa = s.E_engine_Pa;
    eng.kt_ratio = 1.0;
    const double G_net = pipeline_tool::sample_shear_modulus(s.network, eng).G_Pa;
    json c = {{"p_Pa", s.p_target_Pa}, {"G_force_matched_Pa", G_net}};
    if (s.report.contains("G_dem_linear_response_Pa")) {
      c["G_dem_linear_response_Pa"] = s.report["G_dem_linear_response_Pa"];
      c["ratio"] = G_net / s.report["G_dem_linear_response_Pa"].get<double>();
    } else {
      c["note"] = s.report.value("G_dem_linear_response_note", std::string("not computed"));
    }
    R.cross_check.push_back(c);
  }
  clock.done("gmax", "smooth Hertz-Mindlin: n " + std::to_string(R.smooth.n_sim).substr(0, 5) + " (target " +
                         std::to_string(R.smooth.n_target).substr(0, 5) + "), RMS ln G error " +
                         std::to_string(R.smooth.rms_log_error).substr(0, 6));

  // --- sample-scale loop: the residual slope → the asperity softening the grain tests show
  std::vector<double> offsets, soft_forces, E_values, reversible;
  for (const auto& lr : R.logs) {
    if (lr.test != "normal") continue;
    const json& src = lr.diagnosis.value("usable", false) ? lr.diagnosis : lr.fit;
    const std::string sec = lr.diagnosis.value("usable", false) ? "parameters_after" : "";
    auto value = [&](const char* n) {
      if (sec.empty()) return param_value(src, "", n);
      if (!src.contains(sec) || !src[sec].contains(n)) return double(NAN);
      const auto& v = src[sec][n]["value"];
      return v.is_number() ? v.get<double>() : double(NAN);
    };
    const double d0 = value("plastic_offset_m"), fy = value("soft_start_force_N"), E = value("E_Pa");
    for (const auto& log : logs)
      if (log.source_sha256 == lr.sha256 && std::isfinite(d0) && std::isfinite(fy)) {
        const auto rv = pipeline::measure_asperity_reversibility(log, d0, fy);
        R.reversibility.push_back({{"log", lr.name}, {"usable", rv.usable}, {"note", rv.note},
                                   {"plastic_offset_m", d0}, {"soft_start_force_N", fy},
                                   {"reference_force_N", rv.reference_force_N}, {"max_force_N", rv.max_force_N},
                                   {"hysteresis_m", rv.hysteresis_m},
                                   {"hysteresis_if_plastic_m", rv.hysteresis_if_plastic_m},
                                   {"reversible_fraction", rv.usable ? json(rv.reversible_fraction) : json()}});
        if (rv.usable) reversible.push_back(rv.reversible_fraction);
      }
    if (std::isfinite(d0)) offsets.push_back(d0);
    if (std::isfinite(fy)) soft_forces.push_back(fy);
    if (std::isfinite(E)) E_values.push_back(E);
    for (const auto& key : {"effects_found", "base_includes"})
      if (lr.diagnosis.contains(key))
        for (const auto& e : lr.diagnosis[key])
          if (e.is_string() && e.get<std::string>() == "asperity_layer") R.asperity_found_by_diagnosis = true;
  }
  R.asperity_offset_m = mean_of(offsets);
  R.asperity_force_N = mean_of(soft_forces);
  R.reversible_fraction = mean_of(reversible);
  // Trace: the measured tangent stiffness over Hertz's 2E*a at the mean contact force of
  // each sample, from the fitted normal law (what the grain tests say the contacts do).
  for (const auto& s : R.samples) {
    std::vector<double> f;
    double rs_mean = 0;
    for (const auto& c : s.network.contacts)
      f.push_back(c.fn), rs_mean += effective_radius(s.network.radius[c.a], s.network.radius[c.b]);
    rs_mean /= std::max<std::size_t>(1, s.network.contacts.size());
    const double F = mean_of(f);
    const double Es = effective_modulus(params.E.mean_Pa, params.poisson);
    double ratio = NAN;
    if (std::isfinite(R.asperity_offset_m) && std::isfinite(R.asperity_force_N))
      ratio = laws::rough_hertz_stiffness_at_force(F, Es, rs_mean, R.asperity_offset_m, R.asperity_force_N) /
              laws::hertz_stiffness_at_force(F, Es, rs_mean);
    R.trace_mean_force_N.push_back(F);
    R.trace_kn_ratio.push_back(ratio);
  }
  const auto& Er = params.ranges.count("E_Pa") ? params.ranges.at("E_Pa") : formats::RangeSummary{};
  double E_lo = Er.n >= 2 ? Er.min : params.E.mean_Pa * 0.8, E_hi = Er.n >= 2 ? Er.max : params.E.mean_Pa * 1.2;
  if (!(E_hi > E_lo)) E_lo = params.E.mean_Pa * 0.9, E_hi = params.E.mean_Pa * 1.1;
  E_lo = std::min(E_lo, params.E.mean_Pa), E_hi = std::max(E_hi, params.E.mean_Pa);
  R.E_bounds = {E_lo, E_hi};
  R.E_bounds_source = Er.n >= 2 ? "min..max of E across the " + std::to_string(Er.n) + " normal tests"
                                : "+-20 % of the one fitted E (fewer than 2 normal tests)";
  // smooth, E only: can the level alone fix it? (the slope stays)
  {
    calibration::GmaxCalibrationSettings cs;
    cs.max_evaluations = cfg.max_evaluations;
    auto res = calibration::calibrate_to_gmax(
        {{"E_Pa", E_lo, E_hi, params.E.mean_Pa, 0, R.E_bounds_source}},
        [&](const std::vector<double>& x) {
          auto sp = smooth;
          sp.E_Pa = x[0];
          return error_of(sp);
        },
        cs);
    auto sp = smooth;
    sp.E_Pa = res.parameters[0].value;
    R.smooth_E_only = pipeline::compare_with_target(target, p_meas, e_meas, gmax_all(sp));
    R.smooth_E_only_calibration = res;
  }
  if (std::isfinite(R.asperity_offset_m) && R.asperity_offset_m > 0 && std::isfinite(R.asperity_force_N)) {
    calibration::GmaxCalibrationSettings cs;
    cs.max_evaluations = cfg.max_evaluations;
    const double r_hi = cfg.roughness_upper_factor * R.asperity_offset_m;
    // objective of x = (E, δ_r) with the grain tests' F_r
    auto rough_error = [&](const std::vector<double>& x) {
      auto sp = smooth;
      sp.E_Pa = x[0];
      sp.roughness_m = x[1];
      sp.roughness_force_N = R.asperity_force_N;
      return error_of(sp);
    };
    auto res = calibration::calibrate_to_gmax(
        {{"E_Pa", E_lo, E_hi, params.E.mean_Pa, 0, R.E_bounds_source},
         {"roughness_m", 0.0, r_hi, R.asperity_offset_m, 0,
          "0 .. " + std::to_string(cfg.roughness_upper_factor).substr(0, 4) +
              " x the mean asperity offset of the normal tests"}},
        rough_error, cs);
    pipeline::StiffnessParameters rough = smooth;
    rough.E_Pa = res.parameters[0].value;
    rough.roughness_m = res.parameters[1].value;
    rough.roughness_force_N = R.asperity_force_N;
    pipeline::StiffnessParameters rough_measured = smooth;
    rough_measured.roughness_m = R.asperity_offset_m;
    rough_measured.roughness_force_N = R.asperity_force_N;
    R.rough_measured = pipeline::compare_with_target(target, p_meas, e_meas, gmax_all(rough_measured));
    R.rough = pipeline::compare_with_target(target, p_meas, e_meas, gmax_all(rough));
    R.rough_parameters = rough;
    R.calibration = res;
    R.loop_available = true;
    // Is the target reachable with E inside the grain tests' range? The same calibration
    // with E free over 0.5..3 x the fitted mean says which E the target wants.
    {
      calibration::GmaxCalibrationSettings wide;
      wide.max_evaluations = cfg.max_evaluations;
      auto free_res = calibration::calibrate_to_gmax(
          {{"E_Pa", 0.5 * params.E.mean_Pa, 3.0 * params.E.mean_Pa, res.parameters[0].value, 0,
            "0.5 .. 3 x the fitted mean E (a check, not the grain tests' range)"},
           {"roughness_m", 0.0, r_hi, res.parameters[1].value, 0, "as in the calibration"}},
          rough_error, wide);
      R.E_free_calibration = free_res;
    }
    // The roughness the grain tests support for a SMALL-STRAIN law: the reversible part of
    // their asperity layer (lib/pipeline/asperity_reversibility.hpp), at the fitted E.
    if (std::isfinite(R.reversible_fraction)) {
      pipeline::StiffnessParameters rev = smooth;
      rev.roughness_m = std::max(0.0, R.reversible_fraction) * R.asperity_offset_m;
      rev.roughness_force_N = R.asperity_force_N;
      R.rough_reversible = pipeline::compare_with_target(target, p_meas, e_meas, gmax_all(rev));
      R.rough_reversible_parameters = rev;
    }
  } else {
    R.loop_unavailable_reason =
        "the normal tests give no asperity offset (plastic_offset_m, soft_start_force_N): no softening to add";
  }
  R.gmax_evaluations = evaluations;
  // The calibrated law as a parameter file that `graincal dem prepare --params` runs as is:
  // the grain tests' file with E moved to the calibrated value (its fitted relative spread
  // kept) and [normal] the calibrated rough law.
  if (R.loop_available) {
    formats::DemParams cp = params;
    const double scale = R.rough_parameters.E_Pa / params.E.mean_Pa;
    cp.E.mean_Pa *= scale, cp.E.std_Pa *= scale, cp.E.min_Pa *= scale;
    if (std::isfinite(cp.E.max_Pa)) cp.E.max_Pa *= scale;
    cp.normal.law = "rough_hertz";
    cp.normal.roughness_m = R.rough_parameters.roughness_m;
    cp.normal.roughness_force_N = R.rough_parameters.roughness_force_N;
    cp.provenance.notes.push_back("calibrated to the G_max target by graincal pipeline (NLopt, " +
                                  std::to_string(R.calibration.evaluations) + " evaluations): E and [normal] "
                                  "roughness_m; roughness_force_N is the grain tests' soft-start force");
    if (R.calibration.parameters.size() > 0 && R.calibration.parameters[0].at_upper_bound)
      cp.provenance.notes.push_back("E sits on the upper bound of the grain tests' range: not a finding");
    // A parameter that ends on its bound was stopped there, not found there: the file is
    // then not a calibration and says so in its name and its first note.
    std::string on_bound;
    for (const auto& q : R.calibration.parameters)
      if (q.at_lower_bound || q.at_upper_bound)
        on_bound += (on_bound.empty() ? "" : ", ") + q.name + " on its " + (q.at_lower_bound ? "lower" : "upper") +
                    " bound";
    const std::string name = on_bound.empty() ? "params_calibrated.toml" : "params_calibrated_at_bound.toml";
    if (!on_bound.empty())
      cp.provenance.notes.insert(cp.provenance.notes.begin(),
                                 "NOT CALIBRATED: " + on_bound + " (the target wants a value outside the range the "
                                 "grain tests allow); written for inspection, not as a calibrated law");
    std::error_code ignored;
    fs::remove(dir / (on_bound.empty() ? "params_calibrated_at_bound.toml" : "params_calibrated.toml"), ignored);
    formats::write_dem_params((dir / name).string(), cp);
    R.calibrated_params_file = name;
  }
  clock.done("loop", R.loop_available ? "rough Hertz: n " + std::to_string(R.rough->n_sim).substr(0, 5) +
                                            ", RMS ln G error " + std::to_string(R.rough->rms_log_error).substr(0, 6) +
                                            " after " + std::to_string(evaluations) + " G_max evaluations"
                                      : "unavailable: " + R.loop_unavailable_reason);

  // --- the loop closed in the dynamic DEM: the calibrated rough law is the ENGINE's normal
  // law (dem::EngineSettings::normal_law); a new sample is prepared with it through the same
  // pressures and its G_max–p′ measured (linear response of the engine's own rough-law
  // network), so "add the effect to the contact law, rerun" is what happens.
  if (R.loop_available && cfg.rough_dem) {
    pipeline_tool::SampleSettings rs = ss;
    rs.recipe.E_Pa = R.rough_parameters.E_Pa;
    rs.recipe.engine.normal_law = dem::normal_law_settings(
        "rough_hertz", {{"roughness_m", R.rough_parameters.roughness_m},
                        {"roughness_force_N", R.rough_parameters.roughness_force_N}});
    int rough_ran = 0;
    const auto t0 = std::chrono::steady_clock::now();
    std::optional<StartFrom> from;
    if (cfg.rough_dem_start == "prepared") {
      // the smooth samples, each re-equilibrated at its p′ with the rough law: the same
      // fabric, so the difference is the law's alone
      from = StartFrom{"dem", [&](std::size_t k) { return sample_hash(ss, "dem", k); },
                       dem::ContactChange{rs.recipe.engine.normal_law, rs.recipe.E_Pa, std::nullopt},
                       hash_of({"rough_hertz", rs.recipe.E_Pa, dem::normal_law_values(rs.recipe.engine.normal_law)})};
    }
    R.rough_dem_start = cfg.rough_dem_start;
    R.rough_samples = run_samples(rs, "dem_rough", rough_ran, from);
    R.rough_dem_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<double> p_r, e_r, G_r;
    for (const auto& smp : R.rough_samples) {
      p_r.push_back(smp.report.value("p_Pa", smp.p_target_Pa));
      e_r.push_back(smp.void_ratio);
      G_r.push_back(pipeline_tool::sample_shear_modulus(smp.network, R.rough_parameters).G_Pa);
    }
    R.rough_dynamic = pipeline::compare_with_target(target, p_r, e_r, G_r);
    R.stages["dem_rough"] = rough_ran ? "ran" : "skipped";
    std::size_t nr = 0;
    for (const auto& smp : R.rough_samples) nr += !smp.report.value("converged", false);
    clock.done("dem_rough", "rough-Hertz DEM: " + std::to_string(rough_ran) + " of " +
                                std::to_string(R.rough_samples.size()) + " pressures prepared" +
                                (rough_ran ? "" : " (unchanged: skipped)") +
                                (nr ? ", " + std::to_string(nr) + " NOT READY" : "") + "; n " +
                                std::to_string(R.rough_dynamic->n_sim).substr(0, 5) + ", RMS ln G error " +
                                std::to_string(R.rough_dynamic->rms_log_error).substr(0, 6));
  } else {
    clock.done("dem_rough", R.loop_available ? "off ([calibration] rough_dem = false)" : "no rough law to rerun with");
  }

  // --- uncertainty: E and μ drawn from their fitted distributions → a G_max band.
  // E per particle or per sample (config); μ per sample: every contact of draw d has μ_d, and
  // each smooth sample is re-equilibrated at its p′ with μ_d (as the seed re-equilibrates at a
  // new μ) before the calibrated law is evaluated force-matched on it, as the calibration did.
  // μ is drawn per sample, not per particle, because the tests measure μ per grain PAIR and
  // the engine gives a pair min(μ_i, μ_j), which would shift the contacts' μ below the fits'.
  if (cfg.uncertainty_draws >= 2) {
    const pipeline::StiffnessParameters base = R.loop_available ? R.rough_parameters : smooth;
    formats::ModulusDistribution dist = params.E;
    // keep the fitted relative spread about the calibrated E
    const double scale = base.E_Pa / params.E.mean_Pa;
    dist.mean_Pa *= scale, dist.std_Pa *= scale, dist.min_Pa *= scale;
    if (std::isfinite(dist.max_Pa)) dist.max_Pa *= scale;
    R.band_mode = cfg.uncertainty_mode;
    R.band_E_distribution = dist;
    const formats::RangeSummary mu_range = params.ranges.count("mu") ? params.ranges.at("mu") : formats::RangeSummary{};
    R.band_mu_std = calibration::between_test_std(mu_range);
    R.band_mu_mode = cfg.uncertainty_friction && R.band_mu_std > 0 ? "per_sample" : "off";
    if (!cfg.uncertainty_friction) R.band_mu_note = "off in the config ([uncertainty] friction = false)";
    else if (!(R.band_mu_std > 0))
      R.band_mu_note = mu_range.n < 2 ? "fewer than two tangential tests: mu is not drawn"
                                      : "the tangential tests' mu scatter is within their fits' own error: mu is not drawn";
    const std::size_t np = R.samples.size();
    std::vector<std::vector<double>> draws(np);
    int band_ran = 0;
    for (int d = 0; d < cfg.uncertainty_draws; ++d) {
      formats::ModulusDistribution dd = dist;
      dd.seed = dist.seed + std::uint64_t(d) + 1;
      std::vector<pipeline_tool::SampleAtPressure> drawn;
      const std::vector<pipeline_tool::SampleAtPressure>* samples = &R.samples;
      if (R.band_mu_mode == "per_sample") {
        const double mu_d = calibration::draw_friction(mu_range, params.mu, 2.0, dd.seed, 1)[0];
        R.band_mu.push_back(mu_d);
        drawn = run_samples(ss, "band_d" + std::to_string(d), band_ran,
                            StartFrom{"dem", [&](std::size_t k) { return sample_hash(ss, "dem", k); },
                                      dem::ContactChange{std::nullopt, std::nullopt, mu_d}, hash_of({"mu", mu_d})});
        samples = &drawn;
        for (const auto& smp : drawn) R.band_not_ready += !smp.report.value("converged", false);
      }
      for (std::size_t k = 0; k < np; ++k) {
        const std::size_t n = (*samples)[k].network.radius.size();
        std::vector<double> E = calibration::draw_moduli(dd, cfg.uncertainty_mode == "per_particle" ? n : 1);
        if (E.size() == 1) E.assign(n, E[0]);
        pipeline::StiffnessParameters sp = base;
        sp.particle_E_Pa = &E;
        draws[k].push_back(pipeline_tool::sample_shear_modulus((*samples)[k].network, sp).G_Pa);
      }
    }
    for (std::size_t k = 0; k < np; ++k) {
      auto v = draws[k];
      std::sort(v.begin(), v.end());
      R.band_low_Pa.push_back(v.front());
      R.band_high_Pa.push_back(v.back());
      const std::size_t m = v.size() / 2;  // an even count: the mean of the two middle draws
      R.band_median_Pa.push_back(v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]));
    }
    R.band_draws = cfg.uncertainty_draws;
    R.band_G_draws_Pa = draws;
    clock.done("uncertainty", std::to_string(cfg.uncertainty_draws) + " draws of E (" + cfg.uncertainty_mode + ")" +
                                  (R.band_mu_mode == "per_sample"
                                       ? " and mu (per sample, " + std::to_string(band_ran) + " re-equilibrations" +
                                             (R.band_not_ready ? ", " + std::to_string(R.band_not_ready) + " NOT READY" : "") +
                                             ")"
                                       : ", mu not drawn"));
  } else {
    clock.done("uncertainty", "no band (uncertainty.draws = 0)");
  }

  // --- pipeline.json and the report
  pipeline_tool::write_results(R);
  clock.done("report", (dir / "pipeline.json").string() + ", " + (dir / "index.html").string());
  return exit_code(R);
}

}  // namespace

Action configure_pipeline(CLI::App& sub) {
  auto o = std::make_shared<PipelineOptions>();
  sub.add_option("config", o->config, "pipeline CONFIG.toml (see data_formats/pipeline_config/pipeline_config.hpp)")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--out", o->out, "output folder: store.h5, params.toml, pipeline.json, index.html")->required();
  sub.add_flag("--full", o->full, "use dem.particles_full spheres (default 13000) instead of dem.particles");
  sub.add_flag("--force", o->force, "rerun every stage even when its inputs have not changed");
  sub.add_option("--threads", o->threads, "OpenMP threads of the DEM, 0 (all) .. 1024 (default: the config's dem.threads)")->check(CLI::Range(0, 1024));
  return [o]() -> int {
    try {
      return run_pipeline(*o);
    } catch (const std::exception& e) {
      std::cerr << "graincal pipeline: " << e.what() << "\n";
      return 1;
    }
  };
}

}  // namespace graincal::cli
