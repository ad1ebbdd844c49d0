#pragma once
// Structure-aware bank fuzzing: the input is not a file but a list of edits applied through HDF5 to
// the seed bank (seed_bank.h), so every mutated bank is a valid HDF5 file with valid checksums and
// only the checks of values, counts and structure can catch what the edits did.
#include <hdf5.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "tests/fuzz/fuzz_input.h"
#include "tests/fuzz/seed_bank.h"

namespace skinbank::fuzz {

//! The seed bank's bytes, written once per process with the bank writer.
inline const std::string& seed_bank_bytes() {
  static const std::string bytes = [] {
    const std::filesystem::path path = scratch_file("-seed.h5");
    std::filesystem::remove(path);
    write_seed_bank(path);
    std::ifstream in(path, std::ios::binary);
    std::string b((std::istreambuf_iterator<char>(in)), {});
    std::filesystem::remove(path);
    std::filesystem::remove(path.string() + ".lock");
    return b;
  }();
  return bytes;
}

//! Reads the fuzz input front to back; past its end every read gives zeros.
class InputBytes {
 public:
  InputBytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool done() const { return at_ >= size_; }
  std::uint8_t u8() { return at_ < size_ ? data_[at_++] : 0; }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t(u8()) << (8 * i);
    return v;
  }
  std::string bytes(std::size_t n) {
    std::string s;
    for (std::size_t i = 0; i < n && !done(); ++i) s += char(u8());
    return s;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_, at_ = 0;
};

//! Writes the seed bank to path and opens it for editing (HDF5 errors silenced).
inline hid_t open_seed_copy(const std::filesystem::path& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::string& seed = seed_bank_bytes();
  write_input(path, reinterpret_cast<const std::uint8_t*>(seed.data()), seed.size());
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl);
  H5Pclose(fapl);
  if (file < 0) std::abort();  // the seed bank must open: a harness bug, not a finding
  return file;
}

}  // namespace skinbank::fuzz
