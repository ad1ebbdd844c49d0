#pragma once
// Files that take long to make (a bank of several fitted scans) made once per ctest run and shared by
// the test processes that need them.
//
// ctest runs every test of a gtest executable in its own process, so a SetUpTestSuite that adds
// three scans to a bank adds them again for every test. With $SKINBANK_TEST_FIXTURES set (ctest
// sets it for the end-to-end tests, and a setup test empties the folder at the start of each run,
// see tests/cli/CMakeLists.txt), the first process to ask for a fixture makes it under a file lock
// and the others wait for it; each then copies it into its own folder, so a test may change its
// copy. Without the variable (a test binary run by hand) the fixture is made in place, as before.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tests/common/test_data.h"
#ifdef SKINBANK_EXE  // tests of the command
#include "tests/common/run_skinbank.h"
#endif

namespace skinbank::testing {

//! Fills `into` (an empty folder, absent when this is called) with the fixture's files; returns
//! false on failure (after reporting it with a gtest ADD_FAILURE or ASSERT).
using FixtureMaker = std::function<bool(const std::filesystem::path& into)>;

//! Makes fixture `name` with `make`, or takes the copy this ctest run already made, and copies its
//! files into `dest` (created if missing). Returns false if making it failed.
inline bool shared_fixture(const std::string& name, const std::filesystem::path& dest,
                           const FixtureMaker& make) {
  namespace fs = std::filesystem;
  const char* root_env = std::getenv("SKINBANK_TEST_FIXTURES");
  if (root_env == nullptr || *root_env == '\0') {
    fs::create_directories(dest);
    return make(dest);
  }
  const fs::path root = root_env;
  fs::create_directories(root);
  const fs::path ready = root / name;
  const fs::path lock_path = root / (name + ".lock");
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(lock_path.string() + ": " + std::strerror(errno));
  while (::flock(fd, LOCK_EX) != 0)
    if (errno != EINTR) throw std::runtime_error(lock_path.string() + ": " + std::strerror(errno));
  bool ok = true;
  if (!fs::exists(ready)) {
    // Made beside the final name and renamed, so a maker that fails or dies leaves nothing behind
    // that the next process could take for finished.
    const fs::path partial = root / (name + ".making." + std::to_string(::getpid()));
    fs::remove_all(partial);
    fs::create_directories(partial);
    ok = make(partial);
    if (ok)
      fs::rename(partial, ready);
    else
      fs::remove_all(partial);
  }
  ::flock(fd, LOCK_UN);
  ::close(fd);
  if (!ok) return false;
  fs::create_directories(dest);
  fs::copy(ready, dest, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  return true;
}

#ifdef SKINBANK_EXE
//! Adds each (shared data file, "<id> [more add options]") to `bank` with `skinbank add`; false
//! (with the command's output as a test failure) at the first that fails.
inline bool add_scans(const std::filesystem::path& bank,
                      const std::vector<std::pair<std::string, std::string>>& scans) {
  for (const auto& [file, id_and_options] : scans) {
    const Outcome r = run("add " + q(bank) + " " + q(data_path(file)) + " --id " + id_and_options);
    if (r.code != 0) {
      ADD_FAILURE() << "skinbank add " << file << " --id " << id_and_options << " exited " << r.code << ":\n"
                    << r.out;
      return false;
    }
  }
  return true;
}
#endif

}  // namespace skinbank::testing
