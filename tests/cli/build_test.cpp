// skinbank build --manifest on real scans: a failed row (missing scan, bad value, unfittable scan) is
// reported on one line and the batch goes on; exit 1 then; the summary table and --json; a second run
// skips what is stored, a changed scan fails without --replace and is replaced with it; a manifest
// with an unknown column is refused before anything runs, naming the column and the line; two adds at
// once store the same subjects as one at a time.
#include <gtest/gtest.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "store/bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

using testing::Outcome;
using testing::q;
using testing::run;

void write(const std::filesystem::path& path, const std::string& text) { std::ofstream(path) << text; }

std::vector<std::string> subject_list(const std::filesystem::path& bank) {
  return store::Bank::open(bank, store::OpenMode::ReadOnly).list();
}

class Build : public ::testing::Test {
 protected:
  void SetUp() override {
    // The scans by absolute path, one by a path relative to the manifest, one quoted with a comma
    // in a field that does not matter (front is empty: automatic).
    std::filesystem::copy_file(testing::data_path("facefuns/f26.ply"), dir_ / "f26 copy.ply");
    write(manifest_,
          "id,scan,front,stages\n"
          "f26,\"f26 copy.ply\",,\n"
          "# a comment line\n"
          "m36," +
              testing::data_path("facefuns/m36.ply").string() +
              ",,2\n"
              "lost,missing.ply,,\n"
              "bad,f26 copy.ply,,3\n"
              "bunny," +
              testing::data_path("stanford-bunny.obj").string() + ",,\n");
  }
  testing::TempDir dir_;
  std::filesystem::path bank_ = dir_ / "bank.h5";
  std::filesystem::path manifest_ = dir_ / "scans.csv";
};

TEST_F(Build, FailedRowsAreReportedAndTheBatchGoesOnThenItResumes) {
  const Outcome first = run("build " + q(bank_) + " --manifest " + q(manifest_) + " --jobs 2");
  EXPECT_EQ(first.code, 1) << first.out;
  EXPECT_NE(first.out.find("skinbank: build: row 5 (id lost): "), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("missing.ply"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("skinbank: build: row 6 (id bad): column stages: must be 1 or 2, not 3"),
            std::string::npos)
      << first.out;
  EXPECT_NE(first.out.find("skinbank: build: row 7 (id bunny): "), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("5 rows: 2 added, 0 replaced, 0 skipped, 3 failed"), std::string::npos)
      << first.out;
  EXPECT_EQ(subject_list(bank_), (std::vector<std::string>{"f26", "m36"}));
  {
    const store::Bank bank = store::Bank::open(bank_, store::OpenMode::ReadOnly);
    EXPECT_EQ(bank.info("f26").source_file, "f26 copy.ply");
    EXPECT_NE(bank.info("m36").parameters_json.find("\"stages\":2"), std::string::npos);
  }
  const Outcome v = run("verify " + q(bank_));
  EXPECT_EQ(v.code, 0) << v.out;
  for (const auto& entry : std::filesystem::directory_iterator(dir_.path()))
    EXPECT_EQ(entry.path().string().find(".build."), std::string::npos) << "shard left: " << entry.path();

  // Again: what is stored is skipped, the failed rows fail again.
  const Outcome again = run("build " + q(bank_) + " --manifest " + q(manifest_) + " --json");
  EXPECT_EQ(again.code, 1) << again.out;
  const auto j = nlohmann::json::parse(again.out.substr(again.out.find('{')));
  EXPECT_EQ(j["skipped"], 2);
  EXPECT_EQ(j["added"], 0);
  EXPECT_EQ(j["failed"], 3);
  ASSERT_EQ(j["rows"].size(), 5u);
  EXPECT_EQ(j["rows"][0]["status"], "skipped");
  EXPECT_EQ(j["rows"][2]["status"], "failed");
  EXPECT_EQ(j["rows"][2]["line"], 5);

  // A changed scan: an error naming the subject, unless --replace.
  write(manifest_, "id,scan\nf26," + testing::data_path("facefuns/f36.ply").string() + "\n");
  const Outcome changed = run("build " + q(bank_) + " --manifest " + q(manifest_));
  EXPECT_EQ(changed.code, 1) << changed.out;
  EXPECT_NE(changed.out.find("row 2 (id f26): subject 'f26' is stored from another scan"), std::string::npos)
      << changed.out;
  const Outcome replaced = run("build " + q(bank_) + " --manifest " + q(manifest_) + " --replace");
  EXPECT_EQ(replaced.code, 0) << replaced.out;
  EXPECT_NE(replaced.out.find("1 rows: 0 added, 1 replaced"), std::string::npos) << replaced.out;
  EXPECT_EQ(store::Bank::open(bank_, store::OpenMode::ReadOnly).info("f26").source_file, "f36.ply");
  EXPECT_EQ(run("verify " + q(bank_)).code, 0);
}

TEST_F(Build, AnUnknownColumnIsRefusedBeforeAnythingRuns) {
  write(manifest_, "# scans\nid,scan,landmark\nf26,f26 copy.ply,\n");
  const Outcome r = run("build " + q(bank_) + " --manifest " + q(manifest_));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find(manifest_.string() + ": line 2: unknown column 'landmark'"), std::string::npos)
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(bank_));
  write(manifest_, "id,scan\nf26,\"f26 copy.ply\n");
  const Outcome quote = run("build " + q(bank_) + " --manifest " + q(manifest_));
  EXPECT_EQ(quote.code, 1) << quote.out;
  EXPECT_NE(quote.out.find("line 2: unterminated quote"), std::string::npos) << quote.out;
}

TEST_F(Build, TwoAddsAtOnceStoreWhatOneAtATimeStores) {
  write(manifest_, "id,scan\nf26,\"f26 copy.ply\"\nf36," + testing::data_path("facefuns/f36.ply").string() +
                       "\nf46," + testing::data_path("facefuns/f46.ply").string() + "\n");
  // The reference, one at a time: a budget below one scan's estimate makes each run alone.
  const auto serial = dir_ / "serial.h5";
  const Outcome alone =
      run("build " + q(serial) + " --manifest " + q(manifest_) + " --jobs 2 --max-memory 1M --json");
  ASSERT_EQ(alone.code, 0) << alone.out;
  EXPECT_EQ(nlohmann::json::parse(alone.out)["most_at_once"], 1) << alone.out;
  EXPECT_EQ(nlohmann::json::parse(alone.out)["added"], 3) << alone.out;
  const Outcome two =
      run("build " + q(bank_) + " --manifest " + q(manifest_) + " --jobs 2 --max-memory 64G --json");
  ASSERT_EQ(two.code, 0) << two.out;
  EXPECT_EQ(nlohmann::json::parse(two.out)["most_at_once"], 2) << two.out;
  const store::Bank a = store::Bank::open(serial, store::OpenMode::ReadOnly);
  const store::Bank b = store::Bank::open(bank_, store::OpenMode::ReadOnly);
  ASSERT_EQ(a.list(), b.list());
  for (const std::string& id : a.list()) {
    EXPECT_EQ(a.info(id).source_hash, b.info(id).source_hash);
    EXPECT_EQ(a.info(id).vertex_count, b.info(id).vertex_count);
    EXPECT_EQ(a.info(id).triangle_count, b.info(id).triangle_count);
    EXPECT_NEAR(a.info(id).fit_rms, b.info(id).fit_rms, 1e-6) << id;
  }
  EXPECT_EQ(run("verify " + q(bank_)).code, 0);
}

}  // namespace
}  // namespace skinbank
