#pragma once
// Runs a shell command (stderr folded into stdout) and returns its exit code and output:
// the one way the CLI tests drive the built graincal.
#include <sys/wait.h>

#include <cstdio>
#include <map>
#include <sstream>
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

// KEY=value pairs of the first output line that starts with "MARKER " (the engines' decks
// print e.g. `GRAINCAL_GMAX G_Pa=… p_Pa=…`; GRAINCAL_GMAX_MODE is another marker).
inline std::map<std::string, double> parse_marker_line(const std::string& out, const std::string& marker) {
  std::map<std::string, double> v;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(marker + " ", 0) != 0) continue;
    std::istringstream words(line.substr(marker.size() + 1));
    std::string w;
    while (words >> w) {
      const auto eq = w.find('=');
      if (eq != std::string::npos) v[w.substr(0, eq)] = std::stod(w.substr(eq + 1));
    }
    break;
  }
  return v;
}

}  // namespace graincal::testing
