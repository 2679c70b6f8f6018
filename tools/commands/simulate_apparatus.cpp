// graincal simulate-apparatus CONFIG.toml --out DIR [--variant V] [--seed N] [--phase-column]
// Runs the virtual apparatus (lib/apparatus/virtual_apparatus.hpp) for every run of the
// config (data_formats/apparatus_config/apparatus_config_toml.hpp) and writes each log as
// DIR/NAME.csv (a tab-sidecar log also DIR/NAME.meta.toml) and DIR/truth.json, which maps
// each log's file name to its truth (declared values, every apparatus effect, derived
// contact values, the true phases), like tests/data/bench/truth.json.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "data_formats/apparatus_config/apparatus_config_toml.hpp"
#include "data_formats/log/log_writer.hpp"
#include "lib/apparatus/virtual_apparatus.hpp"
#include "tools/commands/command.hpp"

namespace graincal::cli {

namespace {

struct SimulateOptions {
  std::string config;
  std::string out;
  std::string variant;
  std::uint64_t seed = 0;
  bool seed_given = false;
  bool phase_column = false;
};

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::path temporary = path;
  temporary += ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out) throw std::runtime_error(temporary.string() + ": cannot write");
  }
  std::filesystem::rename(temporary, path);
}

int run_simulate(const SimulateOptions& o) {
  std::vector<apparatus::ConfigRun> runs;
  try {
    runs = apparatus::read_apparatus_config(o.config, o.seed_given ? std::optional<std::uint64_t>(o.seed) : std::nullopt);
  } catch (const apparatus::ConfigReadError& e) {
    std::cerr << "graincal simulate-apparatus: " << e.what() << "\n";
    return 2;
  }
  const std::optional<LogVariant> forced = o.variant.empty() ? std::nullopt : log_variant_from_string(o.variant);
  const std::filesystem::path dir(o.out);
  std::filesystem::create_directories(dir);
  nlohmann::json truth = nlohmann::json::object();
  for (const apparatus::ConfigRun& run : runs) {
    apparatus::VirtualRun v = apparatus::simulate_apparatus(run.config);
    LogWriteOptions write;
    write.variant = forced ? *forced : run.variant.value_or(LogVariant::canonical);
    write.phase_column = o.phase_column;
    if (o.phase_column) v.log.phases = apparatus::phase_ranges(v.true_phase, v.true_direction);
    const std::string file = run.name + ".csv";
    const auto written = write_apparatus_log(v.log, dir / file, write);
    nlohmann::json t = std::move(v.truth);
    t["variant"] = to_string(write.variant);
    if (written.size() > 1) t["sidecar"] = written[1].filename().string();
    truth[file] = std::move(t);
    std::cout << (dir / file).string() << ": " << to_string(v.log.test) << ", " << v.log.rows() << " rows, "
              << to_string(write.variant) << ", seed " << run.config.seed << "\n";
  }
  write_text(dir / "truth.json", truth.dump(1) + "\n");
  std::cout << (dir / "truth.json").string() << ": truth of " << runs.size() << " log(s)\n";
  return 0;
}

}  // namespace

Action configure_simulate_apparatus(CLI::App& sub) {
  auto o = std::make_shared<SimulateOptions>();
  sub.add_option("config", o->config, "CONFIG.toml describing the grain pair, protocol, effects and runs")
      ->required()
      ->check(CLI::ExistingFile);
  sub.add_option("--out", o->out, "directory for the logs and truth.json (created if missing)")->required();
  sub.add_option("--variant", o->variant, "file variant of every log (overrides each run's `variant`)")
      ->check(CLI::IsMember({"canonical", "semicolon", "tab-sidecar"}));
  CLI::Option* seed = sub.add_option("--seed", o->seed, "seed of the first run (run i gets N + i), overriding the config");
  sub.add_flag("--phase-column", o->phase_column, "write the true phase of each row as a `phase` column");
  return [o, seed] {
    o->seed_given = seed->count() > 0;
    return run_simulate(*o);
  };
}

}  // namespace graincal::cli
