// The checked-in table of graincal subcommands: adding a command is one file and one row.
#include "tools/commands/registry.hpp"

namespace graincal::cli {

Action configure_inspect(CLI::App&);
Action configure_import(CLI::App&);
Action configure_simulate_apparatus(CLI::App&);
Action configure_params(CLI::App&);
Action configure_export(CLI::App&);
Action configure_dem(CLI::App&);
Action configure_fit(CLI::App&);
Action configure_ranges(CLI::App&);
Action configure_diagnose(CLI::App&);
Action configure_pipeline(CLI::App&);
Action configure_gmax(CLI::App&);
Action configure_store(CLI::App&);

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"inspect", "Read apparatus logs and show their kind, grains, phases and warnings", configure_inspect},
      {"import", "Add apparatus logs to the HDF5 store in one atomic transaction (dedupes by SHA-256)", configure_import},
      {"simulate-apparatus", "Simulate apparatus logs (and their truth.json) from a virtual-apparatus CONFIG.toml", configure_simulate_apparatus},
      {"params", "DEM parameter file (TOML) from fit / diagnosis results: E, nu, rho, mu, k_t ratio, roughness, provenance", configure_params},
      {"export", "LAMMPS / LIGGGHTS / YADE deck with the parameter file's contact law and a G_max or two-sphere probe", configure_export},
      {"dem", "Embedded DEM core: prepare a sample to p', bench a state, export it to LAMMPS", configure_dem},
      {"fit", "Fit contact laws (Hertz + plastic offset, Mindlin-Deresiewicz) to apparatus logs with Ceres: values, intervals, goodness", configure_fit},
      {"ranges", "Per-parameter ranges (mean, std, min, quartiles, max) across folders of fit results", configure_ranges},
      {"diagnose", "Trace fit residuals to apparatus effects (compliance, drift, offset, creep, sled friction...): before/after error", configure_diagnose},
      {"pipeline", "Logs to G_max: import, fit, diagnose, ranges, params, DEM samples, G_max-p' vs a target, rough-Hertz loop, band, report", configure_pipeline},
      {"gmax", "G_max of DEM samples by linear response and/or strain probe; Hardin fit over p' stages", configure_gmax},
      {"store", "Check an HDF5 store: `store verify STORE.h5` reads every log and result through its checksums, names each damaged one", configure_store},
  };
  return table;
}

}  // namespace graincal::cli
