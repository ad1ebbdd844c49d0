#pragma once
// Where tests find the shared real meshes, and a temporary folder per test.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

namespace skinbank::testing {

//! $SKINBANK_DATA if set, else the configured ../shared/data.
inline std::filesystem::path data_dir() {
  if (const char* env = std::getenv("SKINBANK_DATA"); env && *env) return env;
  return SKINBANK_DEFAULT_DATA;
}
inline std::filesystem::path data_path(const std::string& name) {
  auto p = data_dir() / name;
  if (!std::filesystem::exists(p)) ADD_FAILURE() << "missing shared data file " << p;
  return p;
}

//! The whole file as bytes ("" when it cannot be read).
inline std::string file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

//! A fresh directory under the system temp folder, removed when the object goes away.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("skinbank-test-" + std::to_string(rd()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

}  // namespace skinbank::testing
