// graincal: from grain-scale apparatus logs to calibrated contact laws and G_max–p′.
#include <exception>
#include <iostream>
#include <map>

#include "tools/commands/registry.hpp"

int main(int argc, char** argv) {
  CLI::App app{"GrainCal " GRAINCAL_VERSION
               ": apparatus logs -> contact-law fits -> DEM parameters -> G_max-p'"};
  app.set_version_flag("--version", GRAINCAL_VERSION);
  app.require_subcommand(1);
  std::map<const CLI::App*, graincal::cli::Action> actions;
  for (const auto& command : graincal::cli::commands()) {
    CLI::App* sub = app.add_subcommand(command.name, command.summary);
    actions[sub] = command.configure(*sub);
  }
  CLI11_PARSE(app, argc, argv);
  try {
    for (const auto& [sub, action] : actions)
      if (sub->parsed()) return action();
  } catch (const std::exception& e) {
    std::cerr << "graincal: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
