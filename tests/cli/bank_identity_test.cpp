// A bank is one file, whatever its names: the writer lock follows the file through symbolic and hard
// links, an index bank resolves its links from the real file's folder and refuses a shard of another
// template or one that is not a regular file, no output may overwrite a shard or the bank under an
// export's names, a file size limit never leaves a bank unopenable, ids that are folders are refused,
// the shard deal depends on the manifest alone, and one broken link does not hide the others.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iterator>

#include <nlohmann/json.hpp>

#include "pipeline/build.h"
#include "store/bank.h"
#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"
#include "tests/common/test_data.h"

namespace skinbank {
namespace {

namespace fs = std::filesystem;
using testing::Outcome;
using testing::q;
using testing::run;

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

//! A shell command line (for ulimit and timeout), stdout and stderr together.
Outcome shell(const std::string& command) { return testing::run_shell("(" + command + ") 2>&1"); }

//! skinbank under `timeout`: a hang shows as exit code 124 (or 137) instead of a stuck test.
Outcome run_bounded(const std::string& args, int seconds = 60) {
  return shell("timeout -s KILL " + std::to_string(seconds) + " " + std::string(SKINBANK_EXE) + " " + args);
}

std::string source_hash(const fs::path& bank, const std::string& id) {
  return store::Bank::open(bank, store::OpenMode::ReadOnly).info(id).source_hash;
}

// The shared bank of f26, and of f26 and f36 (the fixture bank_reliability_test makes too).
class BankIdentity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared_ = new testing::TempDir;
    ASSERT_TRUE(testing::shared_fixture("bank-f26-then-f36", shared_->path(), [](const fs::path& into) {
      if (!testing::add_scans(into / "f26.h5", {{"facefuns/f26.ply", "f26"}})) return false;
      fs::copy_file(into / "f26.h5", into / "f26_f36.h5");
      return testing::add_scans(into / "f26_f36.h5", {{"facefuns/f36.ply", "f36"}});
    }));
  }
  static void TearDownTestSuite() {
    delete shared_;
    shared_ = nullptr;
  }
  //! A copy of the shared bank `name` at `to`.
  static fs::path copy_of(const std::string& name, const fs::path& to) {
    fs::create_directories(to.parent_path());
    fs::copy_file(*shared_ / name, to, fs::copy_options::overwrite_existing);
    return to;
  }

  static testing::TempDir* shared_;
  testing::TempDir dir_;
};
testing::TempDir* BankIdentity::shared_ = nullptr;

// --- one lock per file ------------------------------------------------------------------------------

TEST_F(BankIdentity, AWriterThroughASymbolicOrHardLinkMeetsTheBanksLock) {
  const fs::path bank = copy_of("f26.h5", dir_ / "bank.h5");
  fs::create_symlink(bank, dir_ / "soft.h5");
  fs::create_hard_link(bank, dir_ / "hard.h5");
  const std::string before = file_bytes(bank);
  {
    const store::WriteLock held = store::WriteLock::acquire(bank);  // a writer at work on the bank
    for (const char* other : {"soft.h5", "hard.h5"}) {
      const Outcome r = run("remove " + q(dir_ / other) + " f26");
      EXPECT_EQ(r.code, 1) << other << ": " << r.out;
      EXPECT_NE(r.out.find("is locked by"), std::string::npos) << other << ": " << r.out;
      const Outcome add = run("rename " + q(dir_ / other) + " f26 g26");
      EXPECT_EQ(add.code, 1) << other << ": " << add.out;
    }
    EXPECT_THROW(store::WriteLock::acquire(dir_ / "hard.h5"), StoreError);
    EXPECT_THROW(store::WriteLock::acquire(dir_ / "soft.h5"), StoreError);
  }
  EXPECT_TRUE(file_bytes(bank) == before);
  // Without the writer both names write the one bank, and leave no lock behind.
  EXPECT_EQ(run("rename " + q(dir_ / "soft.h5") + " f26 g26").code, 0);
  EXPECT_TRUE(fs::is_symlink(dir_ / "soft.h5"));
  EXPECT_EQ(store::Bank::open(bank, store::OpenMode::ReadOnly).list(), std::vector<std::string>{"g26"});
  const Outcome compact = run("compact " + q(dir_ / "soft.h5"));
  EXPECT_EQ(compact.code, 0) << compact.out;
  EXPECT_TRUE(fs::is_symlink(dir_ / "soft.h5")) << "compact replaced the link instead of the bank";
  EXPECT_EQ(store::Bank::open(dir_ / "soft.h5", store::OpenMode::ReadOnly).list(),
            std::vector<std::string>{"g26"});
  for (const auto& entry : fs::directory_iterator(dir_.path()))
    EXPECT_FALSE(entry.path().extension() == ".lock") << entry.path();
}

// --- a file size limit --------------------------------------------------------------------------------

TEST_F(BankIdentity, AFileSizeLimitNeverLeavesTheBankUnopenableNorCrashes) {
  const fs::path bank = copy_of("f26.h5", dir_ / "bank.h5");
  const fs::path other = copy_of("f26_f36.h5", dir_ / "other.h5");
  ASSERT_EQ(run("remove " + q(other) + " f26").code, 0);
  std::ofstream(dir_ / "empty.csv") << "id,scan\n";
  const std::uintmax_t size = fs::file_size(bank);
  // Just below the bank's size (no write may grow it), and a little above (a copy starts, then fails).
  for (const std::uintmax_t blocks : {size / 1024, size / 1024 + 64}) {
    const std::string limit = "ulimit -f " + std::to_string(blocks) + "; ";
    for (const std::string& command :
         {"build " + q(bank) + " --manifest " + q(dir_ / "empty.csv"), "compact " + q(bank),
          "rename " + q(bank) + " f26 g26", "merge " + q(bank) + " " + q(other) + " --copy"}) {
      const std::string before =
          source_hash(bank, store::Bank::open(bank, store::OpenMode::ReadOnly).list()[0]);
      const Outcome r = shell(limit + "trap '' XFSZ; exec " + std::string(SKINBANK_EXE) + " " + command);
      EXPECT_TRUE(r.code == 0 || r.code == 1)
          << blocks << " blocks: " << command << ": exit " << r.code << "\n"
          << r.out;
      const Outcome v = run("verify " + q(bank));
      ASSERT_EQ(v.code, 0) << blocks << " blocks, after " << command << ":\n" << r.out << "\n" << v.out;
      const auto ids = store::Bank::open(bank, store::OpenMode::ReadOnly).list();
      ASSERT_FALSE(ids.empty());
      EXPECT_EQ(source_hash(bank, ids[0]), before);
      EXPECT_FALSE(fs::exists(store::WriteLock::lock_file(bank))) << command;
    }
  }
}

// --- outputs never replace what the bank reads ---------------------------------------------------------

TEST_F(BankIdentity, ExportBasesNeverWritesOverTheBankUnderItsOwnNames) {
  for (const char* name : {"index.json", "index.csv", "f26_landmarks.csv", "f26.ply"}) {
    const fs::path out = dir_ / name;
    const fs::path bank = copy_of("f26.h5", out);
    const std::string before = file_bytes(bank);
    const Outcome r = run("export " + q(bank) + " --bases -o " + q(dir_.path()));
    EXPECT_EQ(r.code, 1) << name << ": " << r.out;
    EXPECT_NE(r.out.find("refusing to overwrite an input"), std::string::npos) << r.out;
    EXPECT_TRUE(file_bytes(bank) == before) << name;
    fs::remove(bank);
  }
}

TEST_F(BankIdentity, OutputsNeverWriteOverAShardOfAnIndexBank) {
  // Each shard has the name of an output; the command reads it through the index bank only.
  const auto refused = [&](const std::string& shard_name,
                           const std::function<std::string(const fs::path&)>& command) {
    const fs::path folder = dir_ / ("case" + std::to_string(std::hash<std::string>{}(shard_name) % 1000));
    const fs::path shard = copy_of("f26.h5", folder / shard_name);
    const fs::path index = folder / "i.h5";
    ASSERT_EQ(run("merge " + q(index) + " " + q(shard)).code, 0);
    const std::string before = file_bytes(shard);
    const Outcome r = run(command(index));
    EXPECT_EQ(r.code, 1) << command(index) << ": " << r.out;
    EXPECT_NE(r.out.find("refusing to overwrite an input"), std::string::npos) << r.out;
    EXPECT_TRUE(file_bytes(shard) == before) << command(index);
  };
  refused("s.ply", [&](const fs::path& i) {
    return "reconstitute " + q(i) + " --skin f26 -o " + q(i.parent_path() / "s.ply");
  });
  refused("c.ply",
          [&](const fs::path& i) { return "center " + q(i) + " -o " + q(i.parent_path() / "c.ply"); });
  refused("m.png", [&](const fs::path& i) {
    return "export " + q(i) + " --subject f26 --displacement-map 8 -o " + q(i.parent_path() / "m.png");
  });
  refused("index.json",
          [&](const fs::path& i) { return "export " + q(i) + " --bases -o " + q(i.parent_path()); });
  refused("r.png", [&](const fs::path& i) {
    return "render " + q(i) + " --subject f26 -o " + q(i.parent_path() / "r.png");
  });
}

TEST_F(BankIdentity, ExportBasesOfOneSubjectAndOneSidecarPerMap) {
  const fs::path bank = copy_of("f26_f36.h5", dir_ / "bank.h5");
  // --subject is the displacement map's: with --bases it is a usage error, not every subject.
  const Outcome wrong = run("export " + q(bank) + " --bases --subject f26 -o " + q(dir_ / "bases"));
  EXPECT_EQ(wrong.code, 2) << wrong.out;
  EXPECT_FALSE(fs::exists(dir_ / "bases" / "f36.ply")) << "--subject f26 exported every subject";
  const Outcome r = run("export " + q(bank) + " --bases --subjects f26 -o " + q(dir_ / "bases"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(dir_ / "bases" / "f26.ply"));
  EXPECT_FALSE(fs::exists(dir_ / "bases" / "f36.ply"));
  for (const char* map : {"a.png", "a.exr"}) {
    const Outcome m = run("export " + q(bank) + " --subject f26 --displacement-map 16 -o " + q(dir_ / map));
    ASSERT_EQ(m.code, 0) << m.out;
  }
  const auto png = nlohmann::json::parse(std::ifstream(dir_ / "a.png.json"));
  const auto exr = nlohmann::json::parse(std::ifstream(dir_ / "a.exr.json"));
  EXPECT_TRUE(png.contains("scale")) << "the PNG's sidecar was replaced by the EXR's";
  EXPECT_FALSE(exr.contains("scale"));
}

// --- index banks --------------------------------------------------------------------------------------

TEST_F(BankIdentity, AnIndexOpenedThroughASymbolicLinkReadsItsOwnShards) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  copy_of("f26.h5", a / "s.h5");
  ASSERT_EQ(run("merge " + q(a / "i.h5") + " " + q(a / "s.h5")).code, 0);
  // Beside the symbolic link, a bank of the same name whose f26 is another scan (f36 renamed).
  const fs::path decoy = copy_of("f26_f36.h5", b / "s.h5");
  ASSERT_EQ(run("remove " + q(decoy) + " f26").code, 0);
  ASSERT_EQ(run("rename " + q(decoy) + " f36 f26").code, 0);
  fs::create_symlink(a / "i.h5", b / "i.h5");
  const std::string f26 = source_hash(*shared_ / "f26.h5", "f26");
  const Outcome info = run("info " + q(b / "i.h5") + " f26 --json");
  ASSERT_EQ(info.code, 0) << info.out;
  EXPECT_EQ(nlohmann::json::parse(info.out)["source_hash"], f26) << "read the decoy beside the link";
  EXPECT_EQ(source_hash(b / "i.h5", "f26"), f26);
  const Outcome verify = run("verify " + q(b / "i.h5"));
  EXPECT_EQ(verify.code, 0) << verify.out;
}

TEST_F(BankIdentity, AShardOfAnotherTemplateIsRefusedByVerifyAndReaders) {
  const fs::path shard = copy_of("f26.h5", dir_ / "s.h5");
  ASSERT_EQ(run("merge " + q(dir_ / "i.h5") + " " + q(shard)).code, 0);
  // The shard replaced by a bank whose template differs in one vertex.
  const hid_t file = H5Fopen(shard.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t ds = H5Dopen2(file, "/template/vertices", H5P_DEFAULT);
  const hid_t space = H5Dget_space(ds);
  std::vector<float> v(std::size_t(H5Sget_simple_extent_npoints(space)));
  ASSERT_GE(H5Dread(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  v[0] += 0.01f;
  ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  H5Sclose(space);
  H5Dclose(ds);
  H5Fclose(file);
  const Outcome verify = run("verify " + q(dir_ / "i.h5"));
  EXPECT_EQ(verify.code, 1) << verify.out;
  EXPECT_NE(verify.out.find("another template"), std::string::npos) << verify.out;
  const Outcome r =
      run("reconstitute " + q(dir_ / "i.h5") + " --skin f26 --exaggerate 0.5 -o " + q(dir_ / "x.ply"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("another template"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "x.ply"));
}

TEST_F(BankIdentity, AShardThatIsAFifoOrGoneHangsNothingAndHidesNoOtherSubject) {
  copy_of("f26_f36.h5", dir_ / "s1.h5");
  ASSERT_EQ(run("remove " + q(dir_ / "s1.h5") + " f36").code, 0);
  copy_of("f26_f36.h5", dir_ / "s2.h5");
  ASSERT_EQ(run("remove " + q(dir_ / "s2.h5") + " f26").code, 0);
  ASSERT_EQ(run("merge " + q(dir_ / "i.h5") + " " + q(dir_ / "s1.h5") + " " + q(dir_ / "s2.h5")).code, 0);
  fs::remove(dir_ / "s2.h5");
  ASSERT_EQ(::mkfifo((dir_ / "s2.h5").c_str(), 0644), 0);
  const fs::path index = dir_ / "i.h5";
  const Outcome list = run_bounded("list " + q(index));
  EXPECT_EQ(list.code, 0) << list.out;
  EXPECT_NE(list.out.find("f26"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("not a regular file"), std::string::npos) << list.out;
  for (const std::string& command :
       {"verify " + q(index), "reconstitute " + q(index) + " --skin f36 -o " + q(dir_ / "x.ply"),
        "info " + q(index) + " f36", "compact " + q(index)}) {
    const Outcome r = run_bounded(command);
    EXPECT_EQ(r.code, 1) << command << ": " << r.out;
  }
  // A link into a bank that is gone: the others list, and the link can be removed.
  fs::remove(dir_ / "s2.h5");
  const Outcome gone = run_bounded("list " + q(index) + " --json");
  EXPECT_EQ(gone.code, 0) << gone.out;
  EXPECT_NE(gone.out.find("does not exist"), std::string::npos) << gone.out;
  const Outcome remove = run_bounded("remove " + q(index) + " f36");
  EXPECT_EQ(remove.code, 0) << remove.out;
  EXPECT_EQ(store::Bank::open(index, store::OpenMode::ReadOnly).list(), std::vector<std::string>{"f26"});
  EXPECT_EQ(run("verify " + q(index)).code, 0);
}

// --- readers during a commit ---------------------------------------------------------------------------

TEST_F(BankIdentity, ReadersInALoopDuringABuildNeverSeeATornSubject) {
  const fs::path bank = copy_of("f26.h5", dir_ / "bank.h5");
  // Two rows, one add at a time: f36 is committed while f36b is still being fitted, so readers meet the
  // bank between commits as well as during them. Both are f36 with the landmarks the shared bank holds
  // for it (no face detector: a fit of a second or so).
  const Outcome stored = run("info " + q(*shared_ / "f26_f36.h5") + " f36 --json");
  ASSERT_EQ(stored.code, 0) << stored.out;
  {
    std::ofstream landmarks(dir_ / "f36_landmarks.csv");
    landmarks.precision(9);
    landmarks << "name,x,y,z\n";
    const nlohmann::json points = nlohmann::json::parse(stored.out)["landmarks"];
    for (auto p = points.begin(); p != points.end(); ++p)
      landmarks << p.key() << "," << (*p)[0].get<double>() << "," << (*p)[1].get<double>() << ","
                << (*p)[2].get<double>() << "\n";
  }
  const std::string row = "," + testing::data_path("facefuns/f36.ply").string() + "," +
                          (dir_ / "f36_landmarks.csv").string() + "\n";
  std::ofstream(dir_ / "scans.csv") << "id,scan,landmarks\nf36" << row << "f36b" << row;
  ASSERT_EQ(run("reconstitute " + q(bank) + " --skin f26 -o " + q(dir_ / "reference.ply")).code, 0);
  const std::string reference = file_bytes(dir_ / "reference.ply");
  const std::string f26 = source_hash(bank, "f26");
  // The build in the background; its end is marked by a file.
  const std::string build = std::string(SKINBANK_EXE) + " build " + q(bank) + " --manifest " +
                            q(dir_ / "scans.csv") + " --jobs 1" + " > " + q(dir_ / "build.log") +
                            " 2>&1; echo $? > " + q(dir_ / "build.done");
  ASSERT_EQ(std::system(("(" + build + ") &").c_str()), 0);
  std::size_t reads = 0, refused = 0, saw_new = 0;
  std::vector<std::string> f36_seen;  // info of f36 whenever it was listed: all as committed at the end
  const auto start = std::chrono::steady_clock::now();
  for (int round = 0; !fs::exists(dir_ / "build.done") || round < 1; ++round) {
    ASSERT_LT(std::chrono::steady_clock::now() - start, std::chrono::minutes(5)) << "the build does not end";
    const Outcome list = run("list " + q(bank) + " --json");
    ++reads;
    if (list.code != 0) {
      ++refused;  // a read overlapping the commit's flush may be refused, never wrong
      EXPECT_EQ(list.code, 1) << list.out;
      continue;
    }
    const auto subjects = nlohmann::json::parse(list.out).at("subjects");
    ASSERT_TRUE(subjects.size() >= 1 && subjects.size() <= 3) << list.out;
    for (const auto& s : subjects) ASSERT_FALSE(s.contains("error")) << list.out;
    const Outcome info = run("info " + q(bank) + " f26 --json");
    ++reads;
    if (info.code == 0)
      EXPECT_EQ(nlohmann::json::parse(info.out)["source_hash"], f26) << info.out;
    else
      ++refused;
    bool has_f36 = false;
    for (const auto& subject : subjects) has_f36 = has_f36 || subject["id"] == "f36";
    if (has_f36) {
      ++saw_new;
      const Outcome f36 = run("info " + q(bank) + " f36 --json");
      ++reads;
      if (f36.code == 0) {
        f36_seen.push_back(f36.out);
      } else {
        ++refused;  // overlapping the next commit's flush: refused, never wrong
        EXPECT_EQ(f36.code, 1) << f36.out;
      }
    }
    const fs::path out = dir_ / ("r" + std::to_string(round) + ".ply");
    const Outcome r = run("reconstitute " + q(bank) + " --skin f26 -o " + q(out));
    ++reads;
    if (r.code == 0) {
      EXPECT_TRUE(file_bytes(out) == reference) << "round " << round << ": a torn f26";
    } else {
      ++refused;
      EXPECT_EQ(r.code, 1) << r.out;
    }
    fs::remove(out);
  }
  EXPECT_EQ(file_bytes(dir_ / "build.done"), "0\n") << file_bytes(dir_ / "build.log");
  EXPECT_EQ(run("verify " + q(bank)).code, 0);
  const std::string f36_final = run("info " + q(bank) + " f36 --json").out;
  for (const std::string& seen : f36_seen) EXPECT_EQ(seen, f36_final) << "f36 seen before it was whole";
  std::printf("readers during the build: %zu reads, %zu refused, %zu rounds saw f36\n", reads, refused,
              saw_new);
  EXPECT_LT(refused, reads);
}

// --- ids, manifests, names ------------------------------------------------------------------------------

TEST_F(BankIdentity, IdsThatNameFoldersAreRefusedBeforeAnyWork) {
  const fs::path bank = copy_of("f26.h5", dir_ / "bank.h5");
  const std::string before = file_bytes(bank);
  for (const char* id : {"..", "."}) {
    const Outcome r = run("rename " + q(bank) + " f26 " + id);
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("invalid subject id"), std::string::npos) << r.out;
  }
  EXPECT_TRUE(file_bytes(bank) == before);
  // An id refused before the fit: nothing of the fit (its landmarks file) is written.
  const Outcome add = run("add " + q(bank) + " " + q(testing::data_path("facefuns/f36.ply")) + " --id " +
                          q("a/b") + " --landmarks-out " + q(dir_ / "lm.csv"));
  EXPECT_EQ(add.code, 2) << add.out;  // a usage error: the value of --id
  EXPECT_NE(add.out.find("invalid subject id"), std::string::npos) << add.out;
  EXPECT_FALSE(fs::exists(dir_ / "lm.csv")) << "the id was checked only after the fit";
  EXPECT_TRUE(file_bytes(bank) == before);
}

TEST_F(BankIdentity, AManifestWithAByteOrderMarkReadsItsHeader) {
  const fs::path bank = copy_of("f26.h5", dir_ / "bank.h5");
  std::ofstream(dir_ / "bom.csv") << "\xEF\xBB\xBFid,scan\nf26,"
                                  << testing::data_path("facefuns/f26.ply").string() << "\n";
  const Outcome r = run("build " + q(bank) + " --manifest " + q(dir_ / "bom.csv"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("unknown column"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("skipped"), std::string::npos) << r.out;
}

TEST_F(BankIdentity, FileNamesThatAreNotUtf8GiveJsonNotAnException) {
  const fs::path bank = copy_of("f26.h5", dir_ / "b\xff.h5");
  const Outcome r = run("rename " + q(bank) + " f26 g26 --json");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("json.exception"), std::string::npos) << r.out;
  const Outcome e = run("export " + q(bank) + " --bases -o " + q(dir_ / "out\xfe"));
  EXPECT_EQ(e.code, 0) << e.out;
  EXPECT_EQ(e.out.find("json.exception"), std::string::npos) << e.out;
  EXPECT_TRUE(fs::exists(dir_ / "out\xfe" / "index.json"));
  for (const auto& entry : fs::directory_iterator(dir_ / "out\xfe"))
    EXPECT_NE(entry.path().extension(), ".partial") << entry.path();
}

// --- the shard deal -----------------------------------------------------------------------------------

TEST(ShardDeal, DependsOnTheManifestAloneNotOnWhichScansExist) {
  testing::TempDir dir;
  const auto manifest = [&](const std::string& name, const std::string& second) {
    std::ofstream(dir / name) << "id,scan\n"
                              << "f36," << testing::data_path("facefuns/f36.ply").string() << "\n"
                              << "f26," << second << "\n"
                              << "m56," << testing::data_path("facefuns/m56.ply").string() << "\n"
                              << "m18," << testing::data_path("facefuns/m18.ply").string() << "\n";
    return pipeline::read_build_manifest(dir / name, {});
  };
  const auto all = manifest("all.csv", testing::data_path("facefuns/f26.ply").string());
  const auto missing = manifest("missing.csv", (dir / "not-copied-yet.ply").string());
  ASSERT_FALSE(missing[1].add.has_value());
  std::vector<int> seen(all.size(), 0);
  for (unsigned k = 0; k < 3; ++k) {
    const pipeline::ShardSpec shard{k, 3};
    EXPECT_EQ(pipeline::deal_rows(all, shard), pipeline::deal_rows(missing, shard)) << "shard " << k;
    for (std::size_t row : pipeline::deal_rows(missing, shard)) ++seen[row];
  }
  EXPECT_EQ(seen, std::vector<int>(all.size(), 1)) << "a row built twice or never";
}

}  // namespace
}  // namespace skinbank
