#pragma once
// AtomicReplacement: the file-system half of a store write transaction. The store is
// never written in place: a writer copies it (or starts empty) into a temporary file in
// the same directory, writes there, and commit() fsyncs the copy, renames it over the
// original and fsyncs the directory. rename(2) within one file system is atomic, so a
// reader -- or a process killed at any instant -- sees either the old store or the new
// one, never a mixture.
//
// Writers of one directory are serialised by flock(2) on the directory itself (released
// by the kernel when a writer dies, so a SIGKILL cannot leave a stale lock). While the
// lock is held, every `NAME.tmp.*` beside the store is a leftover of a killed writer and
// is removed.
#include <filesystem>
#include <string>

namespace graincal::store {

class AtomicReplacement {
 public:
  // Takes the directory lock, removes leftovers, and makes the temporary file: a byte
  // copy of `target` when it exists, else an empty file.
  explicit AtomicReplacement(std::filesystem::path target);
  ~AtomicReplacement();  // not committed: removes the temporary file; target untouched
  AtomicReplacement(const AtomicReplacement&) = delete;
  AtomicReplacement& operator=(const AtomicReplacement&) = delete;

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& temporary() const { return temporary_; }
  bool target_existed() const { return target_existed_; }

  // Call once the temporary file is closed by its writer. Steps are separate so the
  // atomicity tests can stop the process between them.
  void sync_temporary();    // fsync(2) the temporary file's bytes
  void rename_over();       // rename(2) it over the target
  void sync_directory();    // fsync(2) the directory so the rename itself is durable
  bool committed() const { return renamed_; }

 private:
  std::filesystem::path target_;
  std::filesystem::path temporary_;
  int directory_fd_ = -1;
  bool target_existed_ = false;
  bool renamed_ = false;
};

// The prefix of the temporary files of `target` ("store.h5" -> "store.h5.tmp.").
std::string temporary_prefix(const std::filesystem::path& target);

}  // namespace graincal::store
