// graincal import LOG... --store STORE.h5 [log options]
// Reads apparatus logs and adds them to the HDF5 store in ONE atomic transaction: the
// store is copied, written and renamed over the old one, so an interrupted import leaves
// the previous store as it was. Logs already in the store (same file bytes, by SHA-256,
// and same metadata) are reported and not stored again; the same bytes with other metadata
// are rejected, naming each key and both values (a log is its bytes and its metadata).
// A rejected file is reported and the others go on. A store that fails its checksums is
// not written to; leftovers of a killed import are removed and reported.
#include <signal.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "data_formats/store/store.hpp"
#include "lib/version.hpp"
#include "tools/commands/command.hpp"
#include "tools/commands/log_batch.hpp"
#include "tools/commands/log_options.hpp"

namespace graincal::cli {

namespace {

struct ImportOptions {
  std::vector<std::string> logs;
  std::string store;
};

// Fault injection for the atomicity tests (hidden): GRAINCAL_STORE_KILL_AT=STEP[:N]
// makes the process SIGKILL itself at the N-th (default first) occurrence of a store
// write step (see TransactionOptions::on_step).
store::TransactionOptions transaction_options() {
  store::TransactionOptions options;
  const char* spec = std::getenv("GRAINCAL_STORE_KILL_AT");
  if (!spec || !*spec) return options;
  std::string text(spec);
  int occurrence = 1;
  if (auto colon = text.find(':'); colon != std::string::npos) {
    occurrence = std::atoi(text.c_str() + colon + 1);
    text.resize(colon);
  }
  auto seen = std::make_shared<int>(0);
  options.on_step = [text, occurrence, seen](std::string_view point) {
    if (point == text && ++*seen == occurrence) ::raise(SIGKILL);
  };
  return options;
}

void report_removed_leftovers(const std::string& store, const store::StoreTransaction& transaction) {
  for (const auto& leftover : transaction.removed_leftovers())
    std::cerr << store << ": removed " << leftover.string() << ", left over from an interrupted write\n";
}

int run_import(const ImportOptions& options, const LogOptions& log_options) {
  const ReadOptions read_options = log_options.read_options();
  store::StoreTransaction transaction(options.store, transaction_options());
  report_removed_leftovers(options.store, transaction);
  std::size_t imported = 0, duplicates = 0;
  const int status = run_log_batch(
      options.logs, read_options,
      [&](const ApparatusLog& log) {
        const std::string where = "/logs/" + log.source_sha256;
        if (transaction.put_log(log, graincal::version())) {
          ++imported;
          std::cout << log.source_path << ": imported as " << where << " (" << to_string(log.test)
                    << ", " << log.rows() << " rows"
                    << (log.specimen.empty() ? "" : ", specimen " + log.specimen) << ")\n";
        } else {
          ++duplicates;
          std::cout << log.source_path << ": already in store as " << where
                    << " (same bytes and metadata; the stored copy is kept)\n";
        }
      },
      std::cerr);
  const std::size_t in_store = transaction.list_logs().size();
  transaction.commit();
  std::cout << options.store << ": " << imported << " imported, " << duplicates
            << " already in store, " << options.logs.size() - imported - duplicates
            << " rejected; " << in_store << " logs in store\n";
  return status;
}

}  // namespace

Action configure_import(CLI::App& sub) {
  auto options = std::make_shared<ImportOptions>();
  sub.add_option("logs", options->logs, "apparatus logs to import")->required();
  sub.add_option("--store", options->store, "HDF5 store to add them to (created if missing)")->required();
  auto log_options = add_log_options(sub);
  return [options, log_options] { return run_import(*options, *log_options); };
}

}  // namespace graincal::cli
