#pragma once
// Files being written under a temporary name ("<output>.partial", a bank under construction) that
// must not outlive an interrupted process: a writer registers its temporary file for as long as it
// exists, and a SIGINT/SIGTERM handler removes every registered file before the process ends.
#include <filesystem>

namespace skinbank::stream {

//! Registers one temporary file for its lifetime (not copyable). Paths longer than PATH_MAX, or
//! beyond the registry's 64 slots, are not registered (they are then only removed by their writer).
class PartialFile {
 public:
  explicit PartialFile(const std::filesystem::path& path);
  ~PartialFile();
  PartialFile(const PartialFile&) = delete;
  PartialFile& operator=(const PartialFile&) = delete;

 private:
  int slot_ = -1;
};

//! Unlinks every registered file. Async-signal-safe (atomics and unlink only).
void remove_partial_files() noexcept;

//! Installs the process's handlers: SIGINT and SIGTERM remove the registered files and then end the
//! process as the signal would have; SIGXFSZ is ignored, so a write beyond `ulimit -f` fails with
//! EFBIG ("File too large") and is reported like any other write error.
void install_interrupt_cleanup();

}  // namespace skinbank::stream
