// graincal: from grain-scale apparatus logs to calibrated contact laws and G_max–p′.
#include <exception>
#include <iostream>
#include <map>

#include "lib/fit/blas_threads.hpp"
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
  // OpenBLAS (CHOLMOD's BLAS) starts a worker pool when it is loaded that spins for ~0.1 s:
  // it doubled the CPU time of short commands (fit, diagnose). It comes back, full size, on the
  // next threaded BLAS call, so the G_max factorisations keep both cores (lib/fit/blas_threads.hpp).
  graincal::fit::release_idle_blas_threads();
  try {
    for (const auto& [sub, action] : actions)
      if (sub->parsed()) return action();
  } catch (const std::exception& e) {
    std::cerr << "graincal: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
