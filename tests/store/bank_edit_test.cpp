// Subject management in the store (store/bank.h): remove, rename, copy and link subjects of another
// bank, compact. Each does what it says, refuses what it must, and a writer SIGKILLed at many points
// of each leaves a bank that opens, verifies, holds the other subjects byte for byte and the edited
// one before or after the edit, never half of it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <thread>

#include "store/bank.h"
#include "store/verify.h"
#include "tests/common/fork_process.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;
using Clock = std::chrono::steady_clock;

SyntheticSubject with_id(SyntheticSubject s, const std::string& id) {
  s.header.info.id = id;
  return s;
}

void expect_verified(const std::filesystem::path& path) {
  const VerifyReport r = verify_bank(path);
  for (const auto& p : r.problems) ADD_FAILURE() << format_problem(p);
}

//! Runs op in a forked child and SIGKILLs it `delay` after the child started it. Returns whether op
//! had finished before the kill.
bool kill_during(const std::function<void()>& op, std::chrono::microseconds delay) {
  int report[2];
  EXPECT_EQ(::pipe(report), 0);
  const pid_t child = skinbank::testing::fork_process();
  if (child == 0) {
    ::close(report[0]);
    char c = 's';
    if (::write(report[1], &c, 1) != 1) ::_exit(2);
    try {
      op();
    } catch (const std::exception& e) {
      const std::string message = std::string("child: ") + e.what() + "\n";
      if (::write(STDERR_FILENO, message.data(), message.size()) < 0) ::_exit(4);
      ::_exit(1);
    }
    c = 'd';
    if (::write(report[1], &c, 1) != 1) ::_exit(2);
    ::pause();  // until killed
    ::_exit(0);
  }
  ::close(report[1]);
  char c = 0;
  EXPECT_EQ(::read(report[0], &c, 1), 1);
  std::this_thread::sleep_for(delay);
  ::kill(child, SIGKILL);
  int status = 0;
  EXPECT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the child failed before the kill";
  bool done = false;
  while (::read(report[0], &c, 1) == 1) done = done || c == 'd';
  ::close(report[0]);
  return done;
}

//! Microseconds op takes on a copy of `original`.
std::int64_t duration_us(const std::filesystem::path& original,
                         const std::function<void(const std::filesystem::path&)>& op) {
  const auto copy = original.parent_path() / "timing.h5";
  std::filesystem::copy_file(original, copy, std::filesystem::copy_options::overwrite_existing);
  const auto start = Clock::now();
  op(copy);
  const auto us = std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - start).count();
  std::filesystem::remove(copy);
  return std::max<std::int64_t>(us, 1000);
}

class BankEdit : public ::testing::Test {
 protected:
  void SetUp() override {
    Bank bank = Bank::create(original_, matching_template());
    add_subject(bank, earlier_);
    add_subject(bank, target_);
    Bank second = Bank::create(other_, matching_template());
    add_subject(second, incoming_);
  }

  //! Kills op (run on a fresh copy of the bank, path given) at `rounds` points spread over eight
  //! times its duration in this process (a forked child, opening the bank first, takes longer); after each
  //! kill, check(path, finished) and then the bank must take a new subject and verify.
  void kill_anywhere(const std::function<void(const std::filesystem::path&)>& op,
                     const std::function<void(const std::filesystem::path&, bool)>& check, int rounds = 16) {
    const std::int64_t us = duration_us(original_, op);
    int finished = 0;
    for (int round = 0; round < rounds; ++round) {
      const std::int64_t delay = us * 8 * round / rounds;
      SCOPED_TRACE("killed " + std::to_string(delay) + " us into an edit of " + std::to_string(us) + " us");
      const auto path = dir_ / ("bank" + std::to_string(round) + ".h5");
      std::filesystem::copy_file(original_, path);
      const bool done = kill_during([&] { op(path); }, std::chrono::microseconds(delay));
      finished += done;
      {
        Bank reader = Bank::open(path, OpenMode::ReadOnly);
        expect_subject_identical(reader, earlier_);
      }
      expect_verified(path);
      check(path, done);
      {
        Bank writer = Bank::open(path, OpenMode::ReadWrite);
        add_subject(writer, next_);
      }
      expect_verified(path);
      std::filesystem::remove(path);
    }
    std::cout << "edit of " << us << " us finished before the kill in " << finished << " of " << rounds
              << " rounds\n";
  }

  TempDir dir_;
  std::filesystem::path original_ = dir_ / "original.h5";
  std::filesystem::path other_ = dir_ / "other.h5";
  SyntheticSubject earlier_ = make_subject("earlier", 100000, 100000, 1);
  SyntheticSubject target_ = make_subject("target", 60000, 60000, 4);
  SyntheticSubject incoming_ = make_subject("incoming", 80000, 90000, 7);
  SyntheticSubject next_ = make_subject("next", 20000, 20000, 3);
};

TEST_F(BankEdit, RenameMovesTheSubjectAndItsIdAttribute) {
  {
    Bank bank = Bank::open(original_, OpenMode::ReadWrite);
    bank.rename("target", "renamed");
    EXPECT_EQ(bank.list(), (std::vector<std::string>{"earlier", "renamed"}));
    expect_subject_identical(bank, with_id(target_, "renamed"));
    EXPECT_NE(store_error_of([&] { bank.rename("absent", "x"); }).find("'absent' not found"),
              std::string::npos);
    EXPECT_NE(store_error_of([&] { bank.rename("renamed", "earlier"); }).find("'earlier' already exists"),
              std::string::npos);
    EXPECT_NE(store_error_of([&] { bank.rename("renamed", "bad/id"); }).find("invalid subject id"),
              std::string::npos);
  }
  expect_verified(original_);
}

TEST_F(BankEdit, CopyBringsTheSubjectInByteForByteAndRefusesConflictsAndOtherTemplates) {
  {
    Bank bank = Bank::open(original_, OpenMode::ReadWrite);
    const Bank other = Bank::open(other_, OpenMode::ReadOnly);
    bank.copy_subject(other, "incoming");
    EXPECT_EQ(bank.list(), (std::vector<std::string>{"earlier", "incoming", "target"}));
    expect_subject_identical(bank, incoming_);
    EXPECT_FALSE(bank.link_of("incoming").has_value());
    EXPECT_NE(store_error_of([&] { bank.copy_subject(other, "incoming"); }).find("already exists"),
              std::string::npos);
    EXPECT_NE(store_error_of([&] { bank.copy_subject(other, "absent"); }).find("not found"),
              std::string::npos);
  }
  expect_verified(original_);
  const auto foreign = dir_ / "foreign.h5";
  {
    TemplateRecord t = matching_template();
    t.mesh.vertices[0].x += 1;
    Bank b = Bank::create(foreign, t);
    add_subject(b, with_id(incoming_, "stranger"));
  }
  Bank bank = Bank::open(original_, OpenMode::ReadWrite);
  const std::string refused =
      store_error_of([&] { bank.copy_subject(Bank::open(foreign, OpenMode::ReadOnly), "stranger"); });
  EXPECT_NE(refused.find("another template"), std::string::npos) << refused;
  EXPECT_FALSE(bank.contains("stranger"));
}

TEST_F(BankEdit, LinkReadsTheOtherBanksSubjectAndAMissingTargetIsNamed) {
  {
    Bank bank = Bank::open(original_, OpenMode::ReadWrite);
    bank.link_subject(Bank::open(other_, OpenMode::ReadOnly), "incoming");
    const std::optional<SubjectLink> link = bank.link_of("incoming");
    ASSERT_TRUE(link.has_value());
    EXPECT_EQ(link->file, "other.h5") << "stored relative to the bank's folder";
    expect_subject_identical(bank, incoming_);
    // Through a writer the target is only read: it stays writable by its own writer. It grows past
    // the bank's size, so the bank's own size must not bound the linked subject's chunks.
    Bank other_writer = Bank::open(other_, OpenMode::ReadWrite);
    add_subject(other_writer, make_subject("big", 400000, 400000, 9));
    ASSERT_GT(std::filesystem::file_size(other_), std::filesystem::file_size(original_));
  }
  expect_verified(original_);
  {
    // Both moved together: the relative link still holds.
    const auto moved = dir_ / "moved";
    std::filesystem::create_directories(moved);
    std::filesystem::copy_file(original_, moved / "original.h5");
    std::filesystem::copy_file(other_, moved / "other.h5");
    expect_verified(moved / "original.h5");
    Bank bank = Bank::open(moved / "original.h5", OpenMode::ReadOnly);
    expect_subject_identical(bank, incoming_);
  }
  std::filesystem::remove(other_);
  Bank bank = Bank::open(original_, OpenMode::ReadOnly);
  expect_subject_identical(bank, earlier_);
  const std::string missing = store_error_of([&] { bank.open_subject("incoming"); });
  EXPECT_NE(missing.find("is a link into " + other_.string() + ", which does not exist"), std::string::npos)
      << missing;
  const VerifyReport r = verify_bank(original_);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(format_problem(r.problems[0]).find(other_.string() + ", which does not exist"), std::string::npos)
      << format_problem(r.problems[0]);
}

TEST_F(BankEdit, CompactGivesBackTheSpaceOfRemovedSubjectsAndKeepsEveryByteAndLink) {
  {
    Bank bank = Bank::open(original_, OpenMode::ReadWrite);
    bank.link_subject(Bank::open(other_, OpenMode::ReadOnly), "incoming");
    bank.remove("earlier");
    add_subject(bank, with_id(earlier_, "again"));
    add_subject(bank, target_, /*replace=*/true);
  }
  const auto before = std::filesystem::file_size(original_);
  const CompactResult r = Bank::compact(original_);
  EXPECT_EQ(r.subjects, 3u);
  EXPECT_EQ(r.linked, 1u);
  EXPECT_EQ(r.bytes_before, before);
  EXPECT_EQ(r.bytes_after, std::filesystem::file_size(original_));
  // The removed subject's space was reused by the next add of that session; the replaced one's was not.
  EXPECT_LT(r.bytes_after, before * 4 / 5) << "the replaced subject's space is given back";
  expect_verified(original_);
  Bank bank = Bank::open(original_, OpenMode::ReadOnly);
  EXPECT_EQ(bank.list(), (std::vector<std::string>{"again", "incoming", "target"}));
  expect_subject_identical(bank, with_id(earlier_, "again"));
  expect_subject_identical(bank, target_);
  expect_subject_identical(bank, incoming_);
  EXPECT_TRUE(bank.link_of("incoming").has_value());
  for (const auto& entry : std::filesystem::directory_iterator(dir_.path()))
    EXPECT_EQ(entry.path().string().find(".compacting."), std::string::npos) << entry.path();
}

TEST_F(BankEdit, RemoveKilledAnywhereLeavesTheSubjectOrNothing) {
  kill_anywhere([](const std::filesystem::path& p) { Bank::open(p, OpenMode::ReadWrite).remove("target"); },
                [&](const std::filesystem::path& p, bool done) {
                  Bank reader = Bank::open(p, OpenMode::ReadOnly);
                  if (reader.contains("target")) {
                    expect_subject_identical(reader, target_);
                  } else {
                    EXPECT_EQ(reader.list(), std::vector<std::string>{"earlier"});
                  }
                  if (done) {
                    EXPECT_FALSE(reader.contains("target"));
                  }
                });
}

TEST_F(BankEdit, RenameKilledAnywhereLeavesTheOldOrTheNewNameOrBothWhole) {
  int both = 0;
  kill_anywhere(
      [](const std::filesystem::path& p) { Bank::open(p, OpenMode::ReadWrite).rename("target", "renamed"); },
      [&](const std::filesystem::path& p, bool done) {
        {
          Bank reader = Bank::open(p, OpenMode::ReadOnly);
          ASSERT_TRUE(reader.contains("target") || reader.contains("renamed"));
          if (reader.contains("target")) expect_subject_identical(reader, target_);
          if (reader.contains("renamed")) expect_subject_identical(reader, with_id(target_, "renamed"));
          if (done) {
            EXPECT_EQ(reader.list(), (std::vector<std::string>{"earlier", "renamed"}));
          }
          if (!reader.contains("target") || !reader.contains("renamed")) return;
        }
        // Killed between linking the new id and removing the old: renaming again finishes it.
        ++both;
        Bank::open(p, OpenMode::ReadWrite).rename("target", "renamed");
        Bank reader = Bank::open(p, OpenMode::ReadOnly);
        EXPECT_EQ(reader.list(), (std::vector<std::string>{"earlier", "renamed"}));
        expect_subject_identical(reader, with_id(target_, "renamed"));
      },
      24);
  std::cout << "killed with both ids present in " << both << " rounds\n";
}

TEST_F(BankEdit, CopyAndLinkKilledAnywhereLeaveTheSubjectWholeOrAbsent) {
  for (const bool copy : {true, false}) {
    SCOPED_TRACE(copy ? "copy" : "link");
    kill_anywhere(
        [&](const std::filesystem::path& p) {
          Bank bank = Bank::open(p, OpenMode::ReadWrite);
          const Bank other = Bank::open(other_, OpenMode::ReadOnly);
          if (copy)
            bank.copy_subject(other, "incoming");
          else
            bank.link_subject(other, "incoming");
        },
        [&](const std::filesystem::path& p, bool done) {
          Bank reader = Bank::open(p, OpenMode::ReadOnly);
          expect_subject_identical(reader, target_);
          if (reader.contains("incoming")) {
            expect_subject_identical(reader, incoming_);
          }
          if (done) {
            EXPECT_TRUE(reader.contains("incoming"));
          }
        },
        12);
  }
}

TEST_F(BankEdit, CompactKilledAnywhereLeavesTheOldOrTheNewFileWhole) {
  {
    Bank bank = Bank::open(original_, OpenMode::ReadWrite);
    add_subject(bank, target_, /*replace=*/true);
  }
  const auto before = std::filesystem::file_size(original_);
  kill_anywhere([](const std::filesystem::path& p) { Bank::compact(p); },
                [&](const std::filesystem::path& p, bool done) {
                  {
                    Bank reader = Bank::open(p, OpenMode::ReadOnly);
                    EXPECT_EQ(reader.list(), (std::vector<std::string>{"earlier", "target"}));
                    expect_subject_identical(reader, target_);
                  }
                  if (done) {
                    EXPECT_LT(std::filesystem::file_size(p), before);
                  }
                  // A leftover of the killed compact is removed by the next one.
                  Bank::compact(p);
                  for (const auto& entry : std::filesystem::directory_iterator(p.parent_path()))
                    EXPECT_EQ(entry.path().string().find(".compacting."), std::string::npos) << entry.path();
                });
}

}  // namespace
}  // namespace skinbank::store
