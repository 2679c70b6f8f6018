#pragma once
// The one way GrainCal's commands write an output file. A file is replaced, never written in
// place: its bytes go to a temporary file in the target's folder ("NAME.tmp.XXXXXX", so the
// rename stays on one file system), the temporary is fsync'ed and renamed over the target,
// and the folder is fsync'ed. A full disk or a killed process therefore leaves the old file
// or none, never an empty or truncated one, and a failure is an error that names the file
// and the OS's reason (WriteError), with the temporary removed.
//
// A target that is a link or not a regular file (/dev/stdout, /dev/null, a FIFO) is written
// in place, through it: renaming over it would replace the link or the device node itself.
//
// data_formats/store/atomic_file.hpp is the store's version of the same steps; it copies the
// old bytes first (the HDF5 store is edited, not rewritten) and locks the folder, which a
// file written whole needs neither of, and its errors speak of the store.
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

namespace graincal::formats {

// "PATH: what failed: OS reason".
class WriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// `bytes` become the whole content of `path`.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

// For a writer that is another program (gnuplot): a temporary file beside `target` for it to
// fill by name; commit() syncs it and renames it over the target. Destroyed uncommitted (the
// writer failed), it removes the temporary and the target is untouched.
class PendingFile {
 public:
  explicit PendingFile(std::filesystem::path target);
  ~PendingFile();
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& temporary() const { return temporary_; }
  void write(std::string_view bytes);  // appends to the temporary
  void commit();

 private:
  std::filesystem::path target_, temporary_;
  int fd_ = -1;
  bool committed_ = false;
};

// Text that a writer streams into and that is written (write_file_atomically) when it goes
// out of scope, for writers that end by returning (data_formats/params/engine_decks.cpp).
// If an exception is unwinding the writer, nothing is written: a deck cut short by an error
// must not replace a whole one. The destructor throws WriteError when the write fails, so a
// writer that returns normally has written its file.
class OutputFile {
 public:
  explicit OutputFile(std::filesystem::path path);
  ~OutputFile() noexcept(false);
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  operator std::ostream&() { return text_; }
  // As a stream's `if (!out)`: text kept in memory is always taken; the write that can fail
  // comes at the end, and throws.
  bool operator!() const { return text_.fail(); }
  template <class T>
  std::ostream& operator<<(const T& value) {
    return text_ << value;
  }

 private:
  std::filesystem::path path_;
  std::ostringstream text_;
  int unwinding_at_open_;
};

}  // namespace graincal::formats
