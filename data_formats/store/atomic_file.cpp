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

AtomicReplacement::AtomicReplacement(fs::path target) : target_(std::move(target)) {
  fs::path directory = target_.parent_path();
  if (directory.empty()) directory = ".";
  directory_fd_ = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (directory_fd_ < 0) fail(directory, "cannot open the store's directory", errno);
  if (::flock(directory_fd_, LOCK_EX) != 0) {
    int error = errno;
    ::close(directory_fd_);
    fail(directory, "cannot lock the store's directory", error);
  }

  // We hold the writers' lock: any temporary beside the store belongs to a dead writer.
  const std::string prefix = temporary_prefix(target_);
  std::error_code ignored;
  for (const auto& entry : fs::directory_iterator(directory, ignored))
    if (entry.path().filename().string().rfind(prefix, 0) == 0) fs::remove(entry.path(), ignored);

  std::string pattern = (directory / (prefix + "XXXXXX")).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  int fd = ::mkstemp(name.data());
  if (fd < 0) {
    int error = errno;
    ::close(directory_fd_);
    fail(directory, "cannot create a temporary store file", error);
  }
  // mkstemp makes the file 0600; a new store gets the usual 0666 less the umask.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(fd, 0666 & ~mask);
  ::close(fd);
  temporary_ = name.data();

  std::error_code ec;
  target_existed_ = fs::exists(target_, ec);
  if (target_existed_) {
    fs::copy_file(target_, temporary_, fs::copy_options::overwrite_existing, ec);
    if (ec) {
      fs::remove(temporary_, ignored);
      ::close(directory_fd_);
      throw StoreError(target_.string() + ": cannot copy the store to " + temporary_.string() +
                       ": " + ec.message());
    }
  }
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
