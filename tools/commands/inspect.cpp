// placeholder until the reader lands (owned by the reader helper)
#include "tools/commands/command.hpp"
#include <iostream>
namespace graincal::cli {
Action configure_inspect(CLI::App& sub) {
  static std::vector<std::string> logs;
  sub.add_option("logs", logs, "apparatus logs")->required();
  return [] { std::cerr << "inspect: not built yet\n"; return 2; };
}
}
