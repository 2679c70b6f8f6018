// graincal store verify STORE.h5
// Checks a store without writing to it: every log is read through HDF5's Fletcher32
// checksums and compared with its content hash, every result document and array is read
// through its checksum or text hash, and the leftovers of killed writers beside the store
// are listed. Exits 1 when anything is damaged, naming each damaged log; 0 otherwise.
#include <iostream>
#include <memory>
#include <string>

#include "data_formats/store/atomic_file.hpp"
#include "data_formats/store/store.hpp"
#include "tools/commands/command.hpp"

namespace graincal::cli {

namespace {

void print_log(const std::string& store, const store::LogCheck& check) {
  std::cout << store << ": " << check.entry.source_name << " (/logs/" << check.entry.sha256 << "): ";
  if (!check.problem.empty())
    std::cout << "DAMAGED: " << check.problem << "\n";
  else if (!check.hashed)
    std::cout << "readable; no content_sha256 (stored by an older GrainCal), so not compared with one\n";
  else
    std::cout << "ok\n";
}

// A leftover is harmless (the store beside it is whole) but takes space until the next write.
void print_leftovers(const std::string& store) {
  for (const auto& leftover : store::temporaries_of(store::resolve_store_target(store)))
    std::cout << store << ": " << leftover.string()
              << " is left over from an interrupted write (the store is not affected; the next write removes it)\n";
}

int run_verify(const std::string& path) {
  try {
    const store::VerifyReport report = store::Store::open(path).verify();
    for (const auto& check : report.logs) print_log(path, check);
    for (const auto& problem : report.other_problems) std::cout << path << ": " << problem << "\n";
    print_leftovers(path);
    std::cout << path << ": " << report.damaged_logs() << " of " << report.logs.size() << " logs damaged, "
              << report.other_problems.size() << " other objects damaged\n";
    return report.ok() ? 0 : 1;
  } catch (const std::exception& e) {  // not a store, or too damaged to open
    std::cerr << "store verify: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace

Action configure_store(CLI::App& app) {
  app.require_subcommand(1);
  auto path = std::make_shared<std::string>();
  CLI::App* verify = app.add_subcommand(
      "verify", "Check every log and result of a store against its checksums and hashes; exit 1 naming each damaged one");
  verify->add_option("store", *path, "the HDF5 store")->required();
  return [verify, path] { return verify->parsed() ? run_verify(*path) : 2; };
}

}  // namespace graincal::cli
