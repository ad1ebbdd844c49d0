// Crash safety of the bank (docs/bank-format.md, "Crash safety"): a failed or killed writer never
// changes what readers see, and the next writer cleans up after it.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include "store/bank.h"
#include "tests/common/fork_process.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

//! Links in /staging of a closed bank, read with plain HDF5.
hsize_t staging_links(const std::filesystem::path& path) {
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);
  H5Pclose(fapl);
  EXPECT_GE(file, 0);
  H5G_info_t info{};
  EXPECT_GE(H5Gget_info_by_name(file, "/staging", &info, H5P_DEFAULT), 0);
  H5Fclose(file);
  return info.nlinks;
}

using skinbank::testing::file_bytes;

struct SimulatedFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

TEST(BankCrash, ExceptionBetweenAppendsLeavesTheBankAsItWas) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto earlier = make_subject("earlier", 150000, 200000, 1);
  const auto failing = make_subject("failing", 300000, 400000, 2);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, earlier);
    int appends = 0;
    EXPECT_THROW(
        {
          SubjectWriter writer = bank.begin_subject(failing.header, false);
          append_all(writer, failing, [&] {
            if (++appends == 6) throw SimulatedFailure("scan reader failed");
          });
        },
        SimulatedFailure);
    EXPECT_EQ(bank.list(), std::vector<std::string>{"earlier"});
    EXPECT_FALSE(bank.contains("failing"));
    expect_subject_identical(bank, earlier);
  }
  EXPECT_EQ(staging_links(path), 0u) << "the dropped writer removed its staging group";
  {
    Bank bank = Bank::open(path, OpenMode::ReadOnly);
    EXPECT_EQ(bank.list(), std::vector<std::string>{"earlier"});
    expect_subject_identical(bank, earlier);
  }
  // The same id can be written afterwards.
  Bank bank = Bank::open(path, OpenMode::ReadWrite);
  add_subject(bank, failing);
  expect_subject_identical(bank, failing);
}

TEST(BankCrash, FailedReplaceKeepsTheOldSubject) {
  TempDir dir;
  const auto old_subject = make_subject("igea", 100000, 100000, 1);
  auto replacement = make_subject("igea", 100000, 100000, 2);
  Bank bank = Bank::create(dir / "bank.h5", small_template());
  add_subject(bank, old_subject);
  {
    SubjectWriter writer = bank.begin_subject(replacement.header, /*replace=*/true);
    append_all(writer, replacement, [] {});
    SubjectInfo wrong = replacement.info();
    wrong.mapped_count += 1;
    EXPECT_THROW(writer.commit(wrong), StoreError);
  }
  expect_subject_identical(bank, old_subject);
}

//! Forks a writer that adds `subject` to the bank at path, reporting each append on a pipe and
//! waiting before commit (unless commit_too). The parent SIGKILLs it after `kill_after` reports
//! (or right after the commit started, plus delay), then returns.
void kill_writer_after(const std::filesystem::path& path, const SyntheticSubject& subject, int kill_after,
                       bool commit_too, std::chrono::microseconds delay = {}, bool replace = false) {
  int progress[2], hold[2];
  ASSERT_EQ(::pipe(progress), 0);
  ASSERT_EQ(::pipe(hold), 0);
  const pid_t child = skinbank::testing::fork_process();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(progress[0]);
    ::close(hold[1]);
    char c = 'a';
    try {
      Bank bank = Bank::open(path, OpenMode::ReadWrite);
      SubjectWriter writer = bank.begin_subject(subject.header, replace);
      if (::write(progress[1], &c, 1) != 1) ::_exit(2);
      append_all(writer, subject, [&] {
        if (::write(progress[1], &c, 1) != 1) ::_exit(2);
      });
      c = 'c';
      if (::write(progress[1], &c, 1) != 1) ::_exit(2);
      if (commit_too) {
        writer.commit(subject.info());
        c = 'd';
        if (::write(progress[1], &c, 1) != 1) ::_exit(2);
      }
      if (::read(hold[0], &c, 1) < 0) ::_exit(3);  // blocks until killed
    } catch (const std::exception& e) {
      const std::string message = std::string("writer: ") + e.what() + "\n";
      if (::write(STDERR_FILENO, message.data(), message.size()) < 0) ::_exit(4);
      ::_exit(1);
    } catch (...) {
      ::_exit(1);
    }
    ::_exit(0);
  }
  ::close(progress[1]);
  ::close(hold[0]);
  int seen = 0;
  char c = 0;
  while (::read(progress[0], &c, 1) == 1) {
    if (commit_too ? c == 'c' : ++seen > kill_after || c == 'c') break;
  }
  ASSERT_NE(c, 0) << "the writer died before it was killed";
  if (delay.count() > 0) std::this_thread::sleep_for(delay);
  ::kill(child, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the writer ended before the kill";
  ::close(progress[0]);
  ::close(hold[1]);
}

TEST(BankCrash, SigkillWhileAppendingLeavesEarlierSubjectsIntact) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto earlier = make_subject("earlier", 200000, 300000, 1);
  const auto other = make_subject("other", 1000, 1000, 3);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, earlier);
    add_subject(bank, other);
  }
  const auto killed = make_subject("killed", 250000, 400000, 2);
  const std::string before = file_bytes(path);
  // 0: right after begin_subject; 1, 4, 9: among the skin appends; 14: among the faces; 1000: all
  // appended, commit not called.
  for (int kill_after : {0, 1, 4, 9, 14, 1000}) {
    SCOPED_TRACE("killed after " + std::to_string(kill_after) + " appends");
    kill_writer_after(path, killed, kill_after, false);
    // Metadata stayed in the killed writer's cache and its chunks went past the old end of file:
    // no byte of the bank as it was has changed, except the superblock (48 bytes for version 2),
    // whose write-access flag HDF5 sets when it opens a file for writing (ignored by HDF5 for
    // superblock version 2; docs/bank-format.md).
    const std::string after = file_bytes(path);
    ASSERT_GE(after.size(), before.size());
    constexpr std::size_t kSuperblockBytes = 48;
    std::size_t differing = 0, first_difference = before.size();
    for (std::size_t i = kSuperblockBytes; i < before.size(); ++i)
      if (after[i] != before[i]) {
        first_difference = std::min(first_difference, i);
        ++differing;
      }
    EXPECT_EQ(differing, 0u) << "the killed writer changed existing bytes, the first at offset "
                             << first_difference << " of " << before.size();
    {
      Bank reader = Bank::open(path, OpenMode::ReadOnly);
      EXPECT_EQ(reader.list(), (std::vector<std::string>{"earlier", "other"}));
      expect_subject_identical(reader, earlier);
      expect_subject_identical(reader, other);
    }
  }
  // The next writer gets the lock (flock died with the process), cleans /staging and can add.
  {
    Bank bank = Bank::open(path, OpenMode::ReadWrite);
    add_subject(bank, killed);
    expect_subject_identical(bank, killed);
    expect_subject_identical(bank, earlier);
  }
  EXPECT_EQ(staging_links(path), 0u);
}

TEST(BankCrash, SigkillDuringCommitLeavesOldOrNewNeverHalf) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto earlier = make_subject("earlier", 100000, 100000, 1);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, earlier);
  }
  const auto killed = make_subject("killed", 150000, 150000, 2);
  int committed = 0;
  for (int delay_us : {0, 1000, 10000, 40000, 100000, 250000, 600000}) {
    SCOPED_TRACE("killed " + std::to_string(delay_us) + " us into commit");
    kill_writer_after(path, killed, 0, true, std::chrono::microseconds(delay_us));
    Bank reader = Bank::open(path, OpenMode::ReadOnly);
    expect_subject_identical(reader, earlier);
    if (reader.contains("killed")) {
      ++committed;
      expect_subject_identical(reader, killed);
      break;  // a later round would hit "already exists"
    }
  }
  std::cout << "commit completed before the kill in " << committed << " of the rounds\n";
}

//! Microseconds from the end of the appends to the end of commit, for one unkilled writer of
//! `subject` into a copy of the bank at path (so the kill points below can span the commit).
std::int64_t commit_duration_us(const std::filesystem::path& path, const SyntheticSubject& subject,
                                bool replace) {
  const auto copy = path.parent_path() / "timing.h5";
  std::filesystem::copy_file(path, copy, std::filesystem::copy_options::overwrite_existing);
  Bank bank = Bank::open(copy, OpenMode::ReadWrite);
  SubjectWriter writer = bank.begin_subject(subject.header, replace);
  append_all(writer, subject, [] {});
  const auto start = std::chrono::steady_clock::now();
  writer.commit(subject.info());
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - start)
      .count();
}

//! Kills a writer of `incoming` (a new subject, or with replace the new version of "target") at 30
//! points spread over its commit, each time in a fresh copy of a bank holding "earlier" and
//! "target". After every kill readers see the old bank or the new one, whole, and the next writer
//! opens the bank, cleans up and adds a subject.
void kill_anywhere_in_commit(bool replace) {
  TempDir dir;
  const auto original = dir / "original.h5";
  const auto earlier = make_subject("earlier", 100000, 100000, 1);
  const auto target = make_subject("target", 60000, 60000, 4);
  {
    Bank bank = Bank::create(original, small_template());
    add_subject(bank, earlier);
    add_subject(bank, target);  // last, so a replace frees the space at the end of the file
  }
  const auto incoming = make_subject(replace ? "target" : "incoming", 150000, 150000, 2);
  const auto next = make_subject("next", 20000, 20000, 3);
  const std::int64_t commit_us = commit_duration_us(original, incoming, replace);
  constexpr int kRounds = 30;
  int committed = 0;
  for (int round = 0; round < kRounds; ++round) {
    // Kill points spread evenly over 3 commit durations (a forked child commits more slowly).
    const std::int64_t delay_us = commit_us * 3 * round / kRounds;
    SCOPED_TRACE("killed " + std::to_string(delay_us) + " us into a commit of " + std::to_string(commit_us) +
                 " us");
    const auto path = dir / ("bank" + std::to_string(round) + ".h5");
    std::filesystem::copy_file(original, path);
    kill_writer_after(path, incoming, 0, true, std::chrono::microseconds(delay_us), replace);
    bool done = false;
    {
      Bank reader = Bank::open(path, OpenMode::ReadOnly);
      expect_subject_identical(reader, earlier);
      if (replace) {
        done = reader.info("target").vertex_count == incoming.info().vertex_count;
        expect_subject_identical(reader, done ? incoming : target);
      } else {
        done = reader.contains("incoming");
        if (done) expect_subject_identical(reader, incoming);
        expect_subject_identical(reader, target);
      }
      committed += done;
    }
    {
      Bank writer = Bank::open(path, OpenMode::ReadWrite);
      add_subject(writer, next);
    }
    Bank reader = Bank::open(path, OpenMode::ReadOnly);
    std::vector<std::string> expected{"earlier", "next", "target"};
    if (done && !replace) expected = {"earlier", "incoming", "next", "target"};
    EXPECT_EQ(reader.list(), expected);
    expect_subject_identical(reader, earlier);
    expect_subject_identical(reader, next);
    expect_subject_identical(reader, done && replace ? incoming : target);
    EXPECT_EQ(staging_links(path), 0u);
    std::filesystem::remove(path);
  }
  std::cout << "commit of " << commit_us << " us completed before the kill in " << committed << " of "
            << kRounds << " rounds\n";
}

TEST(BankCrash, AWriterKilledAnywhereInACommitLeavesABankTheNextWriterCanAddTo) {
  kill_anywhere_in_commit(/*replace=*/false);
}

TEST(BankCrash, AWriterKilledAnywhereInAReplacingCommitLeavesOldOrNewAndAWritableBank) {
  kill_anywhere_in_commit(/*replace=*/true);
}

//! Runs f on the closed bank's file opened read-write with plain HDF5 (to fake what a crash leaves).
template <class F>
void with_raw_file(const std::filesystem::path& path, F&& f) {
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl);
  H5Pclose(fapl);
  ASSERT_GE(file, 0);
  f(file);
  H5Fclose(file);
}

TEST(BankCrash, OpeningForWriteRemovesStagingLeftovers) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto kept = make_subject("kept", 1000, 1000, 1);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, kept);
  }
  with_raw_file(path, [](hid_t file) {
    // What a writer killed after commit's first flush leaves: a complete-looking staged subject.
    hid_t g = H5Gcreate2(file, "/staging/ghost.4242", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    const hsize_t dims[1] = {10};
    hid_t space = H5Screate_simple(1, dims, nullptr);
    hid_t ds = H5Dcreate2(g, "faces", H5T_STD_U32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dclose(ds);
    H5Sclose(space);
    H5Gclose(g);
  });
  EXPECT_EQ(staging_links(path), 1u);
  {
    Bank reader = Bank::open(path, OpenMode::ReadOnly);
    EXPECT_EQ(reader.list(), std::vector<std::string>{"kept"}) << "readers ignore /staging";
    EXPECT_FALSE(reader.contains("ghost"));
  }
  { Bank writer = Bank::open(path, OpenMode::ReadWrite); }
  EXPECT_EQ(staging_links(path), 0u);
  Bank reader = Bank::open(path, OpenMode::ReadOnly);
  expect_subject_identical(reader, kept);
}

TEST(BankCrash, OpeningForWriteRestoresASubjectMovedAsideByATornReplace) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto igea = make_subject("igea", 70000, 50000, 1);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, igea);
  }
  with_raw_file(path, [](hid_t file) {
    ASSERT_GE(H5Lmove(file, "/subjects/igea", file, "/staging/igea.99.old", H5P_DEFAULT, H5P_DEFAULT), 0);
  });
  EXPECT_FALSE(Bank::open(path, OpenMode::ReadOnly).contains("igea"));
  { Bank writer = Bank::open(path, OpenMode::ReadWrite); }
  EXPECT_EQ(staging_links(path), 0u);
  Bank reader = Bank::open(path, OpenMode::ReadOnly);
  expect_subject_identical(reader, igea);
}

TEST(BankCrash, ReaderSeesCommittedSubjectsWhileAWriterStreams) {
  TempDir dir;
  const auto path = dir / "bank.h5";
  const auto earlier = make_subject("earlier", 100000, 100000, 1);
  {
    Bank bank = Bank::create(path, small_template());
    add_subject(bank, earlier);
  }
  const auto streaming = make_subject("streaming", 300000, 300000, 2);
  int progress[2], hold[2];
  ASSERT_EQ(::pipe(progress), 0);
  ASSERT_EQ(::pipe(hold), 0);
  const pid_t child = skinbank::testing::fork_process();
  ASSERT_GE(child, 0);
  if (child == 0) {
    char c = 'a';
    try {
      Bank bank = Bank::open(path, OpenMode::ReadWrite);
      SubjectWriter writer = bank.begin_subject(streaming.header, false);
      int n = 0;
      append_all(writer, streaming, [&] {
        if (++n == 5 && (::write(progress[1], &c, 1) != 1 || ::read(hold[0], &c, 1) != 1)) ::_exit(2);
      });
      writer.commit(streaming.info());
      if (::write(progress[1], &c, 1) != 1) ::_exit(2);
    } catch (...) {
      ::_exit(1);
    }
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(progress[0], &c, 1), 1);
  {
    // The writer is in the middle of the subject (and holds the file open for writing).
    Bank reader = Bank::open(path, OpenMode::ReadOnly);
    EXPECT_EQ(reader.list(), std::vector<std::string>{"earlier"});
    expect_subject_identical(reader, earlier);
  }
  ASSERT_EQ(::write(hold[1], &c, 1), 1);
  ASSERT_EQ(::read(progress[0], &c, 1), 1);
  int status = -1;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  Bank reader = Bank::open(path, OpenMode::ReadOnly);
  EXPECT_EQ(reader.list(), (std::vector<std::string>{"earlier", "streaming"}));
  expect_subject_identical(reader, streaming);
  for (int fd : {progress[0], progress[1], hold[0], hold[1]}) ::close(fd);
}

}  // namespace
}  // namespace skinbank::store
