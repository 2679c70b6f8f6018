// graincal dem — the embedded DEM core from the command line:
//   dem prepare        a sample: grading → loose gas → stress-controlled compression to p′
//   dem bench          N steps on a state, one JSON line of throughput
//   dem export-lammps  the same state and contact law as a LAMMPS data file + input deck
// Long runs draw a progress bar on a terminal and, on SIGINT/SIGTERM, write their state
// (a checkpoint that restarts bit-identically) before exiting with 130/143. `dem prepare`
// run again as it was (same options, same --out) resumes from that checkpoint and ends
// with the bits of a run that was never stopped.
#include <omp.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>

#include "data_formats/lammps/lammps_writer.hpp"
#include "data_formats/params/dem_params.hpp"
#include "data_formats/state/dem_state.hpp"
#include "data_formats/state/grading_table.hpp"
#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "dem_core/prepare/contact_change.hpp"
#include "dem_core/prepare/sample_recipe.hpp"
#include "dem_core/prepare/system_state.hpp"
#include "tools/commands/command.hpp"
#include "tools/progress/progress.hpp"

namespace graincal::cli {
namespace {

struct PrepareOptions {
  std::size_t particles = 13000;
  std::vector<double> pressures_Pa;
  std::string params, psd, out;
  std::string from;      // continue this state instead of generating a gas
  bool mu_given = false; // --mu given on the command line (with --from: the new friction)
  bool restart = false;  // --restart: start over even where --out is a checkpoint of this command
  double E_Pa = 50e9, poisson = 0.12, density = 2650.0, mu = 0.23, mu_prep = -1;
  double restitution = 0.5, local_damping = 0.0, tangential_damping_ratio = 1.0;
  std::uint64_t seed = 1;
  int threads = 0;
  double inertial_number = 8e-4, initial_solid_fraction = 0.3;
  long max_steps = 3'000'000;
};

// The resume record of a stopped `dem prepare`, beside its checkpoint (DemState::text).
constexpr const char* kResumeKey = "prepare_resume_json";

struct BenchOptions {
  std::string state, checkpoint;
  long steps = 1000;
  int threads = 0;
};

struct ExportOptions {
  std::string state, out;
  long steps = 100;
  long dump_every = 0;
  bool zero_velocities = false;
};

nlohmann::json report_json(const dem::CompressionReport& r, double target, double mu_prep, double mu) {
  return {{"target_pressure_Pa", target}, {"converged", r.converged}, {"failure", r.failure},
          {"p_Pa", r.p_Pa}, {"q_Pa", r.q_Pa},
          {"sigma_Pa", {r.sigma_Pa[0], r.sigma_Pa[1], r.sigma_Pa[2]}},
          {"max_stress_error", r.max_stress_error}, {"void_ratio", r.void_ratio},
          {"solid_fraction", r.solid_fraction}, {"Z", r.Z}, {"Z_mechanical", r.Z_mechanical},
          {"rattler_fraction", r.rattler_fraction}, {"Z_mechanical_change", r.Z_mechanical_change},
          {"unbalanced_force_ratio", r.unbalanced_force_ratio},
          {"sliding_fraction", r.sliding_fraction}, {"near_limit_fraction", r.near_limit_fraction},
          {"max_inertial_number", r.max_inertial_number},
          {"creep_relative_change", r.creep_relative_change},
          {"creep_rate_Pa_per_ms", r.creep_rate_Pa_per_ms}, {"creep_interval_s", r.creep_interval_s},
          {"creep_ok", r.creep_ok}, {"creep_tests", r.creep_tests}, {"steps", r.steps}, {"neighbour_rebuilds", r.neighbour_rebuilds}, {"seconds_wall", r.seconds_wall},
          {"simulated_s", r.simulated_s}, {"mu_prep", mu_prep}, {"mu", mu}};
}

void print_report(const dem::CompressionReport& r, const dem::CompressionSettings& s) {
  std::printf("p'_target %.6g Pa: %s%s\n", s.target_pressure_Pa, r.converged ? "READY" : "NOT READY: ",
              r.converged ? "" : r.failure.c_str());
  std::printf("  p' %.6g Pa  q %.4g Pa  q/p' %.3g%%  principal %.6g %.6g %.6g Pa  (max error %.3g%%, criterion < %.3g%%)\n",
              r.p_Pa, r.q_Pa, 100 * r.q_over_p, r.principal_stress_Pa[0], r.principal_stress_Pa[1],
              r.principal_stress_Pa[2], 100 * r.max_stress_error, 100 * s.stress_tolerance);
  std::printf("  sigma_kk %.6g %.6g %.6g Pa  sigma_xy xz yz %.4g %.4g %.4g Pa\n", r.sigma_Pa[0], r.sigma_Pa[1],
              r.sigma_Pa[2], r.shear_stress_Pa[0], r.shear_stress_Pa[1], r.shear_stress_Pa[2]);
  std::printf("  void ratio %.4f  solid fraction %.4f\n", r.void_ratio, r.solid_fraction);
  std::printf("  Z %.3f  Z_mech (no rattlers) %.3f  rattlers %.1f%%  dZ_mech over hold %.3g (criterion < %.3g)\n",
              r.Z, r.Z_mechanical, 100 * r.rattler_fraction, r.Z_mechanical_change, s.z_tolerance);
  std::printf("  unbalanced force ratio %.3g (criterion < %.3g)\n", r.unbalanced_force_ratio,
              s.unbalanced_tolerance);
  std::printf("  contacts at the Coulomb limit: %.2f%% (engine, last step); within 1%% of it: %.2f%%\n",
              100 * r.sliding_fraction, 100 * r.near_limit_fraction);
  std::printf("  creep test (servo off, fixed cell, no local damping, %.3g ms): dp'/p' %.3g%% = %.4g Pa/ms (%s, criterion < %.3g%%)%s\n",
              1e3 * r.creep_interval_s, 100 * r.creep_relative_change, r.creep_rate_Pa_per_ms,
              r.creep_ok ? "pass" : "FAIL", 100 * s.creep_tolerance,
              r.creep_tests > 1 ? (" — test " + std::to_string(r.creep_tests) + ": sigma left the band in the one before").c_str() : "");
  std::printf("  max inertial number (quasi-static stages) %.3g (criterion < 1e-3)\n", r.max_inertial_number);
  std::printf("  %ld steps (%ld neighbour rebuilds), %.4g s simulated, %.1f s wall\n", r.steps, r.neighbour_rebuilds,
              r.simulated_s, r.seconds_wall);
}


// --from: an existing state taken (again) to the --pressure stages, optionally at a new test
// friction --mu (the seed's study: a fabric prepared at μ 0.23, re-equilibrated at each μ
// before measuring). Tangential springs beyond the new Coulomb cone slide on the first step.
int run_continue(const PrepareOptions& opt) {
  formats::DemState st = formats::read_dem_state(opt.from);
  if (st.text.erase(kResumeKey))
    std::fprintf(stderr, "graincal dem prepare: %s is the checkpoint of a stopped dem prepare; --from starts its "
                 "compression over (another sample than the stopped run would give); to finish that run, run its "
                 "command again\n", opt.from.c_str());
  const auto run_or = [&](const char* k, double d) {
    const auto it = st.run.find(k);
    return it == st.run.end() ? d : it->second;
  };
  const double mu_old = st.mu.empty() ? run_or("mu", -1) : st.mu.front();
  const double mu = opt.mu_given ? opt.mu : mu_old;
  if (opt.mu_given) dem::apply_contact_change(st, {std::nullopt, std::nullopt, mu});
  dem::System sys = dem::system_from_state(st, opt.threads);
  std::printf("graincal dem prepare --from %s: %zu spheres, mu %.4g -> %.4g, dt %.4g s\n", opt.from.c_str(),
              st.particles(), mu_old, mu, sys.time_step());
  tools::StopSignal stop;
  nlohmann::json stages = nlohmann::json::array();
  if (const auto it = st.text.find("statistics_json"); it != st.text.end() && !it->second.empty())
    stages = nlohmann::json::parse(it->second, nullptr, false);
  if (!stages.is_array()) stages = nlohmann::json::array();
  const double mu_prep = run_or("mu_prep", mu_old);
  int exit_code = 0;
  for (double target : opt.pressures_Pa) {
    dem::CompressionSettings cs;
    cs.target_pressure_Pa = target;
    cs.inertial_number = opt.inertial_number;
    cs.max_steps = opt.max_steps;
    tools::ProgressBar bar("re-equilibrate " + std::to_string(long(target)) + " Pa", 1.0);
    cs.stop_requested = [] { return tools::StopSignal::stop_requested(); };
    cs.progress = [&](double f, const std::string& stage) { bar.update(f, stage); };
    const dem::CompressionReport r = dem::compress_isotropic(sys, cs);
    if (r.stopped) {
      formats::write_dem_state(opt.out, dem::checkpoint_state(sys, st.step, st.time_s));
      std::fprintf(stderr, "graincal dem prepare: stopped by signal, state written to %s\n", opt.out.c_str());
      return tools::StopSignal::exit_code();
    }
    nlohmann::json j = report_json(r, target, mu_prep, mu);
    j["continued_from"] = opt.from;
    stages.push_back(j);
    print_report(r, cs);
    if (!r.converged) exit_code = 3;
  }
  formats::DemState out = dem::checkpoint_state(sys, st.step, st.time_s);
  out.seed = st.seed;
  out.text = st.text;
  out.run["mu_prep"] = mu_prep;
  if (const auto it = st.run.find("local_damping"); it != st.run.end()) out.run["local_damping"] = it->second;
  out.text["statistics_json"] = stages.dump();
  formats::write_dem_state(opt.out, out);
  std::printf("state written to %s\n", opt.out.c_str());
  return exit_code;
}

// The recipe of the sample: the parameter file's (dem_core/prepare/sample_recipe.hpp, the
// one every command uses) or, without --params, the command-line material options.
dem::SampleRecipe prepare_recipe(const PrepareOptions& opt) {
  dem::SampleRecipe r;
  if (!opt.params.empty()) {
    r = dem::sample_recipe_from_params(formats::read_dem_params(opt.params), opt.particles, opt.seed, opt.threads);
    for (const auto& note : r.notes) std::fprintf(stderr, "graincal dem prepare: %s: %s\n", opt.params.c_str(), note.c_str());
    if (r.engine.normal_law.kind != dem::NormalLawSettings::Kind::hertz) {
      std::string values;
      for (const auto& [name, value] : dem::normal_law_values(r.engine.normal_law))
        values += ", " + name + " " + std::to_string(value);
      std::printf("graincal dem prepare: normal law %s%s (from %s)\n", dem::to_string(r.engine.normal_law.kind),
                  values.c_str(), opt.params.c_str());
    }
  } else {
    r.particles = opt.particles;
    r.seed = opt.seed;
    r.E_Pa = opt.E_Pa;
    r.poisson = opt.poisson;
    r.density_kg_m3 = opt.density;
    r.mu = opt.mu;
    r.mu_prep = opt.mu_prep < 0 ? opt.mu : opt.mu_prep;
    r.engine.threads = opt.threads;
    r.engine.restitution = opt.restitution;
    r.engine.tangential_damping_ratio = opt.tangential_damping_ratio;
    r.local_damping = opt.local_damping;
  }
  r.initial_solid_fraction = opt.initial_solid_fraction;
  if (!opt.psd.empty()) r.grading = formats::read_grading_table(opt.psd);
  return r;
}

// ---- resume: a stopped `dem prepare` continued by the same command ----

// 64-bit FNV-1a: a fingerprint, not a security hash.
std::uint64_t fnv1a(const std::string& text, std::uint64_t h = 14695981039346656037ull) {
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  return h;
}
std::string hex(std::uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}
std::string exact(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string file_content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return "content " + hex(fnv1a(text.str()));
}

// Every option that changes the sample's bits, as option → value text. A file enters by its
// content (an edited parameter file makes another sample), --threads by the count the
// engine uses (the order of its sums depends on it). --out and --restart do not enter.
nlohmann::json result_options(const PrepareOptions& o) {
  nlohmann::json j = nlohmann::json::object();
  j["--particles"] = std::to_string(o.particles);
  std::string pressures;
  for (double p : o.pressures_Pa) pressures += (pressures.empty() ? "" : " ") + exact(p);
  j["--pressure"] = pressures;
  if (!o.params.empty()) {
    j["--params"] = file_content_hash(o.params);
  } else {
    j["--E"] = exact(o.E_Pa);
    j["--poisson"] = exact(o.poisson);
    j["--density"] = exact(o.density);
    j["--mu"] = exact(o.mu);
    j["--mu-prep"] = exact(o.mu_prep < 0 ? o.mu : o.mu_prep);
  }
  j["--psd"] = o.psd.empty() ? "default" : file_content_hash(o.psd);
  j["--seed"] = std::to_string(o.seed);
  j["--threads"] = std::to_string(o.threads > 0 ? o.threads : omp_get_max_threads());
  j["--inertial-number"] = exact(o.inertial_number);
  j["--max-steps"] = std::to_string(o.max_steps);
  j["initial solid fraction"] = exact(o.initial_solid_fraction);
  return j;
}
std::string fingerprint(const nlohmann::json& options) { return hex(fnv1a(options.dump())); }

// Where a stopped `dem prepare` stands, beside its checkpoint (DemState::text).
struct ResumeRecord {
  nlohmann::json options;
  std::size_t stage = 0;           // index into --pressure
  bool friction_switched = false;  // false: the pass at mu_prep, true: the pass at mu
  nlohmann::json reports = nlohmann::json::array();  // the stages finished so far
  int exit_code = 0;               // 3 when a finished stage was not ready
  std::uint64_t step = 0;          // the checkpoint's step counter when it was written
  dem::CompressionProgress progress;
};

nlohmann::json to_json(const ResumeRecord& r) {
  nlohmann::json progress = nlohmann::json::object();
  for (const auto& [k, v] : dem::progress_values(r.progress)) progress[k] = v;
  return {{"format", "graincal-dem-prepare-resume"}, {"version", 1}, {"fingerprint", fingerprint(r.options)},
          {"options", r.options}, {"stage", r.stage}, {"pass", r.friction_switched ? "mu" : "mu_prep"},
          {"reports", r.reports}, {"exit_code", r.exit_code}, {"step", r.step}, {"compression", progress}};
}

// The record in `state`, or nothing (a finished state, another command's file).
std::optional<ResumeRecord> read_resume_record(const formats::DemState& state, const std::string& path) {
  const auto it = state.text.find(kResumeKey);
  if (it == state.text.end()) return std::nullopt;
  const nlohmann::json j = nlohmann::json::parse(it->second, nullptr, false);
  if (j.is_discarded() || j.value("format", "") != "graincal-dem-prepare-resume")
    throw std::runtime_error(path + ": /text/" + kResumeKey + " is not a dem prepare resume record; "
                             "pass --restart to start over and overwrite it");
  ResumeRecord r;
  try {
    r.options = j.at("options");
    r.stage = j.at("stage").get<std::size_t>();
    r.friction_switched = j.at("pass").get<std::string>() == "mu";
    r.reports = j.at("reports");
    r.exit_code = j.at("exit_code").get<int>();
    r.step = j.at("step").get<std::uint64_t>();
    std::map<std::string, double> values;
    for (const auto& [k, v] : j.at("compression").items()) values[k] = v.is_null() ? std::nan("") : v.get<double>();
    r.progress = dem::progress_from_values(values);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": the resume record is damaged (" + std::string(e.what()) +
                             "); pass --restart to start over and overwrite it");
  }
  if (r.step != state.step)
    throw std::runtime_error(path + ": the state is at step " + std::to_string(state.step) + ", its resume record at step " +
                             std::to_string(r.step) + " (the file was changed after the stop); pass --restart to start over");
  return r;
}

// "--seed 3 there, 4 here; ..." for the options in which two commands differ.
std::string differences(const nlohmann::json& there, const nlohmann::json& here) {
  std::string out;
  for (const auto& [k, v] : here.items()) {
    const std::string a = there.contains(k) ? there[k].get<std::string>() : "not given";
    if (a != v.get<std::string>()) out += (out.empty() ? "" : "; ") + k + " " + a + " there, " + v.get<std::string>() + " here";
  }
  for (const auto& [k, v] : there.items())
    if (!here.contains(k)) out += (out.empty() ? "" : "; ") + k + " " + v.get<std::string>() + " there, not given here";
  return out;
}

// Test hook, not a user option: GRAINCAL_STOP_AFTER_STEPS=N raises SIGINT in this process
// once it has run N steps, so that a test interrupts a run at a step of its choosing,
// through the same handler and checkpoint as a user's Ctrl-C.
long stop_after_steps_hook() {
  const char* v = std::getenv("GRAINCAL_STOP_AFTER_STEPS");
  if (!v || !*v) return -1;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  return end && *end == '\0' && n >= 0 ? n : -1;
}

// --out the checkpoint of this command: the state to resume from (and `record` its record);
// of another command: refuses to overwrite it, saying what differs and what to do.
std::optional<formats::DemState> checkpoint_to_resume(const PrepareOptions& o, ResumeRecord& record) {
  if (o.restart || !std::filesystem::exists(o.out)) return std::nullopt;
  formats::DemState st;
  try {
    st = formats::read_dem_state(o.out);
  } catch (const std::exception&) {  // not a state file: nothing to resume, overwritten as before
    std::fprintf(stderr, "graincal dem prepare: %s is not a readable state file; it will be overwritten\n", o.out.c_str());
    return std::nullopt;
  }
  const auto found = read_resume_record(st, o.out);
  if (!found) return std::nullopt;  // a finished state: started over, as before
  if (fingerprint(found->options) != fingerprint(record.options))
    throw std::runtime_error(o.out + " is the checkpoint of a stopped dem prepare with other options (" +
                             differences(found->options, record.options) +
                             "). Run that command again to resume it, pass --restart to start over and overwrite "
                             "it, or write to another --out");
  if (found->stage >= o.pressures_Pa.size())
    throw std::runtime_error(o.out + ": the resume record's stage is past the --pressure list; pass --restart");
  record = *found;
  return st;
}

int run_prepare(const PrepareOptions& o) {
  if (!o.from.empty()) return run_continue(o);
  const dem::SampleRecipe recipe = prepare_recipe(o);
  PrepareOptions opt = o;
  opt.mu = recipe.mu;
  opt.mu_prep = recipe.mu_prep;
  opt.local_damping = recipe.local_damping;
  const formats::GradingTable grading = recipe.grading.size_m.empty() ? dem::default_grading() : recipe.grading;

  ResumeRecord record;
  record.options = result_options(o);
  std::optional<formats::DemState> checkpoint = checkpoint_to_resume(o, record);
  std::uint64_t base_step = 0;
  double base_time = 0;
  dem::System sys = checkpoint ? dem::system_from_state(*checkpoint, opt.threads) : dem::prepare_sample(recipe);
  std::printf("graincal dem prepare: %zu spheres, grading %s, E %.4g Pa%s, nu %.3g, rho %.5g kg/m3, "
              "mu_prep %.3g, mu %.3g, e %.3g, dt %.4g s, seed %llu\n",
              recipe.particles, grading.source.c_str(), recipe.E_Pa,
              sys.materials().size() > 1 ? " (mean; drawn per particle)" : "", recipe.poisson, recipe.density_kg_m3,
              recipe.mu_prep, recipe.mu, recipe.engine.restitution, sys.time_step(),
              static_cast<unsigned long long>(recipe.seed));
  if (checkpoint) {
    base_step = checkpoint->step;
    base_time = checkpoint->time_s;
    std::printf("resuming from %s: stage %zu of %zu (p' %.6g Pa, %s, %s), step %llu\n", o.out.c_str(),
                record.stage + 1, o.pressures_Pa.size(), o.pressures_Pa[record.stage],
                record.friction_switched ? "mu" : "mu_prep", dem::to_string(record.progress.stage),
                static_cast<unsigned long long>(base_step));
  }

  tools::StopSignal stop;
  nlohmann::json& stages = record.reports;
  bool friction_switched = checkpoint ? record.friction_switched : opt.mu == opt.mu_prep;
  // resume: nullptr for a finished state (no record: nothing to resume)
  auto write_state = [&](dem::System& s, const std::string& path, const ResumeRecord* resume) {
    formats::DemState st = dem::checkpoint_state(s, base_step, base_time);
    // The clock as step × dt (one dt in a prepare): a run stopped and resumed tells the
    // same time as one that was not (a restored System counts its time from zero).
    st.time_s = double(st.step) * s.time_step();
    st.run["local_damping"] = opt.local_damping;  // the parameter file's α for later stages
    st.seed = opt.seed;
    st.run["mu_prep"] = opt.mu_prep;
    st.text["statistics_json"] = stages.dump();
    st.text["grading"] = grading.source;
    if (resume) {
      ResumeRecord r = *resume;
      r.step = st.step;
      st.text[kResumeKey] = to_json(r).dump();
    }
    formats::write_dem_state(path, st);
  };
  const long stop_after = stop_after_steps_hook();
  const std::uint64_t first_step = base_step;
  int& exit_code = record.exit_code;
  for (std::size_t k = record.stage; k < opt.pressures_Pa.size(); ++k) {
    dem::CompressionSettings cs;
    cs.target_pressure_Pa = opt.pressures_Pa[k];
    cs.inertial_number = opt.inertial_number;
    cs.max_steps = opt.max_steps;
    tools::ProgressBar bar("prepare " + std::to_string(long(cs.target_pressure_Pa)) + " Pa", 1.0);
    cs.stop_requested = [&] {
      if (stop_after >= 0 && base_step + std::uint64_t(sys.steps_done()) - first_step >= std::uint64_t(stop_after) &&
          !tools::StopSignal::stop_requested())
        std::raise(SIGINT);
      return tools::StopSignal::stop_requested();
    };
    cs.progress = [&](double f, const std::string& stage) { bar.update(f, stage); };
    for (int pass = 0; pass < 2; ++pass) {
      // the first compression after a resume goes on from the record, the others from the start
      const dem::CompressionProgress from = checkpoint ? record.progress : dem::CompressionProgress{};
      checkpoint.reset();
      dem::CompressionReport r = dem::compress_isotropic(sys, cs, from);
      if (r.stopped) {
        record.stage = k;
        record.friction_switched = friction_switched;
        record.progress = r.progress;
        write_state(sys, opt.out, &record);
        std::fprintf(stderr, "graincal dem prepare: stopped by signal at step %llu (stage %zu of %zu, %s), "
                     "checkpoint written to %s; run the same command again to resume\n",
                     static_cast<unsigned long long>(base_step + std::uint64_t(sys.steps_done())), k + 1,
                     opt.pressures_Pa.size(), dem::to_string(r.progress.stage), opt.out.c_str());
        return tools::StopSignal::exit_code();
      }
      if (!friction_switched) {
        // Preparation friction done: continue with the test friction μ at the same p′.
        dem::switch_friction(sys, opt.mu, opt.threads, base_step, base_time);
        friction_switched = true;
        stages.push_back(report_json(r, cs.target_pressure_Pa, opt.mu_prep, opt.mu_prep));
        std::printf("[stage with mu_prep]\n");
        print_report(r, cs);
        continue;
      }
      stages.push_back(report_json(r, cs.target_pressure_Pa, opt.mu_prep, opt.mu));
      print_report(r, cs);
      if (!r.converged) exit_code = 3;
      break;
    }
    if (opt.pressures_Pa.size() > 1 && k + 1 < opt.pressures_Pa.size()) {
      std::filesystem::path p(opt.out);
      const std::string stem = p.stem().string() + "_p" + std::to_string(long(opt.pressures_Pa[k]));
      write_state(sys, (p.parent_path() / (stem + p.extension().string())).string(), nullptr);
    }
  }
  write_state(sys, opt.out, nullptr);
  std::printf("state written to %s\n", opt.out.c_str());
  return exit_code;
}

int run_bench(const BenchOptions& o) {
  formats::DemState st = formats::read_dem_state(o.state);
  st.text.erase(kResumeKey);  // the checkpoint it writes has moved on: no prepare resumes from it
  dem::System sys = dem::system_from_state(st, o.threads);
  tools::StopSignal stop;
  tools::ProgressBar bar("bench", double(o.steps));
  const double p0 = sys.measures().mean_stress_Pa;
  const auto t0 = std::chrono::steady_clock::now();
  long done = 0;
  while (done < o.steps) {
    const long n = std::min<long>(100, o.steps - done);
    sys.run(n);
    done += n;
    bar.update(double(done));
    if (tools::StopSignal::stop_requested()) {
      if (!o.checkpoint.empty()) {
        formats::DemState out = dem::checkpoint_state(sys, st.step, st.time_s);
        out.seed = st.seed;
        out.text = st.text;
        formats::write_dem_state(o.checkpoint, out);
        std::fprintf(stderr, "graincal dem bench: stopped at step %ld, checkpoint %s\n", done, o.checkpoint.c_str());
      }
      return tools::StopSignal::exit_code();
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const nlohmann::json j = {{"command", "dem bench"}, {"state", o.state},
                            {"particles", sys.particles().size()}, {"steps", o.steps},
                            {"threads", sys.settings().threads}, {"seconds", seconds},
                            {"particle_steps_per_s", double(sys.particles().size()) * double(o.steps) / seconds},
                            {"dt_s", sys.time_step()}, {"contacts", sys.measures().contacts},
                            {"p_start_Pa", p0}, {"p_end_Pa", sys.measures().mean_stress_Pa}};
  std::cout << j.dump() << std::endl;
  if (!o.checkpoint.empty()) {
    formats::DemState out = dem::checkpoint_state(sys, st.step, st.time_s);
    out.seed = st.seed;
    out.text = st.text;
    formats::write_dem_state(o.checkpoint, out);
  }
  return 0;
}

int run_export(const ExportOptions& o) {
  const formats::DemState st = formats::read_dem_state(o.state);
  std::filesystem::create_directories(o.out);
  const std::filesystem::path dir(o.out);
  formats::write_lammps_data((dir / "state.data").string(), st, o.zero_velocities);
  formats::LammpsDeck deck;
  deck.data_file = "state.data";
  const auto get = [&](const char* k) {
    auto it = st.run.find(k);
    if (it == st.run.end()) throw std::runtime_error(o.state + ": run parameter '" + k + "' missing");
    return it->second;
  };
  if (!st.E_Pa.empty()) throw std::runtime_error(o.state + ": several materials cannot be exported (one LAMMPS type)");
  deck.E_Pa = get("E_Pa");
  deck.poisson = get("poisson");
  deck.mu = get("mu");
  deck.restitution = get("restitution");
  deck.dt_s = st.dt_s;
  deck.steps = static_cast<std::uint64_t>(o.steps);
  double skin = get("skin_m");
  if (!(skin > 0)) {  // the engine's default, 0.1 × smallest diameter
    double rmin = st.radius_m.at(0);
    for (double r : st.radius_m) rmin = std::min(rmin, r);
    skin = 0.2 * rmin;
  }
  deck.skin_m = skin;
  deck.thermo_every = std::max<long>(1, o.steps / 10);
  deck.dump_every = static_cast<std::uint64_t>(o.dump_every);
  formats::write_lammps_input((dir / "in.graincal").string(), deck);
  // Our step-0 pressure for the side-by-side check.
  dem::System sys = dem::system_from_state(st, 1);
  std::printf("wrote %s/state.data and %s/in.graincal (%zu spheres, %ld steps, dt %.6g s)\n",
              o.out.c_str(), o.out.c_str(), st.particles(), o.steps, st.dt_s);
  std::printf("graincal step-0 contact pressure %.10g Pa (compare LAMMPS v_ppair)\n",
              sys.measures().mean_stress_Pa);
  return 0;
}

}  // namespace

Action configure_dem(CLI::App& app) {
  app.require_subcommand(1);
  static PrepareOptions prep;
  static BenchOptions bench;
  static ExportOptions exp;
  CLI::App* p = app.add_subcommand("prepare", "Generate a sample and compress it to p' (stress-controlled)");
  p->add_option("--particles", prep.particles, "number of spheres")->capture_default_str();
  p->add_option("--pressure", prep.pressures_Pa, "target isotropic p' in Pa; several: successive stages")->required();
  p->add_option("--params", prep.params, "DEM parameter file (graincal-dem-params TOML: material E_Pa/poisson/density_kg_m3, friction mu/mu_prep, damping); replaces --E/--poisson/--density/--mu/--mu-prep")->check(CLI::ExistingFile);
  p->add_option("--E", prep.E_Pa, "Young's modulus of the grains, Pa")->capture_default_str();
  p->add_option("--poisson", prep.poisson, "Poisson's ratio")->capture_default_str();
  p->add_option("--density", prep.density, "grain density, kg/m3")->capture_default_str();
  p->add_option("--mu", prep.mu, "inter-particle friction of the test (with --from: the new friction)")->capture_default_str();
  p->add_option("--from", prep.from, "continue this state (its material; --mu changes the friction) through the --pressure stages instead of generating a sample")->check(CLI::ExistingFile);
  p->add_option("--mu-prep", prep.mu_prep, "friction during preparation (default: --mu)");
  p->add_option("--seed", prep.seed, "seed of the grading shuffle and the gas")->capture_default_str();
  p->add_option("--psd", prep.psd, "grading table: size_mm percent_passing per line")->check(CLI::ExistingFile);
  p->add_option("--threads", prep.threads, "OpenMP threads, 0 (all) .. 1024")->capture_default_str()->check(CLI::Range(0, 1024));
  p->add_option("--inertial-number", prep.inertial_number, "servo rate cap as inertial number (< 1e-3)")->capture_default_str();
  p->add_option("--max-steps", prep.max_steps, "step budget per stage")->capture_default_str();
  p->add_option("--out", prep.out, "state file (HDF5); where it is the checkpoint of this command stopped by a signal, the run resumes from it")->required();
  p->add_flag("--restart", prep.restart, "start over even where --out is a checkpoint (overwrites it)");
  CLI::App* b = app.add_subcommand("bench", "Run N steps on a state; print one JSON line");
  b->add_option("state", bench.state, "state file")->required()->check(CLI::ExistingFile);
  b->add_option("--steps", bench.steps, "steps to time")->capture_default_str();
  b->add_option("--threads", bench.threads, "OpenMP threads, 0 (as stored / all) .. 1024")->capture_default_str()->check(CLI::Range(0, 1024));
  b->add_option("--checkpoint", bench.checkpoint, "write the state here at the end or on SIGINT/SIGTERM");
  CLI::App* e = app.add_subcommand("export-lammps", "Write a LAMMPS data file + input deck for a state");
  e->add_option("state", exp.state, "state file")->required()->check(CLI::ExistingFile);
  e->add_option("--out", exp.out, "output folder")->required();
  e->add_option("--steps", exp.steps, "steps the deck runs")->capture_default_str();
  e->add_option("--dump-every", exp.dump_every, "dump custom every N steps (0: none)")->capture_default_str();
  e->add_flag("--zero-velocities", exp.zero_velocities, "write zero v and omega (static comparison)");
  return [p, b, e] {
    if (p->parsed()) {
      prep.mu_given = p->get_option("--mu")->count() > 0;
      return run_prepare(prep);
    }
    if (b->parsed()) return run_bench(bench);
    if (e->parsed()) return run_export(exp);
    return 2;
  };
}

}  // namespace graincal::cli
