// graincal diagnose LOG... --out DIR [--store STORE.h5] [--base LAW] [--effects A,B]
//                   [--screen-stride K] [--no-plot]
// Fits each log's base law over the whole log, tests the residual, and searches the
// effects registry (lib/effects) for what the residual calls for (lib/diagnosis).
// Writes DIR/<log>.diagnosis.json (lib/diagnosis/diagnosis_json.hpp) and
// DIR/<log>.diagnosis.png (residual in force before / after), prints a table. Every file is
// written atomically (data_formats/text/atomic_write.hpp); two logs with one file name are
// refused before any diagnosis (data_formats/text/output_folder.hpp). A log that cannot be
// diagnosed keeps its JSON (which says why) and counts as rejected, as in `graincal fit`.
#include <glog/logging.h>

#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "data_formats/store/store.hpp"
#include "data_formats/text/output_folder.hpp"
#include "data_formats/text/text_output.hpp"
#include "lib/diagnosis/diagnosis.hpp"
#include "lib/diagnosis/diagnosis_json.hpp"
#include "lib/version.hpp"
#include "tools/commands/command.hpp"
#include "tools/commands/log_batch.hpp"
#include "tools/commands/log_options.hpp"
#include "tools/plot/gnuplot.hpp"

namespace graincal::cli {
namespace {

namespace fs = std::filesystem;

struct DiagnoseOptions {
  std::vector<std::string> logs;
  std::string out, store, base;
  std::vector<std::string> effects;
  bool no_plot = false;
  std::size_t screen_stride = 4;
};

std::string plot(const diagnosis::DiagnosisResult& r, const fs::path& png, const std::string& title) {
  plot::Figure f;
  f.title = title + ": residual (force units) before / after diagnosis";
  plot::Panel before{"time (s)", "residual before (N)", {}, 1.0, false, {}};
  before.series.push_back({"base " + r.base_law, r.time_s, r.residual_before_N, "points pt 7 ps 0.3"});
  std::string found;
  for (const auto& e : r.effects_found) found += (found.empty() ? "" : " + ") + e;
  plot::Panel after{"time (s)", "residual after (N)", {}, 1.0, false, {}};
  after.series.push_back({found.empty() ? "no effect found" : found, r.time_s, r.residual_after_N, "points pt 7 ps 0.3 lc rgb '#c03030'"});
  f.panels = {before, after};
  return plot::render_png(f, png);
}

std::string fmt(double v, int p = 4) {
  std::ostringstream s;
  s.precision(p);
  s << v;
  return s.str();
}

nlohmann::json diagnosis_json(const diagnosis::DiagnosisResult& r, const ApparatusLog& log, const std::string& stem,
                              const DiagnoseOptions& o) {
  nlohmann::json j = diagnosis::to_json(r);
  j["log"] = stem;
  j["specimen"] = log.specimen;
  j["provenance"] = {{"source", log.source_path}, {"sha256", log.source_sha256}, {"tool", "graincal diagnose"},
                     {"tool_version", version()}, {"base", o.base}, {"effects", o.effects},
                     {"screen_stride", o.screen_stride}};
  // The metadata the diagnosis was computed with: the store refuses to file it under a log
  // recorded with other metadata (data_formats/store, check_result_metadata).
  j["metadata"] = log.metadata;
  return j;
}

// The verdict column: white / explained / IMPLAUSIBLE (explained only by an effect of
// implausible size) / UNEXPLAINED.
const char* verdict_word(const diagnosis::DiagnosisResult& r) {
  if (r.implausible_explanation) return "IMPLAUSIBLE";
  if (r.unexplained_structure) return "UNEXPLAINED";
  return r.effects_found.empty() ? "white" : "explained";
}

void print_row(const diagnosis::DiagnosisResult& r, const std::string& stem) {
  std::string found;
  for (const auto& e : r.effects_found) found += (found.empty() ? "" : "+") + e;
  if (!r.usable) {
    std::cout << std::setw(18) << stem << "cannot diagnose: " << r.message << "\n";
    return;
  }
  const auto& last = r.steps[r.effects_found.size()].verdict;
  std::cout << std::setw(18) << stem << std::setw(22) << r.base_law << std::setw(44) << (found.empty() ? "-" : found)
            << std::setw(22) << (fmt(r.error_before.rmse_N) + " -> " + fmt(r.error_after.rmse_N))
            << std::setw(12) << verdict_word(r) << fmt(last.p_value, 3) << "\n";
  if (r.unexplained_structure) std::cout << "    " << r.unexplained_where << "\n";
  if (r.implausible_explanation) std::cout << "    " << r.implausible_explanation->message << "\n";
}

}  // namespace

Action configure_diagnose(CLI::App& sub) {
  auto o = std::make_shared<DiagnoseOptions>();
  sub.add_option("logs", o->logs, "apparatus logs")->required();
  sub.add_option("--out", o->out, "output folder for <log>.diagnosis.json and .png")->required();
  sub.add_option("--store", o->store, "also write each diagnosis into this GrainCal store (/diagnoses/<sha256>/diagnosis)");
  sub.add_option("--base", o->base, "base law: hertz, hertz_plastic_offset (normal default), mindlin_deresiewicz");
  sub.add_option("--effects", o->effects, "candidate effects (default: every registered one of the log's kind)")->delimiter(',');
  sub.add_option("--screen-stride", o->screen_stride,
                 "screen candidate effects on every K-th row, fit only the promising ones on all rows (1: fit every "
                 "candidate on every row)")
      ->check(CLI::PositiveNumber)
      ->default_val(4);
  sub.add_flag("--no-plot", o->no_plot, "do not render the residual PNG");
  auto log_options = add_log_options(sub);
  return [o, log_options]() -> int {
    FLAGS_minloglevel = 3;  // Ceres' covariance warnings: the diagnosis reports rank problems itself
    const std::string clash = formats::clashing_output_names(o->logs, o->out, ".diagnosis.json");
    if (!clash.empty()) {
      std::cerr << "diagnose: " << clash << "\n";
      return 2;
    }
    const formats::OutputFolder folder(o->out);
    diagnosis::DiagnosisSettings settings;
    settings.base_law = o->base;
    settings.candidates = o->effects;
    settings.screen_stride = o->screen_stride;
    std::vector<std::pair<std::string, nlohmann::json>> documents;
    std::cout << std::left << std::setw(18) << "log" << std::setw(22) << "base" << std::setw(44) << "effects found"
              << std::setw(22) << "rmse N before->after" << std::setw(12) << "verdict" << "p\n";
    const int rc = run_log_batch(o->logs, log_options->read_options(), [&](const ApparatusLog& log) {
      const std::string stem = fs::path(log.source_path).stem().string();
      const auto r = diagnosis::diagnose(log, settings);
      const nlohmann::json j = diagnosis_json(r, log, stem, *o);
      const fs::path out = folder.path() / (stem + ".diagnosis.json");
      formats::write_json_file(out, j);
      documents.emplace_back(log.source_sha256, j);
      print_row(r, stem);
      if (!r.usable)
        throw std::runtime_error(log.source_path + ": cannot diagnose: " + r.message + " (see " + out.string() + ")");
      if (!o->no_plot) {
        const std::string msg = plot(r, folder.path() / (stem + ".diagnosis.png"), stem);
        if (!msg.empty()) std::cerr << "diagnose: plot: " << msg << "\n";
      }
    }, std::cerr);
    if (!o->store.empty() && !documents.empty()) {
      try {
        store::StoreTransaction tx(o->store);
        for (const auto& [sha, doc] : documents) tx.put_document("/diagnoses/" + sha, "diagnosis", doc);
        tx.commit();
      } catch (const std::exception& e) {
        std::cerr << "diagnose: store " << o->store << ": " << e.what() << "\n";
        return 1;
      } catch (...) {
        // Not a std::exception (the HDF5 library's own): its text is not shown.
        std::cerr << "diagnose: store " << o->store
                  << ": not written (the file is not a GrainCal store or is damaged); give a new --store path, or check "
                     "it with graincal store verify\n";
        return 1;
      }
    }
    return rc;
  };
}

}  // namespace graincal::cli
