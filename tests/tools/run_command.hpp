#pragma once
// Runs a shell command (stderr folded into stdout) and returns its exit code and output:
// the one way the CLI tests drive the built graincal.
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace graincal::testing {

struct CommandResult {
  int exit_code = -1;
  std::string output;
};

inline CommandResult run_shell(const std::string& command) {
  CommandResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  char buffer[4096];
  while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) result.output.append(buffer, n);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

inline CommandResult run_graincal(const std::string& args) {
  return run_shell(std::string("'") + GRAINCAL_EXE + "' " + args);
}

}  // namespace graincal::testing
