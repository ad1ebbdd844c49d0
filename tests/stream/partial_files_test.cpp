// stream/partial_files.h: a registered temporary file does not outlive SIGINT or SIGTERM, and a
// write beyond the file size limit is an error, not a silent death.
#include "stream/partial_files.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <vector>

#include "stream/mesh_writer.h"
#include "tests/common/fork_process.h"
#include "tests/common/test_data.h"

namespace skinbank::stream {
namespace {

using skinbank::testing::TempDir;

TEST(PartialFiles, AnInterruptRemovesTheRegisteredFilesAndEndsByTheSignal) {
  TempDir dir;
  for (const int sig : {SIGINT, SIGTERM}) {
    const std::filesystem::path partial = dir / "out.ply.partial", other = dir / "done.ply";
    const pid_t pid = skinbank::testing::fork_process();
    if (pid == 0) {
      install_interrupt_cleanup();
      std::ofstream(partial) << "half";
      std::ofstream(other) << "finished";
      const PartialFile registration(partial);
      { const PartialFile finished(other); }  // unregistered again: must survive
      ::raise(sig);
      _exit(0);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << status;
    EXPECT_EQ(WTERMSIG(status), sig);
    EXPECT_FALSE(std::filesystem::exists(partial));
    EXPECT_TRUE(std::filesystem::exists(other));
    std::filesystem::remove(other);
  }
}

TEST(PartialFiles, AWriteBeyondTheFileSizeLimitFailsCleanly) {
  TempDir dir;
  const pid_t pid = skinbank::testing::fork_process();
  if (pid == 0) {
    install_interrupt_cleanup();
    rlimit limit{1 << 16, 1 << 16};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    Mesh mesh;
    for (int i = 0; i < 100000; ++i) mesh.vertices.push_back({float(i), 0, 0});
    mesh.faces = {{0, 1, 2}};
    try {
      write_mesh(dir / "big.ply", mesh);
    } catch (const FormatError& e) {
      const bool says = std::string(e.what()).find("File too large") != std::string::npos;
      _exit(says && !std::filesystem::exists(dir / "big.ply.partial") ? 3 : 4);
    }
    _exit(5);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 3);
}

}  // namespace
}  // namespace skinbank::stream
