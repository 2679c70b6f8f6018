#include "data_formats/text/atomic_write.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <vector>

namespace graincal::formats {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const fs::path& file, const std::string& what, int error) {
  throw WriteError(file.string() + ": " + what + ": " + std::strerror(error));
}

fs::path folder_of(const fs::path& file) {
  return file.parent_path().empty() ? fs::path(".") : file.parent_path();
}

// write(2) until every byte is out: it may write less than asked (a signal, a pipe).
void write_all(int fd, std::string_view bytes, const fs::path& target) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(target, "cannot write", errno);
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

bool written_in_place(const fs::path& path) {
  std::error_code ec;
  const fs::file_status s = fs::symlink_status(path, ec);
  return fs::exists(s) && !fs::is_regular_file(s);
}

void write_in_place(const fs::path& path, std::string_view bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
  if (fd < 0) fail(path, "cannot open for writing", errno);
  try {
    write_all(fd, bytes, path);
  } catch (...) {
    ::close(fd);
    throw;
  }
  if (::close(fd) != 0) fail(path, "cannot write", errno);
}

// The rename is only durable once the folder's entry is on disk. A file system that cannot
// sync a folder (EINVAL) has nothing more to offer; the file itself is already in place.
void sync_folder(const fs::path& folder, const fs::path& target) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) fail(target, "cannot open its folder to sync the rename", errno);
  const int rc = ::fsync(fd);
  const int error = errno;
  ::close(fd);
  if (rc != 0 && error != EINVAL) fail(target, "cannot sync its folder after the rename", error);
}

}  // namespace

PendingFile::PendingFile(fs::path target) : target_(std::move(target)) {
  const std::string pattern = (folder_of(target_) / (target_.filename().string() + ".tmp.XXXXXX")).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  fd_ = ::mkostemp(name.data(), O_CLOEXEC);  // not inherited by gnuplot's shell
  if (fd_ < 0) fail(target_, "cannot create a temporary file in " + folder_of(target_).string(), errno);
  temporary_ = name.data();
  // mkstemp makes the file 0600; an output gets the usual 0666 less the umask.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(fd_, 0666 & ~mask);
}

PendingFile::~PendingFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temporary_.c_str());
}

void PendingFile::write(std::string_view bytes) { write_all(fd_, bytes, target_); }

void PendingFile::commit() {
  // A full disk may only show at fsync or close (delayed allocation, NFS): both are checked.
  if (::fsync(fd_) != 0) fail(target_, "cannot write (fsync)", errno);
  const int rc = ::close(fd_);
  fd_ = -1;
  if (rc != 0) fail(target_, "cannot write (close)", errno);
  if (std::rename(temporary_.c_str(), target_.c_str()) != 0)
    fail(target_, "cannot rename " + temporary_.string() + " over it", errno);
  committed_ = true;
  sync_folder(folder_of(target_), target_);
}

void write_file_atomically(const fs::path& path, std::string_view bytes) {
  if (written_in_place(path)) return write_in_place(path, bytes);
  PendingFile file(path);
  file.write(bytes);
  file.commit();
}

OutputFile::OutputFile(fs::path path) : path_(std::move(path)), unwinding_at_open_(std::uncaught_exceptions()) {}

OutputFile::~OutputFile() noexcept(false) {
  if (std::uncaught_exceptions() > unwinding_at_open_) return;
  write_file_atomically(path_, text_.str());
}

}  // namespace graincal::formats
