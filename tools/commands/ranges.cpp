// graincal ranges DIR... [--out FILE]: per fitted parameter across the *.fit.json in the
// folders — count, mean, std, min, quartiles, max — as a table and as ranges.json
// (default: the first DIR/ranges.json, written atomically: data_formats/text/atomic_write.hpp).
// Only usable fits count; unusable ones are listed.
#include <gsl/gsl_sort.h>
#include <gsl/gsl_statistics_double.h>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>

#include "data_formats/text/text_output.hpp"
#include "lib/version.hpp"
#include "tools/commands/command.hpp"

namespace graincal::cli {

namespace {

namespace fs = std::filesystem;

struct Collected {
  std::string unit;
  std::vector<double> values;
  std::vector<std::string> sources;
};

void collect(const nlohmann::json& section, const std::string& file, std::map<std::string, Collected>& out) {
  if (!section.contains("parameters") || !section["parameters"].is_object()) return;
  for (const auto& [name, p] : section["parameters"].items()) {
    if (!p.contains("value") || !p["value"].is_number() || p.value("fixed", false)) continue;
    auto& c = out[name];
    c.unit = p.value("unit", "");
    c.values.push_back(p["value"].get<double>());
    c.sources.push_back(file);
  }
}

}  // namespace

Action configure_ranges(CLI::App& sub) {
  auto dirs = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  sub.add_option("dirs", *dirs, "folders holding <log>.fit.json files (from graincal fit)")->required();
  sub.add_option("--out", *out, "where to write ranges.json (default: first DIR/ranges.json)");
  return [dirs, out]() -> int {
    std::map<std::string, Collected> params;
    std::vector<std::string> unusable;
    std::size_t files = 0;
    for (const auto& d : *dirs) {
      if (!fs::is_directory(d)) {
        std::cerr << "ranges: " << d << ": not a folder\n";
        return 1;
      }
      std::vector<fs::path> paths;
      for (const auto& e : fs::directory_iterator(d))
        if (e.path().string().ends_with(".fit.json")) paths.push_back(e.path());
      std::sort(paths.begin(), paths.end());
      for (const auto& p : paths) {
        nlohmann::json j;
        try {
          std::ifstream in(p);
          j = nlohmann::json::parse(in);
        } catch (const std::exception& e) {
          std::cerr << "ranges: " << p.string() << ": not a fit result (" << e.what() << ")\n";
          return 1;
        }
        ++files;
        bool any = false;
        for (const char* key : {"", "normal", "tangential"}) {
          const nlohmann::json& section = std::string(key).empty() ? j : (j.contains(key) ? j[key] : nlohmann::json());
          if (section.is_object() && section.value("usable", false)) collect(section, p.string(), params), any = true;
        }
        if (!any) unusable.push_back(p.string());
      }
    }
    nlohmann::json result;
    result["schema"] = "graincal-ranges/1";
    result["tool_version"] = version();
    result["files"] = files;
    result["unusable_fits"] = unusable;
    std::cout << std::left << std::setw(20) << "parameter" << std::right << std::setw(4) << "n" << std::setw(13) << "mean"
              << std::setw(12) << "std" << std::setw(13) << "min" << std::setw(13) << "q25" << std::setw(13) << "median"
              << std::setw(13) << "q75" << std::setw(13) << "max" << "  unit\n";
    for (auto& [name, c] : params) {
      std::vector<double> v = c.values;
      gsl_sort(v.data(), 1, v.size());
      const std::size_t n = v.size();
      const double mean = gsl_stats_mean(v.data(), 1, n);
      const double sd = n > 1 ? gsl_stats_sd_m(v.data(), 1, n, mean) : 0.0;
      const double q1 = gsl_stats_quantile_from_sorted_data(v.data(), 1, n, 0.25);
      const double q2 = gsl_stats_quantile_from_sorted_data(v.data(), 1, n, 0.5);
      const double q3 = gsl_stats_quantile_from_sorted_data(v.data(), 1, n, 0.75);
      result["parameters"][name] = {{"unit", c.unit}, {"n", n}, {"mean", mean}, {"std", sd}, {"min", v.front()},
                                    {"q25", q1}, {"median", q2}, {"q75", q3}, {"max", v.back()}, {"sources", c.sources}};
      std::cout << std::left << std::setw(20) << name << std::right << std::setw(4) << n << std::setprecision(5)
                << std::setw(13) << mean << std::setw(12) << sd << std::setw(13) << v.front() << std::setw(13) << q1
                << std::setw(13) << q2 << std::setw(13) << q3 << std::setw(13) << v.back() << "  " << c.unit << "\n";
    }
    for (const auto& u : unusable) std::cout << "not counted (no usable fit): " << u << "\n";
    const fs::path path = out->empty() ? fs::path(dirs->front()) / "ranges.json" : fs::path(*out);
    formats::write_json_file(path, result);
    std::cout << "wrote " << path.string() << "\n";
    return 0;
  };
}

}  // namespace graincal::cli
