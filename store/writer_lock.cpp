#include "store/detail/writer_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>
#include <thread>
#include <utility>

#include "core/errors.h"

namespace skinbank::store::detail {

namespace {

std::string errno_text() { return std::strerror(errno); }

//! The pid written by the holder, or 0 when the file is (still) empty or unreadable. The holder
//! writes its pid right after it got the lock, so an empty file is retried briefly.
long read_holder_pid(int fd) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    char buf[32] = {};
    ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
    if (n > 0) {
      char* end = nullptr;
      long pid = std::strtol(buf, &end, 10);
      if (end != buf && pid > 0) return pid;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return 0;
}

//! The bank's own file opened and locked with an exclusive open-file-description lock, or -1 when
//! there is no regular file to lock (it does not exist yet, or opening it for writing will fail and
//! say why) or its file system has no such locks. OFD locks belong to the open file description, so HDF5's
//! own descriptors of the same file neither release nor conflict with it, and every name of the file (hard
//! links) meets the same lock.
int lock_bank_inode(const std::filesystem::path& bank) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(bank.c_str(), O_RDWR | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) return -1;
    struct stat opened {};
    if (::fstat(fd, &opened) != 0 || !S_ISREG(opened.st_mode)) {
      ::close(fd);
      return -1;
    }
    struct flock whole {};
    whole.l_type = F_WRLCK;
    whole.l_whence = SEEK_SET;
    if (::fcntl(fd, F_OFD_SETLK, &whole) != 0) {
      const int err = errno;
      ::close(fd);
      if (err == EAGAIN || err == EACCES)
        throw StoreError("bank " + bank.string() +
                         " is locked by another writer, which opened it under another name (a hard or "
                         "symbolic link to the same file)");
      // A file system without open-file-description locks (some network or FUSE ones): the sidecar
      // lock alone, as for a bank that does not exist yet.
      return -1;
    }
    // The file may have been replaced under its name in the meantime (compact renames a new file over
    // the bank): the lock must be on the file the name now holds.
    struct stat by_name {};
    if (::stat(bank.c_str(), &by_name) == 0 && by_name.st_dev == opened.st_dev &&
        by_name.st_ino == opened.st_ino)
      return fd;
    ::close(fd);
  }
  throw StoreError("bank " + bank.string() + ": cannot lock it: it keeps being replaced");
}

}  // namespace

std::filesystem::path WriterLock::lock_file_of(const std::filesystem::path& bank) {
  // Beside the file the name resolves to, so that every path to one bank (a symbolic link to it, a
  // link to its folder) meets one lock file; the name as given when it is the file itself.
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(bank, ec);
  if (ec) return bank.string() + ".lock";
  const std::filesystem::path real = std::filesystem::weakly_canonical(absolute, ec);
  if (ec || real == absolute.lexically_normal()) return bank.string() + ".lock";
  return real.string() + ".lock";
}

void WriterLock::lock_bank_file(const std::filesystem::path& bank) {
  if (file_fd_ < 0) file_fd_ = lock_bank_inode(bank);
}

WriterLock WriterLock::acquire(const std::filesystem::path& bank) {
  const std::filesystem::path lock_path = lock_file_of(bank);
  // A releasing writer unlinks the lock file while still holding it; whoever opened that file in the
  // meantime finds it unlinked after getting the lock and starts over with a fresh file.
  for (int attempt = 0; attempt < 100; ++attempt) {
    // Never through a symbolic link, nor into a file with other names: the lock file is truncated
    // and written, and must not be some other file that a link points to.
    int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0644);
    if (fd < 0 && errno == ELOOP)
      throw StoreError(lock_path.string() + ": the lock file of bank " + bank.string() +
                       " is a symbolic link; refusing to write through it (remove it)");
    if (fd < 0)
      throw StoreError("bank " + bank.string() + ": cannot create lock file " + lock_path.string() + ": " +
                       errno_text());
    struct stat opened {};
    if (::fstat(fd, &opened) != 0 || !S_ISREG(opened.st_mode) || opened.st_nlink > 1) {
      ::close(fd);
      throw StoreError(lock_path.string() + ": the lock file of bank " + bank.string() +
                       " is not a plain file of its own (a device, FIFO or hard link); refusing to write it "
                       "(remove it)");
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err == EWOULDBLOCK) {
        const long pid = read_holder_pid(fd);
        ::close(fd);
        throw StoreError("bank " + bank.string() + " is locked by " +
                         (pid > 0 ? "pid " + std::to_string(pid) : std::string("another process")) +
                         " (another writer has it open; lock file " + lock_path.string() + ")");
      }
      ::close(fd);
      throw StoreError("bank " + bank.string() + ": cannot lock " + lock_path.string() + ": " +
                       std::strerror(err));
    }
    struct stat by_fd {
    }, by_name{};
    if (::fstat(fd, &by_fd) != 0 || ::lstat(lock_path.c_str(), &by_name) != 0 ||
        by_fd.st_ino != by_name.st_ino || by_name.st_nlink != 1 || by_fd.st_dev != by_name.st_dev) {
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) != 0 ||
        ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
      const std::string why = errno_text();
      ::close(fd);
      throw StoreError("bank " + bank.string() + ": cannot write lock file " + lock_path.string() + ": " +
                       why);
    }
    WriterLock lock;
    lock.fd_ = fd;
    lock.lock_path_ = lock_path;
    lock.lock_bank_file(bank);  // after the sidecar: a holder of it is named by its pid first
    return lock;
  }
  throw StoreError("bank " + bank.string() + ": cannot lock " + lock_path.string() +
                   ": it keeps being replaced");
}

WriterLock::~WriterLock() { release(); }

WriterLock::WriterLock(WriterLock&& o) noexcept
    : fd_(std::exchange(o.fd_, -1)),
      file_fd_(std::exchange(o.file_fd_, -1)),
      lock_path_(std::move(o.lock_path_)) {}

WriterLock& WriterLock::operator=(WriterLock&& o) noexcept {
  if (this != &o) {
    release();
    fd_ = std::exchange(o.fd_, -1);
    file_fd_ = std::exchange(o.file_fd_, -1);
    lock_path_ = std::move(o.lock_path_);
  }
  return *this;
}

void WriterLock::release() noexcept {
  if (file_fd_ >= 0) ::close(std::exchange(file_fd_, -1));
  if (fd_ < 0) return;
  ::unlink(lock_path_.c_str());  // while still locked: see acquire()
  ::close(fd_);
  fd_ = -1;
}

}  // namespace skinbank::store::detail
