// The bank under the command line, on real scans: `skinbank add` killed
// with SIGKILL anywhere in its run (plain and --replace), stopped by a full disk, or racing a second
// writer and readers never damages the bank; flipped bytes are found by `verify`, which names the
// subject and dataset, and make the commands that read them fail cleanly.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>
#include <chrono>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "store/bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/stored_chunks.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;
using Clock = std::chrono::steady_clock;

using testing::file_bytes;
void put_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

//! Everything stored of one subject, read through the store API.
struct Snapshot {
  store::SubjectInfo info;
  std::vector<Vec3f> base;
  std::vector<SkinTuple> skin;
  std::vector<std::uint32_t> unmapped_index;
  std::vector<Vec3f> unmapped_position;
  std::vector<Tri> faces;
};

Snapshot snapshot(const std::filesystem::path& bank_path, const std::string& id) {
  const store::Bank bank = store::Bank::open(bank_path, store::OpenMode::ReadOnly);
  store::SubjectReader r = bank.open_subject(id);
  Snapshot s;
  s.info = r.info();
  s.base = r.base_vertices();
  s.skin.resize(s.info.vertex_count);
  r.read_skin(0, s.skin);
  s.unmapped_index.resize(r.unmapped_count());
  s.unmapped_position.resize(r.unmapped_count());
  r.read_unmapped(0, s.unmapped_index, s.unmapped_position);
  s.faces.resize(s.info.triangle_count);
  r.read_faces(0, s.faces);
  return s;
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

//! Bit-identical stored data and the same attributes.
bool identical(const Snapshot& a, const Snapshot& b) {
  const auto& x = a.info;
  const auto& y = b.info;
  return x.id == y.id && x.source_file == y.source_file && x.source_hash == y.source_hash &&
         x.vertex_count == y.vertex_count && x.triangle_count == y.triangle_count &&
         x.mapped_count == y.mapped_count && x.covered_count == y.covered_count &&
         x.created_utc == y.created_utc && x.parameters_json == y.parameters_json && x.fit_rms == y.fit_rms &&
         same_bytes(a.base, b.base) && same_bytes(a.skin, b.skin) &&
         same_bytes(a.unmapped_index, b.unmapped_index) &&
         same_bytes(a.unmapped_position, b.unmapped_position) && same_bytes(a.faces, b.faces);
}

//! The same scan added again, complete: same source, counts and the scan's faces bit for bit (the
//! fitted numbers may differ in the last bits between runs: TBB's parallel reductions), with a full
//! skin and unmapped list. verify's round trip (run on every bank here) checks the rest.
bool same_result(const Snapshot& a, const Snapshot& b) {
  return a.info.id == b.info.id && a.info.source_file == b.info.source_file &&
         a.info.source_hash == b.info.source_hash && a.info.vertex_count == b.info.vertex_count &&
         a.info.triangle_count == b.info.triangle_count && a.skin.size() == b.skin.size() &&
         a.unmapped_index.size() == a.info.vertex_count - a.info.mapped_count && same_bytes(a.faces, b.faces);
}

std::vector<std::string> subject_list(const std::filesystem::path& bank) {
  return store::Bank::open(bank, store::OpenMode::ReadOnly).list();
}

//! Starts `skinbank <args>` with its output in `log`; max_file_bytes > 0 sets RLIMIT_FSIZE (writes
//! past it fail with EFBIG; SIGXFSZ is ignored).
pid_t spawn(const std::vector<std::string>& args, const std::filesystem::path& log,
            rlim_t max_file_bytes = 0) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
  }
  if (max_file_bytes > 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{max_file_bytes, max_file_bytes};
    ::setrlimit(RLIMIT_FSIZE, &limit);
  }
  std::vector<char*> argv{const_cast<char*>(SKINBANK_EXE)};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execv(SKINBANK_EXE, argv.data());
  ::_exit(127);
}

//! waitpid; returns the exit code, or -signal.
int wait_for(pid_t pid) {
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1000;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

// One bank with f26 (the "earlier subject"), and the same bank with f36 added (the reference of a
// complete add), shared by the tests of this file.
class BankReliability : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    // f26.h5: the bank with f26; f26_f36.h5: f36 added to it.
    ASSERT_TRUE(
        testing::shared_fixture("bank-f26-then-f36", dir_->path(), [](const std::filesystem::path& into) {
          if (!testing::add_scans(into / "f26.h5", {{"facefuns/f26.ply", "f26"}})) return false;
          std::filesystem::copy_file(into / "f26.h5", into / "f26_f36.h5");
          return testing::add_scans(into / "f26_f36.h5", {{"facefuns/f36.ply", "f36"}});
        }));
    pristine_ = new std::string(file_bytes(dir_->path() / "f26.h5"));
    f26_ = new Snapshot(snapshot(dir_->path() / "f26.h5", "f26"));
    with_f36_ = new std::string(file_bytes(dir_->path() / "f26_f36.h5"));
    f36_ = new Snapshot(snapshot(dir_->path() / "f26_f36.h5", "f36"));
  }
  static void TearDownTestSuite() {
    delete f26_;
    delete f36_;
    delete pristine_;
    delete with_f36_;
    delete dir_;
  }

  //! The bank after a kill or failure: verify passes, f26 is bit-identical; returns the subjects.
  static std::vector<std::string> expect_bank_whole(const std::filesystem::path& bank) {
    const Outcome v = run("verify " + q(bank));
    EXPECT_EQ(v.code, 0) << v.out;
    EXPECT_NE(v.out.find(": ok: "), std::string::npos) << v.out;
    const auto ids = subject_list(bank);
    EXPECT_TRUE(identical(snapshot(bank, "f26"), *f26_)) << "the earlier subject changed";
    return ids;
  }

  //! SIGKILL at instants over one whole add (plain, or --replace of f36) of a fixed sample of the
  //! sweep's points or at all of them; the add stopped by a file size limit at a sample of the
  //! bank's growth or at all of its points.
  void add_killed_anywhere(bool all_points);
  void replace_killed_anywhere(bool all_points);
  void full_disk_fails_cleanly(bool all_points);

  testing::TempDir dir_here_;
  std::filesystem::path bank_ = dir_here_ / "bank.h5";
  std::filesystem::path log_ = dir_here_ / "log.txt";

  static testing::TempDir* dir_;
  static std::string *pristine_, *with_f36_;
  static Snapshot *f26_, *f36_;
};
testing::TempDir* BankReliability::dir_ = nullptr;
std::string* BankReliability::pristine_ = nullptr;
std::string* BankReliability::with_f36_ = nullptr;
Snapshot* BankReliability::f26_ = nullptr;
Snapshot* BankReliability::f36_ = nullptr;

TEST_F(BankReliability, VerifyPassesOnASoundBank) {
  put_bytes(bank_, *with_f36_);
  const Outcome v = run("verify " + q(bank_));
  EXPECT_EQ(v.code, 0) << v.out;
  EXPECT_NE(v.out.find(": ok: 2 subjects (2 reconstituted to their vertex counts)"), std::string::npos)
      << v.out;
  const Outcome j = run("verify " + q(bank_) + " --json");
  ASSERT_EQ(j.code, 0) << j.out;
  const auto report = nlohmann::json::parse(j.out);
  EXPECT_TRUE(report["ok"].get<bool>());
  // The template's 5 datasets (its mouth's closure with them); per subject 8 of the core layout, 9 of
  // its correction data and 4 of its landmarks.
  EXPECT_EQ(report["datasets_read"].get<int>(), 5 + 2 * (8 + 9 + 4));
}

TEST_F(BankReliability, VerifyChecksAndReconstitutesATwoStageSubjectOnItsSimplifiedModel) {
  // With --simplified-levels 3 the skin indexes the simplified model's domain (about 2,000 faces * 64
  // triangles), far more triangles than the base model's domain has: verify must check the skin
  // against that domain and reconstitute it there, as `reconstitute` does.
  put_bytes(bank_, *pristine_);
  const Outcome a = run("add " + q(bank_) + " " + q(testing::data_path("facefuns/f26.ply")) +
                        " --id two --stages 2 --simplified-levels 3");
  ASSERT_EQ(a.code, 0) << a.out;
  const Outcome v = run("verify " + q(bank_) + " --json");
  ASSERT_EQ(v.code, 0) << v.out;
  const auto report = nlohmann::json::parse(v.out);
  EXPECT_EQ(report["subjects_reconstituted"].get<int>(), 2);
  // The template's 5; per subject 8 + 9 (correction/) + 4 (landmarks/); two_stage/ 4 + 9 (its
  // correction/).
  EXPECT_EQ(report["datasets_read"].get<int>(), 5 + 2 * (8 + 9 + 4) + 4 + 9);
}

TEST_F(BankReliability, VerifyRoundTripAppliesTheDetailCorrectionAsReconstituteDoes) {
  // A center moved to 3e38: finite, so every range check passes, but the detail correction cannot
  // use it. verify's round trip runs reconstitute's code and fails the same way.
  put_bytes(bank_, *pristine_);
  {
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_file_locking(fapl, false, true);
    hid_t file = H5Fopen(bank_.c_str(), H5F_ACC_RDWR, fapl);
    H5Pclose(fapl);
    ASSERT_GE(file, 0);
    hid_t ds = H5Dopen2(file, "/subjects/f26/correction/center_position", H5P_DEFAULT);
    ASSERT_GE(ds, 0);
    hid_t fs = H5Dget_space(ds);
    const hsize_t start[2] = {0, 0}, count[2] = {1, 3};
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t ms = H5Screate_simple(2, count, nullptr);
    const float far[3] = {3e38f, 3e38f, 3e38f};
    EXPECT_GE(H5Dwrite(ds, H5T_NATIVE_FLOAT, ms, fs, H5P_DEFAULT, far), 0);
    H5Sclose(ms);
    H5Sclose(fs);
    H5Dclose(ds);
    H5Fclose(file);
  }
  const Outcome r = run("reconstitute " + q(bank_) + " --skin f26 -o " + q(dir_here_ / "f26.ply"));
  ASSERT_NE(r.code, 0) << r.out;
  // After "skinbank reconstitute: <bank>: ": verify names the bank and subject in its own way.
  const std::string error = r.out.substr(r.out.find(bank_.string() + ": ") + bank_.string().size() + 2);
  const Outcome v = run("verify " + q(bank_));
  EXPECT_EQ(v.code, 1) << v.out;
  EXPECT_NE(
      v.out.find("subject 'f26': /subjects/f26: reconstitution failed: " + error.substr(0, error.find('\n'))),
      std::string::npos)
      << v.out << "\nreconstitute said: " << r.out;
}

//! Runs `skinbank <args>` on a fresh copy of `start`, SIGKILLs it at each of the instants `at` (fractions
//! of `seconds`) and calls check(killed) on the bank; returns how many runs ended before their kill.
template <class Check>
int kill_at_points(const std::filesystem::path& bank, const std::string& start,
                   const std::vector<std::string>& args, double seconds, const std::vector<double>& at,
                   const std::filesystem::path& log, Check&& check) {
  int finished = 0;
  for (const double fraction : at) {
    put_bytes(bank, start);
    const double when = seconds * fraction;
    SCOPED_TRACE("killed at " + std::to_string(when) + " s of about " + std::to_string(seconds) + " s");
    const pid_t pid = spawn(args, log);
    std::this_thread::sleep_for(std::chrono::duration<double>(when));
    ::kill(pid, SIGKILL);
    const int code = wait_for(pid);
    if (code == 0)
      ++finished;
    else
      EXPECT_EQ(code, -SIGKILL) << file_bytes(log);
    check(code == -SIGKILL);
  }
  return finished;
}

//! The instants (k + 0.5) / n of a run, k = 0..n-1.
std::vector<double> spread(int n) {
  std::vector<double> at;
  for (int k = 0; k < n; ++k) at.push_back((k + 0.5) / n);
  return at;
}

//! The kill points of an add's sweep: spread(20), all of them (the large tests) or every third counted
//! back from the last (k = 19, 16, ..., 1: the default suite), a fixed sample from the start of the
//! run to its commit at the end.
std::vector<double> kill_fractions(bool all) {
  const std::vector<double> every = spread(20);
  if (all) return every;
  std::vector<double> at;
  for (std::size_t k = 1; k < every.size(); k += 3) at.push_back(every[k]);
  return at;
}

//! The file size limits of the full-disk test, as fractions of what the add makes the bank grow by:
//! all of them (large), or the first write past the bank, the middle and the last bytes (default).
std::vector<double> disk_fractions(bool all) {
  if (all) return {0.0, 0.02, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99};
  return {0.0, 0.25, 0.75, 0.99};
}

// The kills and file size limits of BankReliability, each at a fixed sample of the sweep's points; the
// same tests at every point of it are BankReliabilityFullSweep's (label large).
void BankReliability::add_killed_anywhere(bool all_points) {
  // The kill points spread over the time of one whole add, measured here, under this run's load.
  const std::vector<std::string> args{"add", bank_.string(), testing::data_path("facefuns/f36.ply").string(),
                                      "--id", "f36"};
  put_bytes(bank_, *pristine_);
  const auto start = Clock::now();
  ASSERT_EQ(wait_for(spawn(args, log_)), 0) << file_bytes(log_);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const std::vector<double> at = kill_fractions(all_points);
  int absent = 0, complete = 0;
  const int finished = kill_at_points(bank_, *pristine_, args, seconds, at, log_, [&](bool) {
    const auto ids = expect_bank_whole(bank_);
    if (ids == std::vector<std::string>{"f26"}) {
      ++absent;
    } else {
      ASSERT_EQ(ids, (std::vector<std::string>{"f26", "f36"}));
      EXPECT_TRUE(same_result(snapshot(bank_, "f36"), *f36_))
          << "the killed subject is there but not complete";
      ++complete;
    }
  });
  // The next writer is not blocked by the last killed one (its flock died with it).
  const Outcome next = run("add " + q(bank_) + " " + q(testing::data_path("facefuns/f46.ply")) + " --id f46");
  EXPECT_EQ(next.code, 0) << next.out;
  std::cout << at.size() << " kills: f36 absent " << absent << ", complete " << complete << " (" << finished
            << " runs finished before the kill)\n";
  EXPECT_GE(2 * absent, int(at.size())) << "most kill points must fall inside the run";
}

void BankReliability::replace_killed_anywhere(bool all_points) {
  put_bytes(bank_, *with_f36_);
  const std::vector<std::string> args{"add",  bank_.string(), testing::data_path("facefuns/m36.ply").string(),
                                      "--id", "f36",          "--replace"};
  const auto start = Clock::now();
  ASSERT_EQ(wait_for(spawn(args, log_)), 0) << file_bytes(log_);
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const Snapshot replaced = snapshot(bank_, "f36");
  ASSERT_EQ(replaced.info.source_file, "m36.ply");
  const std::vector<double> at = kill_fractions(all_points);
  int old_kept = 0, new_in = 0;
  kill_at_points(bank_, *with_f36_, args, seconds, at, log_, [&](bool) {
    const auto ids = expect_bank_whole(bank_);
    ASSERT_EQ(ids, (std::vector<std::string>{"f26", "f36"})) << "f36 is never missing";
    const Snapshot now = snapshot(bank_, "f36");
    if (identical(now, *f36_)) {
      ++old_kept;
    } else {
      EXPECT_TRUE(same_result(now, replaced)) << "f36 is neither the old subject nor the complete new one";
      ++new_in;
    }
  });
  std::cout << at.size() << " kills of --replace: old kept " << old_kept << ", new complete " << new_in
            << "\n";
  EXPECT_GE(2 * old_kept, int(at.size()));
}

void BankReliability::full_disk_fails_cleanly(bool all_points) {
  const std::uint64_t before = pristine_->size(), after = with_f36_->size();
  ASSERT_GT(after, before);
  const std::vector<double> fractions = disk_fractions(all_points);
  int failed = 0;
  for (const double fraction : fractions) {
    const rlim_t limit = rlim_t(before + std::uint64_t(double(after - before) * fraction)) + 1;
    SCOPED_TRACE("file size limit " + std::to_string(limit) + " bytes (bank " + std::to_string(before) + ")");
    put_bytes(bank_, *pristine_);
    const int code = wait_for(
        spawn({"add", bank_.string(), testing::data_path("facefuns/f36.ply").string(), "--id", "f36"}, log_,
              limit));
    const std::string out = file_bytes(log_);
    EXPECT_EQ(code, 1) << out;
    EXPECT_EQ(out.rfind("skinbank add: ", 0), 0u) << out;
    ++failed;
    const auto ids = expect_bank_whole(bank_);
    EXPECT_EQ(ids, std::vector<std::string>{"f26"}) << out;
  }
  // With room, the same add succeeds on the bank the failures left.
  ASSERT_EQ(run("add " + q(bank_) + " " + q(testing::data_path("facefuns/f36.ply")) + " --id f36").code, 0);
  EXPECT_TRUE(same_result(snapshot(bank_, "f36"), *f36_));
  EXPECT_EQ(failed, int(fractions.size()));
}

TEST_F(BankReliability, AddKilledAnywhereLeavesEarlierSubjectsAndNoHalfSubject) {
  add_killed_anywhere(false);
}
TEST_F(BankReliability, ReplaceKilledAnywhereLeavesTheOldOrTheNewSubject) { replace_killed_anywhere(false); }
TEST_F(BankReliability, FullDiskFailsTheAddCleanlyAndLeavesTheBank) { full_disk_fails_cleanly(false); }

class BankReliabilityFullSweep : public BankReliability {};

TEST_F(BankReliabilityFullSweep, AddKilledAnywhereLeavesEarlierSubjectsAndNoHalfSubject) {
  add_killed_anywhere(true);
}
TEST_F(BankReliabilityFullSweep, ReplaceKilledAnywhereLeavesTheOldOrTheNewSubject) {
  replace_killed_anywhere(true);
}
TEST_F(BankReliabilityFullSweep, FullDiskFailsTheAddCleanlyAndLeavesTheBank) {
  full_disk_fails_cleanly(true);
}

TEST_F(BankReliability, SecondWriterIsRefusedAndReadersSeeTheOldOrTheNewBank) {
  put_bytes(bank_, *pristine_);
  const pid_t writer =
      spawn({"add", bank_.string(), testing::data_path("igea.ply").string(), "--id", "igea"}, log_);
  // Wait until the writer holds the lock (its pid is in the lock file).
  const auto lock = bank_.string() + ".lock";
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < deadline && file_bytes(lock).find(std::to_string(writer)) == std::string::npos)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const Outcome second =
      run("add " + q(bank_) + " " + q(testing::data_path("facefuns/m36.ply")) + " --id m36");
  EXPECT_EQ(second.code, 1) << second.out;
  EXPECT_NE(second.out.find("bank " + bank_.string() + " is locked by pid " + std::to_string(writer)),
            std::string::npos)
      << second.out;
  int old_state = 0, new_state = 0, refused = 0;
  int status = 0;
  while (::waitpid(writer, &status, WNOHANG) == 0) {
    const Outcome l = run("list " + q(bank_) + " --json");
    if (l.code == 0) {
      std::vector<std::string> ids;
      const nlohmann::json listed = nlohmann::json::parse(l.out);
      for (const auto& s : listed["subjects"]) ids.push_back(s["id"]);
      if (ids == std::vector<std::string>{"f26"})
        ++old_state;
      else if (ids == std::vector<std::string>{"f26", "igea"})
        ++new_state;
      else
        ADD_FAILURE() << "a reader saw " << l.out;
    } else {
      // Allowed only as a clean error (a read overlapping the commit's flush; docs/bank-format.md).
      EXPECT_EQ(l.code, 1) << l.out;
      EXPECT_EQ(l.out.rfind("skinbank list: ", 0), 0u) << l.out;
      ++refused;
    }
  }
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << file_bytes(log_);
  std::cout << "readers during the write: old " << old_state << ", new " << new_state << ", clean errors "
            << refused << "\n";
  EXPECT_GT(old_state, 0);
  EXPECT_EQ(expect_bank_whole(bank_), (std::vector<std::string>{"f26", "igea"}));
  EXPECT_FALSE(std::filesystem::exists(lock)) << "a writer that ends normally removes the lock file";
}

using skinbank::testing::stored_chunks;
using skinbank::testing::StoredChunk;

TEST_F(BankReliability, FlippedBytesAreNamedByVerifyAndFailTheCommandsThatReadThem) {
  put_bytes(bank_, *with_f36_);
  const std::vector<StoredChunk> chunks = stored_chunks(bank_);
  ASSERT_GE(chunks.size(), 14u) << "f26 and f36, 7 chunked datasets each";
  std::mt19937 rng(6);
  for (int trial = 0; trial < 16; ++trial) {
    const StoredChunk& c = chunks[rng() % chunks.size()];
    const std::string subject = c.dataset.substr(10, c.dataset.find('/', 10) - 10);
    const std::string other = subject == "f26" ? "f36" : "f26";
    std::string bytes = *with_f36_;
    const std::uint64_t offset = c.address + rng() % c.size;
    bytes[offset] = char(bytes[offset] ^ (1 << (rng() % 8)));
    put_bytes(bank_, bytes);
    SCOPED_TRACE("byte " + std::to_string(offset) + " of " + c.dataset);
    const Outcome v = run("verify " + q(bank_));
    EXPECT_EQ(v.code, 1) << v.out;
    EXPECT_NE(v.out.find(bank_.string() + ": subject '" + subject + "': " + c.dataset + ": "),
              std::string::npos)
        << v.out;
    EXPECT_EQ(v.out.find("subject '" + other + "'"), std::string::npos) << v.out;
    // The landmarks the subject was fitted with are read by info, not by reconstitute.
    const bool landmarks = c.dataset.find("/landmarks/") != std::string::npos;
    const Outcome r =
        run("reconstitute " + q(bank_) + " --skin " + subject + " -o " + q(dir_here_ / "out.ply"));
    const Outcome info = run("info " + q(bank_) + " " + subject);
    const Outcome& reader = landmarks ? info : r;
    const std::string command = landmarks ? "info" : "reconstitute";
    EXPECT_EQ(reader.code, 1) << reader.out;
    EXPECT_NE(reader.out.find("skinbank " + command + ": checksum mismatch in " + c.dataset + " (" +
                              bank_.string() + ")"),
              std::string::npos)
        << reader.out;
    EXPECT_EQ(run("reconstitute " + q(bank_) + " --skin " + other + " -o " + q(dir_here_ / "other.ply")).code,
              0);
    if (landmarks)
      EXPECT_EQ(r.code, 0) << "reconstitute does not read the landmarks: " << r.out;
    else
      EXPECT_EQ(info.code, 0) << "attributes are not in the damaged chunk: " << info.out;
  }
}

TEST_F(BankReliability, RandomByteFlipsNeverCrashACommandAndVerifyCatchesWhatMatters) {
  put_bytes(bank_, *with_f36_);
  for (const char* id : {"f26", "f36"})
    ASSERT_EQ(run("reconstitute " + q(bank_) + " --skin " + id + " -o " +
                  q(dir_here_ / (std::string(id) + "_0.ply")))
                  .code,
              0);
  std::mt19937 rng(66);
  int reported = 0, harmless = 0;
  for (int trial = 0; trial < 20; ++trial) {
    std::string bytes = *with_f36_;
    const std::size_t offset = rng() % bytes.size();
    bytes[offset] = char(bytes[offset] ^ (1 + rng() % 255));
    put_bytes(bank_, bytes);
    SCOPED_TRACE("byte " + std::to_string(offset));
    const Outcome v = run("verify " + q(bank_));
    ASSERT_TRUE(v.code == 0 || v.code == 1) << "verify crashed: " << v.out;
    for (const std::string& cmd : {"list " + q(bank_), "info " + q(bank_) + " f26"}) {
      const Outcome o = run(cmd);
      EXPECT_TRUE(o.code == 0 || o.code == 1) << cmd << " crashed: " << o.out;
    }
    bool same = true;
    for (const char* id : {"f26", "f36"}) {
      const auto out = dir_here_ / (std::string(id) + "_1.ply");
      const Outcome r = run("reconstitute " + q(bank_) + " --skin " + id + " -o " + q(out));
      EXPECT_TRUE(r.code == 0 || r.code == 1) << "reconstitute crashed: " << r.out;
      same = same && r.code == 0 && file_bytes(out) == file_bytes(dir_here_ / (std::string(id) + "_0.ply"));
    }
    if (v.code == 0) {
      ++harmless;
      EXPECT_TRUE(same) << "verify passed but a reconstitution changed or failed";
    } else {
      ++reported;
    }
  }
  std::cout << "random flips: " << reported << " reported by verify, " << harmless << " harmless\n";
}

// ---- subject management: remove, rename, merge (link and copy), compact ----

//! f26's snapshot under another id (what rename must leave).
Snapshot renamed(Snapshot s, const std::string& id) {
  s.info.id = id;
  return s;
}

TEST_F(BankReliability, RemoveRenameMergeAndCompactKeepEverySubjectBitIdentical) {
  put_bytes(bank_, *with_f36_);
  // An absent id removes nothing.
  Outcome r = run("remove " + q(bank_) + " f36 nobody");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("skinbank remove: " + bank_.string() + ": subject 'nobody' not found"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(subject_list(bank_), (std::vector<std::string>{"f26", "f36"}));
  r = run("remove " + q(bank_) + " f36 --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(r.out)["removed"], nlohmann::json({"f36"}));
  EXPECT_EQ(expect_bank_whole(bank_), std::vector<std::string>{"f26"});

  r = run("rename " + q(bank_) + " f26 first");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(subject_list(bank_), std::vector<std::string>{"first"});
  EXPECT_TRUE(identical(snapshot(bank_, "first"), renamed(*f26_, "first")));
  r = run("rename " + q(bank_) + " first bad/id");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("invalid subject id 'bad/id'"), std::string::npos) << r.out;

  // By link: f26 stays in other.h5, next to the bank, and is read from there.
  const auto other = dir_here_ / "other.h5";
  put_bytes(other, *pristine_);
  r = run("merge " + q(bank_) + " " + q(other) + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(r.out)["mode"], "link");
  // By copy: f36 from a bank holding only it.
  const auto f36_bank = dir_here_ / "f36.h5";
  put_bytes(f36_bank, *with_f36_);
  ASSERT_EQ(run("remove " + q(f36_bank) + " f26").code, 0);
  r = run("merge --copy " + q(bank_) + " " + q(f36_bank));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("copied 'f36' from " + f36_bank.string()), std::string::npos) << r.out;
  std::filesystem::remove(f36_bank);  // a copy does not need its source
  // The same merge again leaves the link as it is; f26 from another bank is refused.
  r = run("merge " + q(bank_) + " " + q(other));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("0 subjects linked into " + bank_.string() + " (1 already linked"), std::string::npos)
      << r.out;
  const auto another = dir_here_ / "another.h5";
  put_bytes(another, *pristine_);
  r = run("merge " + q(bank_) + " " + q(another));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("subject 'f26' of " + another.string() + " already exists in " + bank_.string()),
            std::string::npos)
      << r.out;
  std::filesystem::remove(another);
  const Outcome v = run("verify " + q(bank_));
  EXPECT_EQ(v.code, 0) << v.out;
  EXPECT_NE(v.out.find(": ok: 3 subjects (3 reconstituted"), std::string::npos) << v.out;
  EXPECT_TRUE(identical(snapshot(bank_, "f26"), *f26_));
  EXPECT_TRUE(identical(snapshot(bank_, "f36"), *f36_));

  // compact gives back the space of the removed f36 and of the renamed subject's old copy.
  const auto before = std::filesystem::file_size(bank_);
  r = run("compact " + q(bank_) + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["subjects"], 3);
  EXPECT_EQ(j["linked"], 1);
  EXPECT_EQ(j["bytes_before"].get<std::uint64_t>(), before);
  EXPECT_LT(j["bytes_after"].get<std::uint64_t>(), before);
  EXPECT_EQ(j["bytes_after"].get<std::uint64_t>(), std::filesystem::file_size(bank_));
  EXPECT_EQ(run("verify " + q(bank_)).code, 0);
  EXPECT_TRUE(identical(snapshot(bank_, "first"), renamed(*f26_, "first")));
  EXPECT_TRUE(identical(snapshot(bank_, "f26"), *f26_));
  EXPECT_TRUE(identical(snapshot(bank_, "f36"), *f36_));

  // A missing link target is named by verify and by the commands that read the subject.
  std::filesystem::rename(other, dir_here_ / "moved.h5");
  const Outcome missing = run("verify " + q(bank_));
  EXPECT_EQ(missing.code, 1) << missing.out;
  EXPECT_NE(missing.out.find("subject 'f26': /subjects/f26: a link into " + other.string() +
                             ", which does not exist"),
            std::string::npos)
      << missing.out;
  const Outcome info = run("info " + q(bank_) + " f26");
  EXPECT_EQ(info.code, 1) << info.out;
  EXPECT_NE(info.out.find("subject 'f26' is a link into " + other.string() + ", which does not exist"),
            std::string::npos)
      << info.out;
}

TEST_F(BankReliability, RemoveRenameMergeAndCompactKilledAnywhereLeaveTheBankBeforeOrAfter) {
  const auto f36_bank = dir_here_ / "f36.h5";
  put_bytes(f36_bank, *with_f36_);
  ASSERT_EQ(run("remove " + q(f36_bank) + " f26").code, 0);
  struct Case {
    std::string name;
    const std::string* start;
    std::vector<std::string> args;
    std::function<void(const std::vector<std::string>& ids)> check;
  };
  const auto f36_absent_or_whole = [&](const std::vector<std::string>& ids) {
    if (ids.size() == 2)
      EXPECT_TRUE(identical(snapshot(bank_, "f36"), *f36_));
    else
      EXPECT_EQ(ids, std::vector<std::string>{"f26"});
  };
  const std::vector<Case> cases = {
      {"remove", with_f36_, {"remove", bank_.string(), "f36"}, f36_absent_or_whole},
      {"rename",
       with_f36_,
       {"rename", bank_.string(), "f36", "g36"},
       [&](const std::vector<std::string>& ids) {
         // f36 or g36 (the new id is linked and the old one removed in one flush), whole.
         ASSERT_EQ(ids.size(), 2u);
         const bool old_id = std::count(ids.begin(), ids.end(), "f36") > 0;
         const bool new_id = std::count(ids.begin(), ids.end(), "g36") > 0;
         ASSERT_NE(old_id, new_id);
         if (old_id) {
           EXPECT_TRUE(identical(snapshot(bank_, "f36"), *f36_));
         }
         if (new_id) {
           EXPECT_TRUE(identical(snapshot(bank_, "g36"), renamed(*f36_, "g36")));
         }
       }},
      {"merge", pristine_, {"merge", bank_.string(), f36_bank.string()}, f36_absent_or_whole},
      {"merge --copy",
       pristine_,
       {"merge", "--copy", bank_.string(), f36_bank.string()},
       f36_absent_or_whole},
      {"compact",
       with_f36_,
       {"compact", bank_.string()},
       [&](const std::vector<std::string>& ids) {
         ASSERT_EQ(ids.size(), 2u);
         EXPECT_TRUE(identical(snapshot(bank_, "f36"), *f36_));
       }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    put_bytes(bank_, *c.start);
    const auto start = Clock::now();
    ASSERT_EQ(wait_for(spawn(c.args, log_)), 0) << file_bytes(log_);
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    const int finished = kill_at_points(bank_, *c.start, c.args, seconds, spread(8), log_,
                                        [&](bool) { c.check(expect_bank_whole(bank_)); });
    std::cout << c.name << ": 8 kills over " << seconds << " s, " << finished
              << " finished before the kill\n";
  }
}

}  // namespace
}  // namespace skinbank
