// skinbank-mpi build under mpirun on 7 of the 13 shared scans (igea and 6 facefuns faces): one rank
// SIGKILLed while it works (after its shard holds a subject) leaves every committed subject of every
// shard intact; the same command again, with another rank count, skips what the shards hold and
// completes the bank; the bank then opens as one file for skinbank and h5py, verify passes, and every
// subject reconstitutes byte for byte as from the serial build of the 13 (two `build --shard` runs
// merged, tests/cli/thirteen_scans.h).
// Then skinbank-mpi augment --manifest on 2 ranks writes the bytes skinbank augment writes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>
#include <chrono>
#include <fstream>
#include <map>
#include <thread>

#include "pipeline/sharded_build.h"
#include "store/bank.h"
#include "tests/cli/thirteen_scans.h"

namespace skinbank {
namespace {

using testing::file_bytes;
using testing::Outcome;
using testing::q;
using testing::run;

std::vector<std::string> mpirun_args(int ranks, const std::filesystem::path& bank,
                                     const std::filesystem::path& manifest) {
  return {SKINBANK_MPIRUN, "--oversubscribe", "-np",        std::to_string(ranks), SKINBANK_MPI_EXE,
          "build",         bank.string(),     "--manifest", manifest.string()};
}

//! Starts mpirun with its output in `log`. Its environment: running as root allowed (CI runs as root),
//! and no leak checking in the ranks (LeakSanitizer reports OpenMPI's own allocations inside libmpi).
pid_t spawn(const std::vector<std::string>& args, const std::filesystem::path& log) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  const char* asan = std::getenv("ASAN_OPTIONS");
  ::setenv("ASAN_OPTIONS", ((asan ? std::string(asan) + ":" : std::string()) + "detect_leaks=0").c_str(), 1);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
  }
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execv(argv[0], argv.data());
  ::_exit(127);
}

int wait_for(pid_t pid) {
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return -1000;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

//! The MPI rank of each skinbank-mpi process whose parent is `mpirun` (from its OMPI_COMM_WORLD_RANK).
std::map<int, pid_t> ranks_of(pid_t mpirun) {
  std::map<int, pid_t> ranks;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string stat = file_bytes(entry.path() / "stat");
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos || stat.find("(skinbank-mpi)") == std::string::npos) continue;
    long ppid = 0;
    if (std::sscanf(stat.c_str() + close + 2, "%*c %ld", &ppid) != 1 || ppid != mpirun) continue;
    const std::string env = file_bytes(entry.path() / "environ");
    const std::string key = std::string("OMPI_COMM_WORLD_RANK=");
    for (std::size_t at = 0; at < env.size(); at = env.find('\0', at) + 1) {
      if (env.compare(at, key.size(), key) == 0)
        ranks[std::atoi(env.c_str() + at + key.size())] = std::stoi(name);
      if (env.find('\0', at) == std::string::npos) break;
    }
  }
  return ranks;
}

//! Subjects a shard holds now (read while its rank writes it), or -1 when it does not open yet.
long subjects_in(const std::filesystem::path& shard) {
  try {
    return long(store::Bank::open(shard, store::OpenMode::ReadOnly).list().size());
  } catch (const std::exception&) {
    return -1;
  }
}

TEST(MpiBuild, ARankKilledMidRunLosesOnlyWorkInProgressAndTheSameCommandCompletesTheBank) {
  testing::TempDir dir;
  ASSERT_TRUE(testing::thirteen_scan_banks(dir / "serial"));
  const auto serial = dir / "serial" / "serial.h5";
  std::filesystem::create_directories(dir / "mpi");
  const auto bank = dir / "mpi" / "bank.h5";
  // igea (the largest, dealt first) and the first 6 faces: more rows than ranks, so that rows are still
  // to do when a rank is killed, and a rerun that finds some stored and adds the rest.
  const std::vector<std::string> ids(testing::kThirteen.begin(), testing::kThirteen.begin() + 7);
  const std::size_t rows = ids.size();
  const auto manifest = testing::write_manifest(dir / "scans.csv", ids);
  const auto log = dir / "mpirun.log";

  // Three ranks; once a shard holds a subject, its rank is killed while it works on its next one.
  const pid_t mpirun = spawn(mpirun_args(3, bank, manifest), log);
  ASSERT_GT(mpirun, 0);
  int victim = -1;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(20);
  while (victim < 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    int status = 0;
    if (::waitpid(mpirun, &status, WNOHANG) == mpirun)
      FAIL() << "mpirun ended before a kill:\n" << file_bytes(log);
    for (int rank = 0; rank < 3 && victim < 0; ++rank)
      if (subjects_in(pipeline::worker_shard(bank, unsigned(rank))) >= 1) {
        const std::map<int, pid_t> ranks = ranks_of(mpirun);
        const auto it = ranks.find(rank);
        ASSERT_NE(it, ranks.end()) << "rank " << rank << " not found among mpirun's children";
        ASSERT_EQ(::kill(it->second, SIGKILL), 0);
        victim = rank;
      }
  }
  ASSERT_GE(victim, 0) << "no shard got a subject in time:\n" << file_bytes(log);
  EXPECT_NE(wait_for(mpirun), 0) << file_bytes(log);

  // What the shards committed is whole; some of the bank is still to do.
  std::size_t stored = 0;
  for (const std::filesystem::path& shard : pipeline::worker_shards(bank)) {
    const Outcome v = run("verify " + q(shard));
    EXPECT_EQ(v.code, 0) << v.out;
    stored += std::size_t(std::max(0L, subjects_in(shard)));
  }
  EXPECT_GE(stored, 1u);
  EXPECT_LT(stored, rows) << "the kill came after every subject was done:\n" << file_bytes(log);

  // The same command again, on two ranks: the stored subjects are skipped, the rest added.
  const pid_t again = spawn(mpirun_args(2, bank, manifest), log);
  ASSERT_EQ(wait_for(again), 0) << file_bytes(log);
  const std::string out = file_bytes(log);
  EXPECT_NE(out.find(std::to_string(rows) + " rows: " + std::to_string(rows - stored) +
                     " added, 0 replaced, " + std::to_string(stored) + " skipped, 0 failed"),
            std::string::npos)
      << out;

  const std::vector<std::string> expected = [&] {
    std::vector<std::string> v = ids;
    std::sort(v.begin(), v.end());
    return v;
  }();
  EXPECT_EQ(store::Bank::open(bank, store::OpenMode::ReadOnly).list(), expected);
  const Outcome h5py = testing::h5py_subjects(bank);
  ASSERT_EQ(h5py.code, 0) << h5py.out;
  EXPECT_EQ(h5py.out, testing::joined_lines(expected));
  const Outcome v = run("verify " + q(bank));
  EXPECT_EQ(v.code, 0) << v.out;
  EXPECT_NE(
      v.out.find(": ok: " + std::to_string(rows) + " subjects (" + std::to_string(rows) + " reconstituted"),
      std::string::npos)
      << v.out;
  for (const std::string& id : expected) testing::expect_same_reconstitution(serial, bank, id, dir.path());

  // augment --manifest across 2 ranks writes what skinbank augment writes.
  std::ofstream(dir / "jobs.csv") << "input,skins,output\n"
                                  << testing::data_path("facefuns/f46.ply").string() << ",f36,f46_f36.ply\n"
                                  << testing::data_path("facefuns/m26.ply").string() << ",f18,m26_f18.ply\n";
  const pid_t augment =
      spawn({SKINBANK_MPIRUN, "--oversubscribe", "-np", "2", SKINBANK_MPI_EXE, "augment", bank.string(),
             "--manifest", (dir / "jobs.csv").string(), "-o", (dir / "mpi-out").string()},
            log);
  ASSERT_EQ(wait_for(augment), 0) << file_bytes(log);
  EXPECT_NE(file_bytes(log).find("2 of 2 rows done, 0 failed, on 2 ranks"), std::string::npos)
      << file_bytes(log);
  const Outcome serial_augment =
      run("augment " + q(bank) + " --manifest " + q(dir / "jobs.csv") + " -o " + q(dir / "serial-out"));
  ASSERT_EQ(serial_augment.code, 0) << serial_augment.out;
  for (const std::string name : {"f46_f36.ply", "m26_f18.ply"}) {
    const std::string a = testing::body_of(dir / "mpi-out" / name),
                      b = testing::body_of(dir / "serial-out" / name);
    EXPECT_GT(a.size(), 100000u) << name;
    EXPECT_TRUE(a == b) << name << " differs between skinbank-mpi augment and skinbank augment";
  }
}

}  // namespace
}  // namespace skinbank

namespace skinbank {
namespace {

// Every rank parses the same arguments; a usage error is said once (by rank 0), not once per rank.
TEST(MpiBuild, AUsageErrorIsPrintedOnceNotOncePerRank) {
  testing::TempDir dir;
  const std::filesystem::path log = dir / "log.txt";
  const int code = wait_for(spawn({SKINBANK_MPIRUN, "--oversubscribe", "-np", "3", SKINBANK_MPI_EXE, "build",
                                   (dir / "bank.h5").string(), "--no-such-option"},
                                  log));
  EXPECT_NE(code, 0);
  const std::string out = file_bytes(log);
  std::size_t said = 0;  // lines of the command's own message (mpirun adds its own after them)
  for (std::size_t at = out.find("skinbank build: "); at != std::string::npos;
       at = out.find("skinbank build: ", at + 1))
    ++said;
  EXPECT_EQ(said, 1u) << out;
}

}  // namespace
}  // namespace skinbank
