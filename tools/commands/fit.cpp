// graincal fit LOG... --out DIR [--robust huber|cauchy] [--plots] [--store STORE.h5] [metadata options]
// Fits each log's contact law (normal: Hertz with plastic offset; tangential: Mindlin–
// Deresiewicz per shear leg and per log), writes DIR/<log stem>.fit.json, prints a table,
// and for tangential logs of one grain pair at several normal forces, the δ_slip ∝ N^{2/3}
// test (DIR/pair-<key>.slip_scaling.json).
#include <glog/logging.h>
#include <malloc.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "data_formats/store/store.hpp"
#include "lib/fit/fit_json.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/slip_scaling.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "lib/version.hpp"
#include "tools/commands/command.hpp"
#include "tools/commands/log_batch.hpp"
#include "tools/commands/log_options.hpp"
#include "tools/plot/fit_plots.hpp"

namespace graincal::cli {

namespace {

namespace fs = std::filesystem;

struct FitCommandOptions {
  std::vector<std::string> logs;
  std::string out, robust = "none", store;
  bool plots = false;
};

void print_rows(const std::string& log, const std::string& what, const fit::FitSummary& s) {
  std::ostringstream line;
  if (!s.usable) {
    std::cout << std::left << std::setw(16) << log << std::setw(14) << what << "NOT FITTED: " << s.message << "\n";
    return;
  }
  for (const auto& p : s.parameters) {
    if (p.fixed) continue;
    std::cout << std::left << std::setw(16) << log << std::setw(14) << what << std::setw(20) << p.name << std::right
              << std::setw(13) << std::setprecision(5) << p.value << " +- " << std::setw(10) << std::setprecision(3)
              << p.std_error << "  [" << std::setprecision(5) << p.ci95_low << ", " << p.ci95_high << "] " << p.unit
              << "\n";
  }
  std::cout << std::left << std::setw(16) << log << std::setw(14) << what << "reduced_chi2 " << std::setprecision(3)
            << s.goodness.reduced_chi2 << "  rmse " << s.goodness.rmse << " " << s.goodness.residual_unit
            << "  N " << s.goodness.n_points << "  converged " << (s.converged ? "yes" : "no") << "\n";
}

// Logs of one grain pair: same radii (the specimen name differs per test).
std::string pair_key(const ApparatusLog& log) {
  std::ostringstream key;
  key << std::fixed << std::setprecision(1) << "R" << *log.radius1_m * 1e6 << "-" << *log.radius2_m * 1e6 << "um";
  return key.str();
}

}  // namespace

Action configure_fit(CLI::App& sub) {
  auto options = std::make_shared<FitCommandOptions>();
  sub.add_option("logs", options->logs, "apparatus logs to fit")->required();
  sub.add_option("--out", options->out, "folder for <log>.fit.json (and plots)")->required();
  sub.add_option("--robust", options->robust, "robust loss: none (default), huber or cauchy (scale 3 sigma)")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  sub.add_flag("--plots", options->plots, "also write PNG plots (gnuplot, pngcairo) into --out");
  sub.add_option("--store", options->store, "also write each fit into this GrainCal HDF5 store (/fits/<sha256>/fit)");
  auto log_options = add_log_options(sub);
  return [options, log_options]() -> int {
    FLAGS_minloglevel = 3;  // Ceres' covariance warnings: we report rank problems ourselves
    // Keep freed heap for the next log: glibc would hand it back to the OS after each log
    // and fault it in again for the next, which costs more than the fit itself
    // (tests/bench/bench_fit.cpp does the same; --trim-heap there shows the difference).
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    mallopt(M_TOP_PAD, 16 << 20);
    fs::create_directories(options->out);
    fit::FitOptions fo;
    fo.loss = options->robust == "huber" ? fit::RobustLoss::huber
              : options->robust == "cauchy" ? fit::RobustLoss::cauchy : fit::RobustLoss::none;
    fit::NormalFitSettings ns;
    ns.options = fo;
    fit::TangentialFitSettings ts;
    ts.options = fo;
    std::map<std::string, std::vector<fit::ShearLeg>> pairs;
    std::map<std::string, std::vector<std::pair<std::string, fit::ShearLegFit>>> pair_fits;
    std::vector<std::pair<std::string, nlohmann::json>> documents;  // (sha, json) for the store
    int unusable = 0;
    std::cout << std::left << std::setw(16) << "log" << std::setw(14) << "fit" << "parameter / value +- stderr [95 % interval] unit\n";
    const int rc = run_log_batch(options->logs, log_options->read_options(), [&](const ApparatusLog& log) {
      const fs::path path(log.source_path);
      const std::string stem = path.stem().string();
      nlohmann::json j;
      j["schema"] = "graincal-fit/1";
      j["test"] = to_string(log.test);
      j["specimen"] = log.specimen;
      j["provenance"] = {{"source", log.source_path}, {"sha256", log.source_sha256}, {"tool", "graincal fit"},
                         {"tool_version", version()}, {"robust_loss", options->robust}};
      j["metadata"] = log.metadata;
      bool usable = true;
      std::string problems;
      if (log.test == TestKind::normal || log.test == TestKind::combined) {
        const auto r = fit::fit_normal_test(log, ns);
        nlohmann::json n = fit::to_json(r.summary);
        n["noise"] = {{"baseline_force_N", r.noise.baseline_force_N}, {"baseline_force_stderr_N", r.noise.baseline_force_stderr_N},
                      {"force_sigma_N", r.noise.force_sigma_N}, {"disp_sigma_m", r.noise.disp_sigma_m}, {"approach_rows", r.noise.rows}};
        n["contact_disp_initial_m"] = r.contact_disp_initial_m;
        n["E_star_Pa"] = r.summary.usable ? nlohmann::json(r.E_star_Pa) : nlohmann::json();
        n["R_star_m"] = r.R_star_m;
        if (log.test == TestKind::normal) {
          for (auto& [k, v] : n.items()) j[k] = v;
        } else {
          j["normal"] = n;
        }
        print_rows(stem, "normal", r.summary);
        usable = usable && r.summary.usable;
        if (!r.summary.usable) problems += r.summary.message;
        if (options->plots && r.summary.usable) {
          const std::string msg = plot::plot_normal_fit(r, fs::path(options->out) / (stem + ".png"), stem);
          if (!msg.empty()) std::cerr << "fit: plot: " << msg << "\n";
          const std::string msg2 = plot::plot_tangent_stiffness(r, fs::path(options->out) / (stem + ".stiffness.png"), stem);
          if (!msg2.empty()) std::cerr << "fit: plot: " << msg2 << "\n";
        }
      }
      if (log.test == TestKind::tangential || log.test == TestKind::combined) {
        const auto r = fit::fit_tangential_test(log, ts);
        nlohmann::json t = fit::to_json(r.combined);
        t["normal_force_N"] = r.normal_force_N;
        nlohmann::json legs = nlohmann::json::array();
        for (const auto& lf : r.legs) {
          nlohmann::json l = fit::to_json(lf.summary);
          l["index"] = lf.leg.index;
          l["direction"] = lf.leg.direction;
          l["virgin"] = lf.leg.virgin;
          l["normal_force_N"] = lf.leg.normal_force_N;
          l["normal_force_stderr_N"] = lf.leg.normal_force_stderr_N;
          l["origin_disp_m"] = lf.leg.origin_disp_m;
          l["origin_force_N"] = lf.leg.origin_force_N;
          l["reached_plateau"] = lf.reached_plateau;
          legs.push_back(l);
          print_rows(stem, "shear leg " + std::to_string(lf.leg.index), lf.summary);
          if (lf.summary.usable && log.radius1_m && log.radius2_m) {
            pairs[pair_key(log)].push_back(lf.leg);
            pair_fits[pair_key(log)].push_back({stem, lf});
          }
        }
        t["legs"] = legs;
        if (log.test == TestKind::tangential) {
          for (auto& [k, v] : t.items()) j[k] = v;
        } else {
          j["tangential"] = t;
        }
        print_rows(stem, "all legs", r.combined);
        usable = usable && r.combined.usable;
        if (!r.combined.usable) problems += (problems.empty() ? "" : "; ") + r.combined.message;
        if (options->plots && !r.legs.empty()) {
          const std::string msg = plot::plot_tangential_fit(r, fs::path(options->out) / (stem + ".png"), stem);
          if (!msg.empty()) std::cerr << "fit: plot: " << msg << "\n";
        }
      }
      const fs::path out = fs::path(options->out) / (stem + ".fit.json");
      std::ofstream(out) << j.dump(1) << "\n";
      documents.push_back({log.source_sha256, j});
      if (!usable) {
        ++unusable;
        throw std::runtime_error(log.source_path + ": no usable fit: " + problems + " (see " + out.string() + ")");
      }
    }, std::cerr);

    for (const auto& [key, legs] : pairs) {
      if (legs.size() < 2) continue;
      const auto s = fit::fit_slip_scaling(legs, 1.0, fo);
      if (!s.message.empty()) {
        std::cout << "pair " << key << ": " << s.message << "\n";
        continue;
      }
      nlohmann::json j;
      j["schema"] = "graincal-slip-scaling/1";
      j["pair"] = key;
      j["mindlin_two_thirds"] = fit::to_json(s.mindlin);
      j["free_exponent"] = fit::to_json(s.free);
      j["likelihood_ratio"] = s.likelihood_ratio;
      j["p_value"] = s.p_value;
      j["preferred"] = s.preferred;
      j["test"] = "nested models: chi2 difference / s2 of the free fit ~ chi2(1); BIC of each; free exponent "
                  "preferred only when p < 0.05 and its BIC is lower";
      nlohmann::json legs_json = nlohmann::json::array();
      for (const auto& [log, lf] : pair_fits[key])
        legs_json.push_back({{"log", log}, {"normal_force_N", lf.leg.normal_force_N},
                             {"delta_slip_m", lf.summary.find("delta_slip_m")->value},
                             {"delta_slip_stderr_m", lf.summary.find("delta_slip_m")->std_error},
                             {"kt0_N_per_m", lf.summary.find("kt0_N_per_m")->value},
                             {"kt0_stderr_N_per_m", lf.summary.find("kt0_N_per_m")->std_error}});
      j["legs"] = legs_json;
      std::ofstream(fs::path(options->out) / ("pair-" + key + ".slip_scaling.json")) << j.dump(1) << "\n";
      const auto* beta = s.free.find("slip_exponent");
      std::cout << "pair " << key << ": delta_slip ~ N^beta, free beta = " << beta->value << " +- " << beta->std_error
                << "; LR = " << s.likelihood_ratio << ", p = " << s.p_value << "; BIC 2/3: " << s.mindlin.goodness.bic
                << ", free: " << s.free.goodness.bic << " -> data support " << s.preferred << "\n";
      if (options->plots) {
        const std::string msg = plot::plot_slip_scaling(s, pair_fits[key], fs::path(options->out) / ("pair-" + key + ".png"), key);
        if (!msg.empty()) std::cerr << "fit: plot: " << msg << "\n";
      }
    }

    if (!options->store.empty() && !documents.empty()) {
      try {
        store::StoreTransaction tx(options->store);
        for (const auto& [sha, doc] : documents) tx.put_document("/fits/" + sha, "fit", doc);
        tx.commit();
      } catch (const std::exception& e) {
        std::cerr << "fit: store " << options->store << ": " << e.what() << "\n";
        return 1;
      }
    }
    return rc;
  };
}

}  // namespace graincal::cli
