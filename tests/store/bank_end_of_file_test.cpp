// The bank's file is never cut below the end of allocation that its superblock on disk records
// (docs/bank-format.md, "Crash safety"). HDF5 ends each flush with ftruncate to its end of
// allocation (EOA) and only then writes the superblock with that EOA, so a cut below the EOA on
// disk leaves, until the superblock write, a file that HDF5 refuses to open ("truncated file")
// should the writer be killed in between. That window is two system calls wide, too narrow for a
// kill to find reliably; here every ftruncate of this process is intercepted and checked against
// the superblock on disk at that moment.
#include <dlfcn.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/types.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "store/bank.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace {

struct Cut {
  std::uint64_t length;
  std::uint64_t stored_eoa;
};
std::vector<Cut> g_cuts;  // every ftruncate of an HDF5 file (superblock version 2 or 3)

//! The end-of-file address of the superblock (version 2/3) at the start of fd, 0 if it has none.
std::uint64_t stored_end_of_allocation(int fd) {
  unsigned char sb[48];
  if (::pread(fd, sb, sizeof sb, 0) != static_cast<ssize_t>(sizeof sb)) return 0;
  if (std::memcmp(sb, "\x89HDF\r\n\x1a\n", 8) != 0 || (sb[8] != 2 && sb[8] != 3) || sb[9] != 8) return 0;
  std::uint64_t eoa = 0;
  for (int i = 7; i >= 0; --i) eoa = (eoa << 8) | sb[28 + i];  // little endian, after base and extension
  return eoa;
}

}  // namespace

//! Interposes libc's ftruncate for HDF5 (the executable's definition is found first).
extern "C" int ftruncate(int fd, off_t length) {
  using Real = int (*)(int, off_t);
  static const Real real = reinterpret_cast<Real>(::dlsym(RTLD_NEXT, "ftruncate"));
  if (const std::uint64_t eoa = stored_end_of_allocation(fd); eoa > 0)
    g_cuts.push_back({static_cast<std::uint64_t>(length), eoa});
  return real(fd, length);
}

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

TEST(BankEndOfFile, NoFlushCutsTheFileBelowTheEndOfAllocationOnDisk) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  g_cuts.clear();
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, make_subject("first", 100000, 100000, 1));
    add_subject(bank, make_subject("second", 50000, 60000, 2));
    // Replacing and removing the last subject free the space at the end of the file.
    add_subject(bank, make_subject("second", 40000, 30000, 3), /*replace=*/true);
    bank.remove("second");
    // A writer dropped without commit.
    { SubjectWriter dropped = bank.begin_subject(make_subject("dropped", 1000, 1000, 4).header, false); }
    add_subject(bank, make_subject("third", 30000, 30000, 5));
  }
  {
    Bank bank = Bank::open(path, OpenMode::ReadWrite);
    bank.remove("third");
  }
  // Every commit flushes twice, every open for writing and remove once, and so does every close.
  EXPECT_GE(g_cuts.size(), 10u) << "HDF5 no longer truncates through ftruncate; this test sees nothing";
  for (std::size_t i = 0; i < g_cuts.size(); ++i)
    EXPECT_GE(g_cuts[i].length, g_cuts[i].stored_eoa)
        << "cut " << i << " of " << g_cuts.size() << " made the file " << g_cuts[i].length
        << " bytes long while its superblock on disk said " << g_cuts[i].stored_eoa;
  // Closed, the file ends where its superblock says: no preallocated slack is left behind.
  const int fd = ::open(path.c_str(), O_RDONLY);
  ASSERT_GE(fd, 0);
  EXPECT_EQ(stored_end_of_allocation(fd), std::filesystem::file_size(path));
  ::close(fd);
  Bank reader = Bank::open(path, OpenMode::ReadOnly);
  EXPECT_EQ(reader.list(), std::vector<std::string>{"first"});
}

}  // namespace
}  // namespace skinbank::store
