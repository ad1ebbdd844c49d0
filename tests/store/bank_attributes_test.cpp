// Subject attributes: stored as fixed-length strings (HDF5 1.10's H5Ocopy crashes on a group with
// several variable-length ones) while older variable-length ones still read; a checksum over all of
// them written at commit, so verify reports an attribute edited afterwards; verify's value ranges;
// declared rows that are not stored; a 0-byte file as a new bank; the lock file never followed.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>

#include "store/bank.h"
#include "store/verify.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

std::string describe(const VerifyReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += format_problem(p) + "\n";
  for (const auto& n : r.notes) s += "note: " + n + "\n";
  return s;
}

//! An open /subjects/<id> group of the bank (read-write, HDF5 directly), closed with the file.
class RawSubject {
 public:
  RawSubject(const std::filesystem::path& bank, const std::string& id) {
    file_ = H5Fopen(bank.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    group_ = H5Gopen2(file_, ("/subjects/" + id).c_str(), H5P_DEFAULT);
  }
  ~RawSubject() {
    H5Gclose(group_);
    H5Fclose(file_);
  }
  hid_t file() const { return file_; }
  hid_t group() const { return group_; }
  void write(const char* name, hid_t type, const void* value) const {
    hid_t attr = H5Aopen(group_, name, H5P_DEFAULT);
    ASSERT_GE(attr, 0) << name;
    EXPECT_GE(H5Awrite(attr, type, value), 0);
    H5Aclose(attr);
  }
  //! Replaces a string attribute by a variable-length one (as banks before fixed-length strings had).
  void write_variable_string(const char* name, const std::string& value) const {
    H5Adelete(group_, name);
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    H5Tset_cset(type, H5T_CSET_UTF8);
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t attr = H5Acreate2(group_, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    const char* text = value.c_str();
    EXPECT_GE(H5Awrite(attr, type, &text), 0);
    H5Aclose(attr);
    H5Sclose(space);
    H5Tclose(type);
  }

 private:
  hid_t file_ = -1, group_ = -1;
};

class BankAttributes : public ::testing::Test {
 protected:
  void SetUp() override {
    subject_.header.info.parameters_json = R"({"max_offset":0.02,"note":"µm"})";
    Bank bank = Bank::create(path_, matching_template());
    add_subject(bank, subject_);
  }
  bool has_problem(const VerifyReport& r, const std::string& text) const {
    return describe(r).find(text) != std::string::npos;
  }
  TempDir dir_;
  std::filesystem::path path_ = dir_ / "bank.h5";
  SyntheticSubject subject_ = make_subject("a", 20000, 30000, 7);
};

TEST_F(BankAttributes, StringAttributesAreFixedLengthAndReadBack) {
  {
    const RawSubject raw(path_, "a");
    for (const char* name : {"id", "source_file", "source_hash", "parameters", "tool_version", "created_utc",
                             "attributes_checksum"}) {
      hid_t attr = H5Aopen(raw.group(), name, H5P_DEFAULT);
      ASSERT_GE(attr, 0) << name;
      hid_t type = H5Aget_type(attr);
      EXPECT_EQ(H5Tget_class(type), H5T_STRING) << name;
      EXPECT_EQ(H5Tis_variable_str(type), 0) << name;
      EXPECT_EQ(H5Tget_cset(type), H5T_CSET_UTF8) << name;
      H5Tclose(type);
      H5Aclose(attr);
    }
  }
  const Bank bank = Bank::open(path_, OpenMode::ReadOnly);
  expect_same_info(bank.info("a"), subject_.info());
}

TEST_F(BankAttributes, VariableLengthStringsOfOlderBanksStillRead) {
  {
    const RawSubject raw(path_, "a");
    raw.write_variable_string("source_file", "old.ply");
    H5Adelete(raw.group(), "attributes_checksum");  // older banks have none
    H5Adelete(raw.group(), "summary");              // nor this
  }
  const Bank bank = Bank::open(path_, OpenMode::ReadOnly);
  EXPECT_EQ(bank.info("a").source_file, "old.ply");
  const VerifyReport r = verify_bank(path_);
  EXPECT_TRUE(r.ok()) << describe(r);
  EXPECT_TRUE(has_problem(r, "note: subject 'a' has no attribute attributes_checksum")) << describe(r);
}

TEST_F(BankAttributes, H5copyCopiesASubjectGroup) {
  if (!std::filesystem::exists("/usr/bin/h5copy")) GTEST_SKIP() << "h5copy is not installed";
  const std::filesystem::path copy = dir_ / "copy.h5";
  const std::string cmd = "/usr/bin/h5copy -i '" + path_.string() + "' -o '" + copy.string() +
                          "' -s /subjects/a -d /a > /dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  hid_t file = H5Fopen(copy.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  EXPECT_GT(H5Aexists_by_name(file, "/a", "parameters", H5P_DEFAULT), 0);
  H5Fclose(file);
}

TEST_F(BankAttributes, EveryAttributeEditedAfterCommitFailsTheChecksum) {
  const auto original = [&] {
    std::ifstream in(path_, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  const std::vector<std::pair<std::string, std::function<void(const RawSubject&)>>> edits = {
      {"source_hash",
       [](const RawSubject& r) { r.write_variable_string("source_hash", "xxh3-64:0000000000000000"); }},
      {"parameters",
       [](const RawSubject& r) { r.write_variable_string("parameters", R"({"max_offset":0.5})"); }},
      {"fit_rms",
       [](const RawSubject& r) {
         const double v = 0.5;
         r.write("fit_rms", H5T_NATIVE_DOUBLE, &v);
       }},
      {"translation",
       [](const RawSubject& r) {
         const double t[3] = {1.5, -2.25, 1e-299};
         r.write("to_scan_translation", H5T_NATIVE_DOUBLE, t);
       }},
      {"an added attribute",
       [](const RawSubject& r) {
         hid_t space = H5Screate(H5S_SCALAR);
         hid_t attr = H5Acreate2(r.group(), "extra", H5T_NATIVE_INT, space, H5P_DEFAULT, H5P_DEFAULT);
         const int one = 1;
         H5Awrite(attr, H5T_NATIVE_INT, &one);
         H5Aclose(attr);
         H5Sclose(space);
       }},
  };
  ASSERT_TRUE(verify_bank(path_).ok());
  for (const auto& [what, edit] : edits) {
    std::ofstream(path_, std::ios::binary | std::ios::trunc) << original;
    edit(RawSubject(path_, "a"));
    const VerifyReport r = verify_bank(path_);
    EXPECT_TRUE(has_problem(r, "subject 'a': /subjects/a: the attributes do not match their checksum"))
        << what << "\n"
        << describe(r);
  }
}

TEST_F(BankAttributes, VerifyChecksTheValuesOfTheSimilarityAndTheOffsets) {
  {
    const RawSubject raw(path_, "a");
    const double zero = 0, rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 2}, translation[3] = {INFINITY, 0, 0};
    raw.write("to_scan_scale", H5T_NATIVE_DOUBLE, &zero);
    raw.write("to_scan_rotation", H5T_NATIVE_DOUBLE, rotation);
    raw.write("to_scan_translation", H5T_NATIVE_DOUBLE, translation);
    // d of the first mapped tuple far beyond max_offset times the base's diagonal (about 3.4).
    std::size_t row = 0;
    while (!subject_.tuples[row].mapped()) ++row;
    hid_t ds = H5Dopen2(raw.file(), "/subjects/a/skin/uvd", H5P_DEFAULT);
    hid_t fs = H5Dget_space(ds);
    const hsize_t start[2] = {row, 2}, count[2] = {1, 1};
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t ms = H5Screate_simple(2, count, nullptr);
    const float d = 1e38f;
    EXPECT_GE(H5Dwrite(ds, H5T_NATIVE_FLOAT, ms, fs, H5P_DEFAULT, &d), 0);
    H5Sclose(ms);
    H5Sclose(fs);
    H5Dclose(ds);
  }
  const VerifyReport r = verify_bank(path_);
  EXPECT_TRUE(has_problem(r, "attribute to_scan_scale is 0.000000, not a finite positive number"))
      << describe(r);
  EXPECT_TRUE(has_problem(r, "attribute to_scan_rotation is not an orthonormal 3x3 matrix")) << describe(r);
  EXPECT_TRUE(has_problem(r, "attribute to_scan_translation is not finite")) << describe(r);
  EXPECT_TRUE(has_problem(r, "/subjects/a/skin/uvd: row ")) << describe(r);
  EXPECT_TRUE(has_problem(r, "exceeds max_offset 0.02")) << describe(r);
  // The reader refuses the tuple too, rather than handing out a face 1e38 wide.
  const Bank bank = Bank::open(path_, OpenMode::ReadOnly);
  SubjectReader reader = bank.open_subject("a");
  std::vector<SkinTuple> tuples(subject_.tuples.size());
  EXPECT_NE(store_error_of([&] { reader.read_skin(0, tuples); }).find("beyond the max_offset"),
            std::string::npos);
}

TEST_F(BankAttributes, DeeplyNestedParametersAreAProblemNotACrash) {
  {
    const RawSubject raw(path_, "a");
    raw.write_variable_string("parameters", std::string(100000, '[') + std::string(100000, ']'));
  }
  const VerifyReport r = verify_bank(path_);
  EXPECT_TRUE(has_problem(r, "JSON nested deeper than 64 levels")) << describe(r).substr(0, 2000);
  const Bank bank = Bank::open(path_, OpenMode::ReadOnly);
  EXPECT_NO_THROW(bank.open_subject("a"));
}

TEST_F(BankAttributes, RowsDeclaredButNotStoredAreRefusedBeforeAnyRead) {
  const std::uint64_t huge = std::uint64_t(1) << 40;
  {
    const RawSubject raw(path_, "a");
    H5Ldelete(raw.group(), "faces", H5P_DEFAULT);
    const hsize_t dims[2] = {huge, 3}, chunk[2] = {16384, 3};
    hid_t space = H5Screate_simple(2, dims, nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    hid_t ds = H5Dcreate2(raw.group(), "faces", H5T_STD_U32LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Dclose(ds);
    H5Pclose(dcpl);
    H5Sclose(space);
    raw.write("triangle_count", H5T_NATIVE_UINT64, &huge);
    H5Adelete(raw.group(), "summary");  // read in place of the attributes, it would still say the old count
  }
  const auto start = std::chrono::steady_clock::now();
  const Bank bank = Bank::open(path_, OpenMode::ReadOnly);
  const std::string message = store_error_of([&] { bank.open_subject("a"); });
  EXPECT_NE(message.find("/subjects/a/faces declares 1099511627776 rows in 67108864 chunks but 0 are stored"),
            std::string::npos)
      << message;
  EXPECT_FALSE(verify_bank(path_).ok());
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
}

TEST(BankFile, AnEmptyFileIsANewBank) {
  TempDir dir;
  const std::filesystem::path path = dir / "tmp.h5";
  EXPECT_TRUE(Bank::is_new(path));
  std::ofstream(path).close();
  EXPECT_TRUE(Bank::is_new(path));
  {
    Bank bank = Bank::open_or_create(path, matching_template());
    add_subject(bank, make_subject("a", 1000, 1000, 1));
  }
  EXPECT_FALSE(Bank::is_new(path));
  EXPECT_EQ(Bank::open(path, OpenMode::ReadOnly).list(), std::vector<std::string>{"a"});
  std::ofstream(dir / "x.h5") << "not empty";
  EXPECT_FALSE(Bank::is_new(dir / "x.h5"));
  EXPECT_THROW(Bank::create(dir / "x.h5", matching_template()), StoreError);
}

TEST(BankFile, TheLockFileIsNeverWrittenThroughALink) {
  TempDir dir;
  const std::filesystem::path path = dir / "bank.h5", victim = dir / "victim.txt";
  Bank::create(path, matching_template());
  std::ofstream(victim) << "precious";
  std::filesystem::create_symlink(victim, path.string() + ".lock");
  EXPECT_NE(store_error_of([&] { Bank::open(path, OpenMode::ReadWrite); }).find("is a symbolic link"),
            std::string::npos);
  std::filesystem::remove(path.string() + ".lock");
  std::filesystem::create_hard_link(victim, path.string() + ".lock");
  EXPECT_NE(
      store_error_of([&] { Bank::open(path, OpenMode::ReadWrite); }).find("not a plain file of its own"),
      std::string::npos);
  std::ifstream in(victim);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "precious");
  std::filesystem::remove(path.string() + ".lock");
  EXPECT_NO_THROW(Bank::open(path, OpenMode::ReadWrite));
}

}  // namespace
}  // namespace skinbank::store
