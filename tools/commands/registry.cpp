// The checked-in table of graincal subcommands: adding a command is one file and one row.
#include "tools/commands/registry.hpp"

namespace graincal::cli {

Action configure_inspect(CLI::App&);

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"inspect", "Read apparatus logs and show their kind, grains, phases and warnings", configure_inspect},
  };
  return table;
}

}  // namespace graincal::cli
