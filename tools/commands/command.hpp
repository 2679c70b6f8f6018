#pragma once
// One graincal subcommand: a name, a one-line summary and a function that adds its
// options to the CLI11 subcommand and returns the action to run once parsed.
#include <CLI/CLI.hpp>
#include <functional>

namespace graincal::cli {

using Action = std::function<int()>;  // returns the process exit code

struct Command {
  const char* name;
  const char* summary;
  Action (*configure)(CLI::App& sub);
};

}  // namespace graincal::cli
