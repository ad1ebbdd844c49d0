#pragma once
// Internal to skinbank_store: the single-writer lock of a bank. Two locks, both taken without waiting:
//  - an exclusive flock(2) on a sidecar file "<bank>.lock" beside the bank's resolved path (symbolic
//    links followed), which holds the writer's pid (so the refusal can say who holds it) and also
//    excludes writers of a bank that does not exist yet;
//  - an exclusive open-file-description lock (fcntl F_OFD_SETLK) on the bank file itself, so that every
//    name of the file (a hard link, a bind mount) shares one lock. HDF5's own file locking uses flock,
//    which does not interact with these locks.
// Readers never take either. Both die with the process, so a SIGKILLed writer never leaves the bank
// locked; the sidecar file is removed by a writer that finishes normally and reused (pid overwritten)
// otherwise.
#include <filesystem>

namespace skinbank::store::detail {

class WriterLock {
 public:
  //! Takes the lock of the bank at `bank` without waiting.
  //! \throw StoreError "bank <path> is locked by pid N" when another open file description holds it
  //!        (another process, or another writer in this one), or when the lock file cannot be made.
  static WriterLock acquire(const std::filesystem::path& bank);

  //! The sidecar lock file of `bank`: "<resolved bank path>.lock".
  static std::filesystem::path lock_file_of(const std::filesystem::path& bank);

  //! Takes the lock of the bank file itself when it was not taken yet (the bank did not exist at
  //! acquire(), and was created since). 	hrow StoreError as acquire().
  void lock_bank_file(const std::filesystem::path& bank);

  WriterLock() = default;
  ~WriterLock();
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;
  WriterLock(WriterLock&& o) noexcept;
  WriterLock& operator=(WriterLock&& o) noexcept;

  bool held() const { return fd_ >= 0; }
  const std::filesystem::path& lock_path() const { return lock_path_; }

 private:
  void release() noexcept;
  int fd_ = -1;
  int file_fd_ = -1;  // the bank file, holding its OFD lock
  std::filesystem::path lock_path_;
};

}  // namespace skinbank::store::detail
