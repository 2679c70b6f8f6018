// graincal inspect LOG... : what each apparatus log holds, before anything is fitted —
// test kind, grains, phases with row ranges and force/displacement ranges, sample rate,
// the noise floor of the approach and warnings. A log without radii is shown (with a
// warning); a log the reader rejects prints its one-line message and the batch goes on.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"
#include "lib/laws/contact_geometry.hpp"
#include "tools/commands/command.hpp"
#include "tools/commands/log_batch.hpp"
#include "tools/commands/log_options.hpp"

namespace graincal::cli {
namespace {

struct Range {
  double lo = 0.0, hi = 0.0;
};

Range range_of(const std::vector<double>& x, std::size_t begin, std::size_t end) {
  Range r{x[begin], x[begin]};
  for (std::size_t i = begin; i < end; ++i) {
    r.lo = std::min(r.lo, x[i]);
    r.hi = std::max(r.hi, x[i]);
  }
  return r;
}

double median_step(const std::vector<double>& t) {
  if (t.size() < 2) return 0.0;
  std::vector<double> dt(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) dt[i - 1] = t[i] - t[i - 1];
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return dt[dt.size() / 2];
}

double metadata_or(const ApparatusLog& log, const char* key, double fallback) {
  const auto it = log.metadata.find(key);
  if (it == log.metadata.end()) return fallback;
  try {
    return std::stod(it->second);
  } catch (...) {
    return fallback;
  }
}

// Everything inspect reports about one log, as JSON (the text view prints the same).
nlohmann::json describe(const ApparatusLog& log) {
  using nlohmann::json;
  json out;
  out["file"] = log.source_path;
  out["sha256"] = log.source_sha256;
  out["test"] = to_string(log.test);
  out["test_declared"] = log.metadata.count("test") > 0;
  out["specimen"] = log.specimen;
  out["material"] = log.material;
  out["rows"] = log.rows();
  json grains;
  if (log.radius1_m) grains["radius1_mm"] = *log.radius1_m * 1e3;
  if (log.radius2_m) grains["radius2_mm"] = *log.radius2_m * 1e3;
  if (log.radius1_m && log.radius2_m) grains["R_star_mm"] = effective_radius(*log.radius1_m, *log.radius2_m) * 1e3;
  if (log.poisson) grains["poisson"] = *log.poisson;
  out["grains"] = grains;
  if (log.normal_force_setpoint_N) out["normal_force_setpoint_N"] = *log.normal_force_setpoint_N;
  const double step = median_step(log.time_s);
  out["duration_s"] = log.time_s.back() - log.time_s.front();
  out["sample_rate_Hz"] = step > 0 ? 1.0 / step : 0.0;
  out["phases_from"] = log.phases_from_column ? "column" : "arm motion";

  std::vector<std::string> warnings = log.warnings;  // the reader's first: what it assumed
  json phases = json::array();
  bool unclassified = false;
  bool any_shear = false, any_load = false;
  std::size_t approach_rows = 0;
  double approach_sum = 0.0, approach_sq = 0.0;
  for (const Phase& p : log.phases) {
    if (p.end <= p.begin) continue;
    const bool shear = p.kind == PhaseKind::shear;
    any_shear |= shear;
    any_load |= p.kind == PhaseKind::load;
    unclassified |= p.kind == PhaseKind::unclassified;
    const Range fn = range_of(log.normal_force_N, p.begin, p.end);
    const Range dn = range_of(log.normal_disp_m, p.begin, p.end);
    json j{{"kind", to_string(p.kind)},
           {"rows", {p.begin, p.end}},
           {"normal_force_N", {fn.lo, fn.hi}},
           {"normal_disp_um", {dn.lo * 1e6, dn.hi * 1e6}}};
    if (shear) {
      const Range ft = range_of(log.tangential_force_N, p.begin, p.end);
      const Range dt = range_of(log.tangential_disp_m, p.begin, p.end);
      j["direction"] = p.direction;
      j["tangential_force_N"] = {ft.lo, ft.hi};
      j["tangential_disp_um"] = {dt.lo * 1e6, dt.hi * 1e6};
    }
    if (p.kind == PhaseKind::approach)
      for (std::size_t i = p.begin; i < p.end; ++i) {
        const double f = log.normal_force_N[i];
        ++approach_rows;
        approach_sum += f;
        approach_sq += f * f;
      }
    phases.push_back(j);
  }
  out["phases"] = phases;

  const double resolution = metadata_or(log, "force_resolution_N", 0.02);
  if (approach_rows >= 2) {
    const double mean = approach_sum / static_cast<double>(approach_rows);
    const double var = std::max(0.0, approach_sq / static_cast<double>(approach_rows) - mean * mean) *
                       static_cast<double>(approach_rows) / static_cast<double>(approach_rows - 1);
    out["noise_floor"] = {{"normal_force_std_N", std::sqrt(var)}, {"baseline_N", mean}, {"rows", approach_rows}};
  } else {
    out["noise_floor"] = nullptr;
    warnings.push_back("no approach phase: noise floor not estimated");
  }

  const std::vector<double>& active = (log.test == TestKind::tangential) ? log.tangential_force_N : log.normal_force_N;
  double peak = 0.0;
  for (double f : active) peak = std::max(peak, std::abs(f));
  if (peak < 10.0 * resolution)
    warnings.push_back("largest force " + std::to_string(peak) + " N is within 10x the load cell's resolution (" +
                       std::to_string(resolution) + " N): forces are barely resolved");
  try {
    require_radii(log);
  } catch (const LogReadError& e) {
    warnings.push_back("missing radius (fitting will reject this log): " + std::string(e.what()));
  }
  if (unclassified) warnings.push_back("some rows are in an unclassified phase");
  if (log.metadata.count("test")) {
    if (log.test == TestKind::normal && any_shear)
      warnings.push_back("test is normal but the tangential arm moves (shear phases found)");
    if (log.test == TestKind::tangential && !any_shear)
      warnings.push_back("test is tangential but no shear phase was found");
    if (log.test == TestKind::combined && !(any_shear && any_load))
      warnings.push_back("test is combined but loading and shearing were not both found");
  } else {
    warnings.push_back(std::string("no test kind in the metadata: judged ") + to_string(log.test) +
                       " from the arm motion");
  }
  out["warnings"] = warnings;
  return out;
}

std::string fmt(const char* format, double a, double b) {
  char buffer[128];
  std::snprintf(buffer, sizeof buffer, format, a, b);
  return buffer;
}

void print_text(const nlohmann::json& d, std::ostream& out) {
  out << d["file"].get<std::string>() << "\n";
  out << "  test: " << d["test"].get<std::string>() << (d["test_declared"].get<bool>() ? "" : " (judged)");
  if (!d["specimen"].get<std::string>().empty()) out << "   specimen: " << d["specimen"].get<std::string>();
  if (!d["material"].get<std::string>().empty()) out << "   material: " << d["material"].get<std::string>();
  out << "\n  grains:";
  const auto& g = d["grains"];
  out << " R1 " << (g.contains("radius1_mm") ? fmt("%.4g mm", g["radius1_mm"].get<double>(), 0) : "missing");
  out << ", R2 " << (g.contains("radius2_mm") ? fmt("%.4g mm", g["radius2_mm"].get<double>(), 0) : "missing");
  if (g.contains("R_star_mm")) out << ", R* " << fmt("%.4g mm", g["R_star_mm"].get<double>(), 0);
  if (g.contains("poisson")) out << ", poisson " << fmt("%.3g", g["poisson"].get<double>(), 0);
  if (d.contains("normal_force_setpoint_N"))
    out << "\n  normal force setpoint: " << fmt("%.4g N", d["normal_force_setpoint_N"].get<double>(), 0);
  out << "\n  rows: " << d["rows"].get<std::size_t>() << " over " << fmt("%.6g s", d["duration_s"].get<double>(), 0)
      << ", sample rate " << fmt("%.4g Hz", d["sample_rate_Hz"].get<double>(), 0) << "\n";
  if (!d["noise_floor"].is_null())
    out << "  noise floor (approach): normal force std "
        << fmt("%.3g N over %.0f rows", d["noise_floor"]["normal_force_std_N"].get<double>(),
               static_cast<double>(d["noise_floor"]["rows"].get<std::size_t>()))
        << "\n";
  out << "  phases (from " << d["phases_from"].get<std::string>() << "):\n";
  for (const auto& p : d["phases"]) {
    char line[512];
    std::string kind = p["kind"].get<std::string>();
    if (p.contains("direction")) kind += p["direction"].get<int>() > 0 ? " +1" : " -1";
    std::snprintf(line, sizeof line, "    %-12s rows %7zu-%-7zu Fn %8.3f..%-8.3f N  dn %9.3f..%-9.3f um", kind.c_str(),
                  p["rows"][0].get<std::size_t>(), p["rows"][1].get<std::size_t>() - 1,
                  p["normal_force_N"][0].get<double>(), p["normal_force_N"][1].get<double>(),
                  p["normal_disp_um"][0].get<double>(), p["normal_disp_um"][1].get<double>());
    out << line;
    if (p.contains("tangential_force_N")) {
      std::snprintf(line, sizeof line, "  Ft %7.3f..%-7.3f N  dt %8.3f..%-8.3f um", p["tangential_force_N"][0].get<double>(),
                    p["tangential_force_N"][1].get<double>(), p["tangential_disp_um"][0].get<double>(),
                    p["tangential_disp_um"][1].get<double>());
      out << line;
    }
    out << "\n";
  }
  for (const auto& w : d["warnings"]) out << "  warning: " << w.get<std::string>() << "\n";
}

}  // namespace

Action configure_inspect(CLI::App& sub) {
  auto logs = std::make_shared<std::vector<std::string>>();
  auto json_output = std::make_shared<bool>(false);
  sub.add_option("logs", *logs, "apparatus logs (canonical, bench variants, or foreign with --column)")->required();
  sub.add_flag("--json", *json_output, "print one JSON object per log (one per line) instead of text");
  auto options = add_log_options(sub);
  return [logs, json_output, options] {
    const ReadOptions read = options->read_options();
    return run_log_batch(
        *logs, read,
        [&](const ApparatusLog& log) {
          const nlohmann::json d = describe(log);
          if (*json_output) std::cout << d.dump() << "\n";
          else print_text(d, std::cout);
          std::cout.flush();
        },
        std::cerr);
  };
}

}  // namespace graincal::cli
