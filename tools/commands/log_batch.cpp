#include "tools/commands/log_batch.hpp"

#include <new>
#include <ostream>
#include <string>

namespace graincal::cli {

int run_log_batch(const std::vector<std::string>& paths, const ReadOptions& options, const LogAction& action,
                  std::ostream& errors) {
  std::size_t rejected = 0;
  for (const std::string& path : paths) {
    try {
      const ApparatusLog log = read_apparatus_log(path, options);
      action(log);
    } catch (const LogReadError& e) {
      errors << e.what() << "\n";
      ++rejected;
    } catch (const std::bad_alloc&) {  // "std::bad_alloc" alone says nothing to the user
      errors << path << ":0:0: out of memory while reading or processing the log; expected a log that fits in memory\n";
      ++rejected;
    } catch (const std::exception& e) {
      // A message that already names the file is not prefixed with it a second time.
      std::string what = e.what();
      if (what.rfind(path + ": ", 0) == 0) what.erase(0, path.size() + 2);
      errors << path << ":0:0: " << what << "\n";
      ++rejected;
    }
  }
  if (rejected > 0) errors << rejected << " of " << paths.size() << " files rejected\n";
  return rejected > 0 ? 1 : 0;
}

}  // namespace graincal::cli
