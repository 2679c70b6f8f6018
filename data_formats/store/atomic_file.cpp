#include "data_formats/store/atomic_file.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <system_error>
#include <vector>

#include "data_formats/store/store_error.hpp"

namespace graincal::store {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const fs::path& file, const std::string& what, int error) {
  throw StoreError(file.string() + ": " + what + ": " + std::strerror(error));
}

}  // namespace

std::string temporary_prefix(const fs::path& target) {
  return target.filename().string() + ".tmp.";
}

fs::path resolve_store_target(const fs::path& path) {
  fs::path resolved = path;
  std::error_code ec;
  for (int hops = 0; fs::is_symlink(resolved, ec); ++hops) {
    if (hops == 40) throw StoreError(path.string() + ": too many levels of symbolic links");
    const fs::path next = fs::read_symlink(resolved, ec);
    if (ec) throw StoreError(path.string() + ": cannot read the symbolic link: " + ec.message());
    resolved = next.is_absolute() ? next : resolved.parent_path() / next;
  }
  // Canonical folders: writers reaching one store through different links then lock the
  // same folder.
  fs::path canonical = fs::weakly_canonical(resolved, ec);
  return ec ? resolved : canonical;
}

std::vector<fs::path> temporaries_of(const fs::path& target) {
  fs::path directory = target.parent_path();
  if (directory.empty()) directory = ".";
  const std::string prefix = temporary_prefix(target);
  std::vector<fs::path> found;
  std::error_code ignored;
  for (const auto& entry : fs::directory_iterator(directory, ignored))
    if (entry.path().filename().string().rfind(prefix, 0) == 0) found.push_back(entry.path());
  return found;
}

AtomicReplacement::AtomicReplacement(const fs::path& target) : target_(resolve_store_target(target)) {
  lock_directory();
  remove_leftovers();
  make_temporary();
  copy_target();
}

void AtomicReplacement::give_up(const std::string& message) {
  std::error_code ignored;
  if (!temporary_.empty()) fs::remove(temporary_, ignored);
  temporary_.clear();
  ::close(directory_fd_);
  directory_fd_ = -1;
  throw StoreError(message);
}

void AtomicReplacement::lock_directory() {
  fs::path directory = target_.parent_path();
  if (directory.empty()) directory = ".";
  directory_fd_ = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (directory_fd_ < 0) fail(directory, "cannot open the store's directory", errno);
  if (::flock(directory_fd_, LOCK_EX) != 0)
    give_up(directory.string() + ": cannot lock the store's directory: " + std::strerror(errno));
}

// We hold the writers' lock: any temporary beside the store belongs to a dead writer.
void AtomicReplacement::remove_leftovers() {
  for (const fs::path& leftover : temporaries_of(target_)) {
    std::error_code ec;
    if (fs::remove(leftover, ec)) removed_.push_back(leftover);
  }
}

void AtomicReplacement::make_temporary() {
  std::string pattern = (target_.parent_path() / (temporary_prefix(target_) + "XXXXXX")).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  int fd = ::mkstemp(name.data());
  if (fd < 0) give_up(target_.parent_path().string() + ": cannot create a temporary store file: " + std::strerror(errno));
  // mkstemp makes the file 0600; the store keeps its own permissions, a new one gets the
  // usual 0666 less the umask.
  struct stat existing {};
  if (::stat(target_.c_str(), &existing) == 0) {
    ::fchmod(fd, existing.st_mode & 07777);
  } else {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    ::fchmod(fd, 0666 & ~mask);
  }
  ::close(fd);
  temporary_ = name.data();
}

void AtomicReplacement::copy_target() {
  std::error_code ec;
  target_existed_ = fs::exists(target_, ec);
  if (!target_existed_) return;
  fs::copy_file(target_, temporary_, fs::copy_options::overwrite_existing, ec);
  if (ec)
    give_up(target_.string() + ": cannot copy the store to " + temporary_.string() + ": " + ec.message());
}

AtomicReplacement::~AtomicReplacement() {
  if (!renamed_ && !temporary_.empty()) {
    std::error_code ignored;
    fs::remove(temporary_, ignored);
  }
  if (directory_fd_ >= 0) ::close(directory_fd_);  // releases the lock
}

void AtomicReplacement::sync_temporary() {
  int fd = ::open(temporary_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(temporary_, "cannot reopen the temporary store to sync it", errno);
  if (::fsync(fd) != 0) {
    int error = errno;
    ::close(fd);
    fail(temporary_, "fsync failed", error);
  }
  ::close(fd);
}

void AtomicReplacement::rename_over() {
  if (std::rename(temporary_.c_str(), target_.c_str()) != 0)
    fail(target_, "cannot rename " + temporary_.string() + " over the store", errno);
  renamed_ = true;
}

void AtomicReplacement::sync_directory() {
  if (::fsync(directory_fd_) != 0) fail(target_.parent_path(), "fsync of the directory failed", errno);
}

}  // namespace graincal::store
