// build --shard K/N and merge into an index bank, the way of schedulers without MPI (a Slurm job
// array): the 13 shared scans dealt to two shards deterministically (largest first, round robin), each
// row in exactly one; the index made by merge opens as one bank for the CLI and h5py, reconstitutes
// every subject byte for byte as a bank holding them all; merge and the shard builds run again change
// nothing; verify checks the shards' data and names a shard that is missing or corrupt.
#include <gtest/gtest.h>

#include <fstream>

#include "store/bank.h"
#include "tests/cli/thirteen_scans.h"
#include "tests/common/stored_chunks.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

std::vector<std::string> listed(const std::filesystem::path& bank) {
  return store::Bank::open(bank, store::OpenMode::ReadOnly).list();
}

std::vector<std::string> sorted(std::vector<std::string> v) {
  std::sort(v.begin(), v.end());
  return v;
}

class Sharded : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(testing::thirteen_scan_banks(dir_.path())); }
  testing::TempDir dir_;
  std::filesystem::path index_ = dir_ / "serial.h5", shard0_ = dir_ / "shard-0.h5",
                        shard1_ = dir_ / "shard-1.h5";
  std::filesystem::path manifest_ = dir_ / "scans.csv";
};

TEST_F(Sharded, ShardsBuiltApartMergeIntoOneBank) {
  // igea (the largest) first, then the faces in manifest order, dealt 0, 1, 0, 1, ...
  EXPECT_EQ(listed(shard0_), sorted({"igea", "f26", "f46", "f66", "m26", "m46", "m66"}));
  EXPECT_EQ(listed(shard1_), sorted({"f18", "f36", "f56", "m18", "m36", "m56"}));
  EXPECT_EQ(listed(index_), sorted(testing::kThirteen));
  {
    const store::Bank index = store::Bank::open(index_, store::OpenMode::ReadOnly);
    for (const std::string& id : index.list()) EXPECT_TRUE(index.link_of(id).has_value()) << id;
  }
  const Outcome h5py = testing::h5py_subjects(index_);
  ASSERT_EQ(h5py.code, 0) << h5py.out;
  EXPECT_EQ(h5py.out, testing::joined_lines(sorted(testing::kThirteen)));

  // Run again, nothing changes: every row of a shard is skipped, merge finds every link in place.
  const Outcome again = run("build " + q(shard1_) + " --manifest " + q(manifest_) + " --shard 1/2");
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("6 rows: 0 added, 0 replaced, 6 skipped, 0 failed"), std::string::npos)
      << again.out;
  const Outcome merged = run("merge " + q(index_) + " " + q(shard0_) + " " + q(shard1_));
  EXPECT_EQ(merged.code, 0) << merged.out;
  EXPECT_NE(merged.out.find("0 subjects linked into " + index_.string() + " (13 already linked"),
            std::string::npos)
      << merged.out;
  const Outcome v = run("verify " + q(index_));
  EXPECT_EQ(v.code, 0) << v.out;
  EXPECT_NE(v.out.find(": ok: 13 subjects (13 reconstituted"), std::string::npos) << v.out;

  // The index reconstitutes each subject as a bank holding it does (its shard, and a bank of its
  // own made by build without --shard) does.
  std::ofstream(dir_ / "two.csv") << "id,scan\nf36," << testing::data_path("facefuns/f36.ply").string()
                                  << "\nigea," << testing::data_path("igea.ply").string() << "\n";
  const Outcome plain = run("build " + q(dir_ / "plain.h5") + " --manifest " + q(dir_ / "two.csv"));
  ASSERT_EQ(plain.code, 0) << plain.out;
  for (const std::string id : {"igea", "f36"})
    testing::expect_same_reconstitution(index_, dir_ / "plain.h5", id, dir_.path());
}

TEST_F(Sharded, VerifyNamesAMissingOrCorruptShard) {
  // Flipped bytes in a chunk of f18's skin in shard 1: verify of the index fails naming the shard.
  const std::filesystem::path clean = dir_ / "shard-1.clean";
  std::filesystem::copy_file(shard1_, clean);
  bool flipped = false;
  for (const testing::StoredChunk& c : testing::stored_chunks(shard1_))
    if (c.dataset == "/subjects/f18/skin/uvd" && c.size > 64) {
      std::fstream f(shard1_, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(std::streamoff(c.address + c.size / 2));
      const char garbage[8] = {'\x5a', '\x5a', '\x5a', '\x5a', '\x5a', '\x5a', '\x5a', '\x5a'};
      f.write(garbage, sizeof garbage);
      flipped = true;
      break;
    }
  ASSERT_TRUE(flipped) << "no chunk of /subjects/f18/skin/uvd found in " << shard1_;
  const Outcome corrupt = run("verify " + q(index_));
  EXPECT_EQ(corrupt.code, 1) << corrupt.out;
  EXPECT_NE(corrupt.out.find("subject 'f18': /subjects/f18/skin/uvd"), std::string::npos) << corrupt.out;
  EXPECT_NE(corrupt.out.find("(in the linked bank " + shard1_.string() + ")"), std::string::npos)
      << corrupt.out;

  // Shard 1 gone: its six subjects are each one problem naming it.
  std::filesystem::remove(shard1_);
  const Outcome missing = run("verify " + q(index_));
  EXPECT_EQ(missing.code, 1) << missing.out;
  EXPECT_NE(missing.out.find("subject 'm56': /subjects/m56: a link into " + shard1_.string() +
                             ", which does not exist"),
            std::string::npos)
      << missing.out;
  EXPECT_NE(missing.out.find("6 problems found"), std::string::npos) << missing.out;
  std::filesystem::rename(clean, shard1_);
  EXPECT_EQ(run("verify " + q(index_)).code, 0);
}

}  // namespace
}  // namespace skinbank
