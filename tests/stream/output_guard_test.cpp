// stream/output_guard.h: an output is refused when it is an input under any name; manifest paths stay
// inside their folder; non-regular files are refused before they are opened.
#include "stream/output_guard.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <fstream>

#include "stream/file_hash.h"
#include "tests/common/test_data.h"

namespace skinbank::stream {
namespace {

using skinbank::testing::TempDir;

void touch(const std::filesystem::path& p) { std::ofstream(p) << "x"; }

std::string refusal(const InputFiles& inputs, const std::filesystem::path& output) {
  try {
    inputs.check_output(output, "-o");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(OutputGuard, AnInputIsFoundUnderEveryNameOfIt) {
  TempDir dir;
  touch(dir / "bank.h5");
  std::filesystem::create_directory(dir / "sub");
  std::filesystem::create_symlink(dir / "bank.h5", dir / "link.h5");
  std::filesystem::create_hard_link(dir / "bank.h5", dir / "hard.ply");
  const InputFiles inputs{{dir / "bank.h5", "bank"}};
  for (const std::filesystem::path& name :
       {dir / "bank.h5", dir / "link.h5", dir / "hard.ply", dir / "sub" / ".." / "bank.h5"})
    EXPECT_NE(refusal(inputs, name).find("-o names the bank"), std::string::npos) << name;
  // Relative to the working directory too.
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  EXPECT_NE(refusal(inputs, "bank.h5"), "");
  std::filesystem::current_path(cwd);
  // Other files next to it are fine, existing or not.
  touch(dir / "other.ply");
  EXPECT_EQ(refusal(inputs, dir / "other.ply"), "");
  EXPECT_EQ(refusal(inputs, dir / "new.ply"), "");
  EXPECT_EQ(inputs.overwritten_by(dir / "new.ply"), nullptr);
  // An output whose writer's temporary file would be the input.
  touch(dir / "out.ply.partial");
  EXPECT_NE(refusal(InputFiles{{dir / "out.ply.partial", "scan"}}, dir / "out.ply"), "");
}

TEST(OutputGuard, AnInputThatDoesNotExistYetIsFoundByName) {
  TempDir dir;
  const InputFiles inputs{{dir / "later.csv", "landmark file"}};
  EXPECT_NE(refusal(inputs, dir / "." / "later.csv").find("landmark file"), std::string::npos);
}

TEST(OutputGuard, PathsResolvingOutsideTheirFolderAreRefused) {
  TempDir dir;
  std::filesystem::create_directories(dir / "out" / "sub");
  const std::filesystem::path out = dir / "out";
  EXPECT_EQ(path_inside(out, "a.ply"), out / "a.ply");
  EXPECT_EQ(path_inside(out, "sub/../b.ply"), out / "sub/../b.ply");
  EXPECT_EQ(path_inside(out, out / "sub" / "c.ply"), out / "sub" / "c.ply");
  for (const std::filesystem::path& p :
       {std::filesystem::path("../x.ply"), std::filesystem::path("../../x.ply"),
        std::filesystem::path("sub/../../x.ply"), dir / "x.ply", std::filesystem::path("/tmp/x.ply"),
        std::filesystem::path(".")})
    EXPECT_THROW(path_inside(out, p), InvalidInput) << p;
  // A symbolic link inside the folder that points out of it.
  std::filesystem::create_directory_symlink(dir.path(), out / "up");
  EXPECT_THROW(path_inside(out, "up/x.ply"), InvalidInput);
}

TEST(OutputGuard, NonRegularFilesAreRefusedWithoutOpeningThem) {
  TempDir dir;
  const std::filesystem::path fifo = dir / "fifo.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const auto start = std::chrono::steady_clock::now();
  for (const auto& [path, kind] :
       {std::pair{fifo, "a FIFO"}, std::pair{std::filesystem::path("/dev/zero"), "a character device"},
        std::pair{dir.path(), "a directory"}}) {
    try {
      require_regular_file(path);
      ADD_FAILURE() << path;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("not a regular file (") + kind + ")"),
                std::string::npos)
          << e.what();
    }
    EXPECT_THROW(hash_file(path), FormatError)
        << path;  // neither blocks on the FIFO nor reads /dev/zero for ever
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  try {
    require_regular_file(dir / "missing.ply");
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.ply: no such file"), std::string::npos);
  }
  touch(dir / "ok.ply");
  EXPECT_NO_THROW(require_regular_file(dir / "ok.ply"));
}

TEST(OutputGuard, ACancelledHashStopsAtTheNextBlock) {
  TempDir dir;
  {
    std::ofstream f(dir / "big.bin", std::ios::binary);
    const std::string block(1 << 20, 'b');
    for (int i = 0; i < 8; ++i) f << block;
  }
  const std::atomic<bool> cancel{true};
  EXPECT_THROW(hash_file(dir / "big.bin", &cancel), FormatError);
  const std::atomic<bool> go{false};
  EXPECT_EQ(hash_file(dir / "big.bin", &go), hash_file(dir / "big.bin"));
}

}  // namespace
}  // namespace skinbank::stream
