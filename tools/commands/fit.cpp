// graincal fit LOG... --out DIR [--robust huber|cauchy] [--plots] [--store STORE.h5] [metadata options]
// Fits each log's contact law (normal: Hertz with plastic offset; tangential: Mindlin–
// Deresiewicz per shear leg and per log), writes DIR/<log stem>.fit.json, prints a table,
// and for tangential logs of one grain pair at several normal forces, the δ_slip ∝ N^{2/3}
// test (DIR/pair-<key>.slip_scaling.json). Every file is written atomically
// (data_formats/text/atomic_write.hpp); two logs with one file name are refused before any
// fit, since their outputs would overwrite each other (data_formats/text/output_folder.hpp).
#include <glog/logging.h>
#include <malloc.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "data_formats/store/store.hpp"
#include "data_formats/text/output_folder.hpp"
#include "data_formats/text/text_output.hpp"
#include "lib/fit/fit_json.hpp"
#include "lib/fit/normal_fit.hpp"
#include "lib/fit/slip_scaling.hpp"
#include "lib/fit/tangential_fit.hpp"
#include "lib/version.hpp"
#include "tools/commands/command.hpp"
#include "tools/commands/fit_document.hpp"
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
  if (!s.usable && !s.point_estimate) {
    std::cout << std::left << std::setw(16) << log << std::setw(14) << what << "NOT FITTED: " << s.message << "\n";
    return;
  }
  for (const auto& p : s.parameters) {
    if (p.fixed) continue;
    std::cout << std::left << std::setw(16) << log << std::setw(14) << what << std::setw(20) << p.name << std::right
              << std::setw(13) << std::setprecision(5) << p.value;
    if (s.usable)
      std::cout << " +- " << std::setw(10) << std::setprecision(3) << p.std_error << "  [" << std::setprecision(5)
                << p.ci95_low << ", " << p.ci95_high << "] ";
    else
      std::cout << "  (no interval) ";
    std::cout << p.unit << "\n";
  }
  std::cout << std::left << std::setw(16) << log << std::setw(14) << what << "reduced_chi2 " << std::setprecision(3)
            << s.goodness.reduced_chi2 << "  rmse " << s.goodness.rmse << " " << s.goodness.residual_unit
            << "  N " << s.goodness.n_points << "  converged " << (s.converged ? "yes" : "no") << "\n";
  if (s.point_estimate)
    std::cout << std::left << std::setw(16) << log << std::setw(14) << what << "POINT ESTIMATE: " << s.message << "\n";
  for (const auto& note : s.notes) std::cout << std::left << std::setw(16) << log << std::setw(14) << what << "note: " << note << "\n";
}

// Logs of one grain pair: same radii (the specimen name differs per test).
std::string pair_key(const ApparatusLog& log) {
  std::ostringstream key;
  key << std::fixed << std::setprecision(1) << "R" << *log.radius1_m * 1e6 << "-" << *log.radius2_m * 1e6 << "um";
  return key.str();
}

void print_log(const std::string& stem, const LogFit& f) {
  if (f.normal) print_rows(stem, "normal", f.normal->summary);
  if (!f.tangential) return;
  for (const auto& lf : f.tangential->legs) print_rows(stem, "shear leg " + std::to_string(lf.leg.index), lf.summary);
  print_rows(stem, "all legs", f.tangential->combined);
}

// gnuplot's own failures (missing, a script error) are a note; a file that cannot be written
// throws from render_png like every other output.
void note_plot(const std::string& message) {
  if (!message.empty()) std::cerr << "fit: plot: " << message << "\n";
}

void write_plots(const fs::path& dir, const std::string& stem, const LogFit& f) {
  if (f.normal && f.normal->summary.usable) {
    note_plot(plot::plot_normal_fit(*f.normal, dir / (stem + ".png"), stem));
    note_plot(plot::plot_tangent_stiffness(*f.normal, dir / (stem + ".stiffness.png"), stem));
  }
  if (f.tangential && !f.tangential->legs.empty())
    note_plot(plot::plot_tangential_fit(*f.tangential, dir / (stem + ".png"), stem));
}

// The usable shear legs of one grain pair's logs, for the δ_slip ∝ N^(2/3) test.
struct PairLegs {
  std::vector<fit::ShearLeg> legs;
  std::vector<std::pair<std::string, fit::ShearLegFit>> fits;  // (log stem, its leg's fit)
  void add(const std::string& stem, const fit::TangentialFitResult& r) {
    for (const auto& lf : r.legs)
      if (lf.summary.usable) legs.push_back(lf.leg), fits.push_back({stem, lf});
  }
};

nlohmann::json slip_scaling_json(const std::string& key, const fit::SlipScalingResult& s, const PairLegs& pair) {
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
  for (const auto& [log, lf] : pair.fits)
    legs_json.push_back({{"log", log}, {"normal_force_N", lf.leg.normal_force_N},
                         {"delta_slip_m", lf.summary.find("delta_slip_m")->value},
                         {"delta_slip_stderr_m", lf.summary.find("delta_slip_m")->std_error},
                         {"kt0_N_per_m", lf.summary.find("kt0_N_per_m")->value},
                         {"kt0_stderr_N_per_m", lf.summary.find("kt0_N_per_m")->std_error}});
  j["legs"] = legs_json;
  return j;
}

void test_slip_scaling(const fs::path& dir, const std::string& key, const PairLegs& pair, const fit::FitOptions& fo,
                       bool plots) {
  const auto s = fit::fit_slip_scaling(pair.legs, 1.0, fo);
  if (!s.message.empty()) {
    std::cout << "pair " << key << ": " << s.message << "\n";
    return;
  }
  formats::write_json_file(dir / ("pair-" + key + ".slip_scaling.json"), slip_scaling_json(key, s, pair));
  const auto* beta = s.free.find("slip_exponent");
  std::cout << "pair " << key << ": delta_slip ~ N^beta, free beta = " << beta->value << " +- " << beta->std_error
            << "; LR = " << s.likelihood_ratio << ", p = " << s.p_value << "; BIC 2/3: " << s.mindlin.goodness.bic
            << ", free: " << s.free.goodness.bic << " -> data support " << s.preferred << "\n";
  if (plots) note_plot(plot::plot_slip_scaling(s, pair.fits, dir / ("pair-" + key + ".png"), key));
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
    const std::string clash = formats::clashing_output_names(options->logs, options->out, ".fit.json");
    if (!clash.empty()) {
      std::cerr << "fit: " << clash << "\n";
      return 2;
    }
    const formats::OutputFolder folder(options->out);
    fit::FitOptions fo;
    fo.loss = options->robust == "huber" ? fit::RobustLoss::huber
              : options->robust == "cauchy" ? fit::RobustLoss::cauchy : fit::RobustLoss::none;
    FitSettings settings;
    settings.normal.options = fo;
    settings.tangential.options = fo;
    settings.robust = options->robust;
    std::map<std::string, PairLegs> pairs;
    std::vector<std::pair<std::string, nlohmann::json>> documents;  // (sha, json) for the store
    std::cout << std::left << std::setw(16) << "log" << std::setw(14) << "fit" << "parameter / value +- stderr [95 % interval] unit\n";
    const int rc = run_log_batch(options->logs, log_options->read_options(), [&](const ApparatusLog& log) {
      const std::string stem = fs::path(log.source_path).stem().string();
      const LogFit f = fit_log(log, settings);
      print_log(stem, f);
      if (f.tangential && log.radius1_m && log.radius2_m) pairs[pair_key(log)].add(stem, *f.tangential);
      const fs::path out = folder.path() / (stem + ".fit.json");
      formats::write_json_file(out, f.doc);
      documents.push_back({log.source_sha256, f.doc});
      if (options->plots) write_plots(folder.path(), stem, f);
      if (!f.problems.empty())
        throw std::runtime_error(log.source_path + ": no usable fit: " + f.problems + " (see " + out.string() + ")");
    }, std::cerr);

    for (const auto& [key, pair] : pairs)
      if (pair.legs.size() >= 2) test_slip_scaling(folder.path(), key, pair, fo, options->plots);

    if (!options->store.empty() && !documents.empty()) {
      try {
        store::StoreTransaction tx(options->store);
        for (const auto& [sha, doc] : documents) tx.put_document("/fits/" + sha, "fit", doc);
        tx.commit();
      } catch (const std::exception& e) {
        std::cerr << "fit: store " << options->store << ": " << e.what() << "\n";
        return 1;
      } catch (...) {
        // Not a std::exception (the HDF5 library's own): its text is not shown.
        std::cerr << "fit: store " << options->store
                  << ": not written (the file is not a GrainCal store or is damaged); give a new --store path, or check "
                     "it with graincal store verify\n";
        return 1;
      }
    }
    return rc;
  };
}

}  // namespace graincal::cli
