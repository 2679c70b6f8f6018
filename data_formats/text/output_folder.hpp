#pragma once
// Where a command's outputs go (--out DIR).
//  - OutputFolder makes the folder when it is missing and removes what it made again if the
//    command wrote nothing into it, so a run that fails before its first output leaves no
//    empty folder behind.
//  - clashing_output_names: outputs are named after their input's file name without its
//    extension ("a/test.csv" -> "DIR/test.fit.json"), so two inputs with one name would
//    overwrite each other's results; the commands refuse such a list before doing anything.
#include <filesystem>
#include <string>
#include <vector>

namespace graincal::formats {

class OutputFolder {
 public:
  explicit OutputFolder(std::filesystem::path folder);  // throws WriteError
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;
  const std::filesystem::path& path() const { return folder_; }

 private:
  std::filesystem::path folder_;
  std::filesystem::path first_made_;  // the outermost folder made here; empty: it existed
};

// "" when every input has its own name in `folder`; else a message naming the first two
// inputs that share one and the output they would both write (`suffix`, e.g. ".fit.json").
std::string clashing_output_names(const std::vector<std::string>& inputs, const std::filesystem::path& folder,
                                  const std::string& suffix);

}  // namespace graincal::formats
