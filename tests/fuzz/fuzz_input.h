#pragma once
// The readers under test take file names, so each fuzz input is written to a per-process scratch
// file (in /dev/shm when it exists, so the disk is not worn) with the extension that picks the format.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace skinbank::fuzz {

inline std::filesystem::path scratch_file(const char* extension) {
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::is_directory("/dev/shm", ec)
                                        ? std::filesystem::path("/dev/shm")
                                        : std::filesystem::temp_directory_path();
  return dir / ("skinbank-fuzz-" + std::to_string(::getpid()) + extension);
}

//! Writes the input to path; aborts (a harness bug, not a finding) if that fails.
inline void write_input(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
    std::perror(path.c_str());
    std::abort();
  }
}

}  // namespace skinbank::fuzz
