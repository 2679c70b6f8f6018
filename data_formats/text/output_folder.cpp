#include "data_formats/text/output_folder.hpp"

#include <map>
#include <system_error>

#include "data_formats/text/atomic_write.hpp"

namespace graincal::formats {
namespace fs = std::filesystem;

namespace {

// The outermost ancestor of `folder` (itself included) that does not exist yet.
fs::path outermost_missing(const fs::path& folder) {
  fs::path missing;
  std::error_code ec;
  for (fs::path p = folder; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    missing = p;
    if (p == p.parent_path()) break;
  }
  return missing;
}

}  // namespace

OutputFolder::OutputFolder(fs::path folder) : folder_(std::move(folder)), first_made_(outermost_missing(folder_)) {
  std::error_code ec;
  fs::create_directories(folder_, ec);
  if (ec) throw WriteError(folder_.string() + ": cannot create the folder: " + ec.message());
}

OutputFolder::~OutputFolder() {
  if (first_made_.empty()) return;
  // fs::remove takes only an empty folder: anything written keeps it, and its parents.
  std::error_code ec;
  for (fs::path p = folder_; fs::remove(p, ec) && p != first_made_; p = p.parent_path()) {
  }
}

std::string clashing_output_names(const std::vector<std::string>& inputs, const fs::path& folder,
                                  const std::string& suffix) {
  std::map<std::string, const std::string*> first_with;
  for (const std::string& input : inputs) {
    const std::string name = fs::path(input).stem().string();
    const auto [it, fresh] = first_with.emplace(name, &input);
    if (!fresh)
      return *it->second + " and " + input + " would both write " + (folder / (name + suffix)).string() +
             " (outputs are named after the log's file name): rename one, or run them with separate --out folders";
  }
  return "";
}

}  // namespace graincal::formats
