#pragma once
// Internal to skinbank_store: the single-writer lock of a bank, an exclusive flock(2) on a sidecar
// file "<bank>.lock" that holds the writer's pid (so the refusal can say who holds it). Readers never
// take it. flock locks die with the process, so a SIGKILLed writer never leaves the bank locked; the
// sidecar file is removed by a writer that finishes normally and reused (pid overwritten) otherwise.
#include <filesystem>

namespace skinbank::store::detail {

class WriterLock {
 public:
  //! Takes the lock of the bank at `bank` without waiting.
  //! \throw StoreError "bank <path> is locked by pid N" when another open file description holds it
  //!        (another process, or another writer in this one), or when the lock file cannot be made.
  static WriterLock acquire(const std::filesystem::path& bank);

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
  std::filesystem::path lock_path_;
};

}  // namespace skinbank::store::detail
