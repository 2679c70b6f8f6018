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
// is removed (and listed, so the command can say so).
//
// A store path that is a symbolic link is resolved first: the copy, the lock and the
// rename are those of the link's target, so the link stays a link and the real store
// gets the write (renaming over the link would replace it with a file and leave the
// store it points at untouched).
#include <filesystem>
#include <string>
#include <vector>

namespace graincal::store {

class AtomicReplacement {
 public:
  // Takes the directory lock, removes leftovers, and makes the temporary file: a byte
  // copy of `target` when it exists, else an empty file.
  // `target` may be a symbolic link (see resolve_store_target).
  explicit AtomicReplacement(const std::filesystem::path& target);
  ~AtomicReplacement();  // not committed: removes the temporary file; target untouched
  AtomicReplacement(const AtomicReplacement&) = delete;
  AtomicReplacement& operator=(const AtomicReplacement&) = delete;

  const std::filesystem::path& target() const { return target_; }  // resolved
  const std::filesystem::path& temporary() const { return temporary_; }
  bool target_existed() const { return target_existed_; }
  // The leftovers of killed writers that the constructor removed.
  const std::vector<std::filesystem::path>& removed_leftovers() const { return removed_; }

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
  std::vector<std::filesystem::path> removed_;
  void lock_directory();
  void remove_leftovers();
  void make_temporary();
  void copy_target();
  [[noreturn]] void give_up(const std::string& message);
};

// The prefix of the temporary files of `target` ("store.h5" -> "store.h5.tmp.").
std::string temporary_prefix(const std::filesystem::path& target);

// The file a write to `path` must replace: symbolic links followed (also a dangling one,
// whose target a new store is created at), the rest made absolute and canonical.
std::filesystem::path resolve_store_target(const std::filesystem::path& path);

// The temporaries beside the (resolved) store: while no writer holds the lock, each is
// the leftover of one that was killed. Reading them takes no lock, so a running writer's
// own copy is listed too.
std::vector<std::filesystem::path> temporaries_of(const std::filesystem::path& target);

}  // namespace graincal::store
