// benchmarks/make_bank: a bank of many subjects copied from a real one, in one file and as an index
// over shards, that the bank's own checks take as valid.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "store/bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::q;

class MakeBank : public ::testing::Test {
 protected:
  void SetUp() override {
    // The same fixture as the command-line tests' f26 bank (made once per ctest run).
    ASSERT_TRUE(
        testing::shared_fixture("bank-f26-landmarks", dir_.path(), [](const std::filesystem::path& into) {
          return testing::add_scans(
              into / "bank.h5",
              {{"facefuns/f26.ply", "f26 --landmarks-out " + q(into / "f26_landmarks.csv")}});
        }));
  }
  testing::Outcome make(const std::string& args) {
    return testing::run_shell(std::string(MAKE_BANK_EXE) + " " + q(dir_.path() / "bank.h5") + " -o " +
                              q(dir_.path() / "out") + " " + args + " 2>&1");
  }
  testing::TempDir dir_;
};

TEST_F(MakeBank, CopiesEverySubjectIntoOneFileAndShardsThatVerify) {
  const testing::Outcome made = make("--subjects 30 --shards 3");
  ASSERT_EQ(made.code, 0) << made.out;
  const std::filesystem::path one = dir_.path() / "out" / "bank_30.h5",
                              index = dir_.path() / "out" / "index_30.h5";
  for (const auto& bank : {one, index}) {
    const testing::Outcome verified = testing::run("verify " + q(bank) + " --json");
    EXPECT_EQ(verified.code, 0) << bank << ":\n" << verified.out;
    EXPECT_NE(verified.out.find("\"subjects\": 30"), std::string::npos) << verified.out;
  }
  const store::Bank a = store::Bank::open(one, store::OpenMode::ReadOnly);
  const store::Bank b = store::Bank::open(index, store::OpenMode::ReadOnly);
  const std::vector<std::string> ids = a.list();
  ASSERT_EQ(ids.size(), 30u);
  EXPECT_EQ(ids, b.list());
  EXPECT_EQ(ids.front(), "f26-000000");
  EXPECT_EQ(ids.back(), "f26-000029");
  const store::SubjectInfo original =
      store::Bank::open(dir_.path() / "bank.h5", store::OpenMode::ReadOnly).info("f26");
  for (const std::string& id : {ids.front(), ids[17], ids.back()}) {
    const store::SubjectInfo copy = a.info(id), linked = b.info(id);
    EXPECT_EQ(copy.id, id);
    EXPECT_EQ(linked.id, id);
    EXPECT_EQ(copy.source_hash, original.source_hash);
    EXPECT_EQ(copy.vertex_count, original.vertex_count);
    EXPECT_EQ(linked.mapped_count, original.mapped_count);
    EXPECT_EQ(a.base_vertices(id),
              store::Bank::open(dir_.path() / "bank.h5", store::OpenMode::ReadOnly).base_vertices("f26"));
  }
  // Every subject of the index is a link into one of the 3 shards, 10 each.
  std::vector<std::string> shards;
  for (const std::string& id : ids) {
    const std::optional<store::SubjectLink> link = b.link_of(id);
    ASSERT_TRUE(link) << id;
    shards.push_back(link->file);
  }
  EXPECT_EQ(shards.front(), "shards_30/shard_000000.h5");
  EXPECT_EQ(shards[10], "shards_30/shard_000001.h5");
  EXPECT_EQ(shards.back(), "shards_30/shard_000002.h5");
  EXPECT_FALSE(a.link_of(ids.front()));
}

TEST_F(MakeBank, RefusesToWriteOverAnExistingBank) {
  ASSERT_EQ(make("--subjects 2 --shards 1").code, 0);
  const testing::Outcome again = make("--subjects 2 --shards 1");
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.out.find("bank_2.h5 exists"), std::string::npos) << again.out;
}

}  // namespace
}  // namespace skinbank
