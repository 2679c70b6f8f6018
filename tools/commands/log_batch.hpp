#pragma once
// Runs one action over many apparatus logs: each is read with the same ReadOptions; a
// rejected file prints its one-line message (FILE:LINE:COLUMN: ...) to `errors` and the
// batch goes on; at the end "N of M files rejected" is printed when N > 0.
// Returns 0 when every file went through, 1 otherwise.
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "data_formats/log/log_reader.hpp"

namespace graincal::cli {

// The action may itself throw LogReadError (e.g. require_radii) or std::exception:
// either counts the file as rejected.
using LogAction = std::function<void(const ApparatusLog& log)>;

int run_log_batch(const std::vector<std::string>& paths, const ReadOptions& options,
                  const LogAction& action, std::ostream& errors);

}  // namespace graincal::cli
