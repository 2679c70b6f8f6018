// The checked-in table of graincal subcommands: adding a command is one file and one row.
#include "tools/commands/registry.hpp"

namespace graincal::cli {

Action configure_inspect(CLI::App&);
Action configure_import(CLI::App&);
Action configure_simulate_apparatus(CLI::App&);

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"inspect", "Read apparatus logs and show their kind, grains, phases and warnings", configure_inspect},
      {"import", "Add apparatus logs to the HDF5 store in one atomic transaction (dedupes by SHA-256)", configure_import},
      {"simulate-apparatus", "Simulate apparatus logs (and their truth.json) from a virtual-apparatus CONFIG.toml", configure_simulate_apparatus},
  };
  return table;
}

}  // namespace graincal::cli
