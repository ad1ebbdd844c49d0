// store::verify_bank: a sound bank passes; damage of every kind is reported, naming the subject and
// the dataset hit; random byte flips anywhere never crash it.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <random>

#include "store/bank.h"
#include "store/detail/attributes.h"
#include "store/verify.h"
#include "tests/common/stored_chunks.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

using skinbank::testing::file_bytes;
void put_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

using skinbank::testing::stored_chunks;
using skinbank::testing::StoredChunk;

bool names(const VerifyReport& r, const std::string& subject, const std::string& dataset) {
  return std::any_of(r.problems.begin(), r.problems.end(),
                     [&](const VerifyProblem& p) { return p.subject == subject && p.dataset == dataset; });
}

std::string describe(const VerifyReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += format_problem(p) + "\n";
  return s;
}

class BankVerify : public ::testing::Test {
 protected:
  void SetUp() override {
    Bank bank = Bank::create(path_, matching_template());
    add_subject(bank, a_);
    add_subject(bank, b_);
  }
  TempDir dir_;
  std::filesystem::path path_ = dir_ / "bank.h5";
  SyntheticSubject a_ = make_subject("a", 140000, 150000, 3);
  SyntheticSubject b_ = make_subject("b", 70000, 90000, 4);
};

TEST_F(BankVerify, SoundBankPassesAndEveryDatasetIsRead) {
  const VerifyReport r = verify_bank(path_);
  EXPECT_TRUE(r.ok()) << describe(r);
  EXPECT_EQ(r.subjects, 2u);
  EXPECT_EQ(r.datasets, 4u + 2 * 8u) << "template (4) and 8 datasets per subject";
  // Uncompressed bytes of the subjects' streamed data at least (tuples: 4 + 12 + 1, faces: 12).
  EXPECT_GE(r.bytes, (140000 + 70000) * 17ull + (150000 + 90000) * 12ull);
  EXPECT_TRUE(r.notes.empty());
}

TEST_F(BankVerify, ADatasetAddedByALaterLayoutIsCheckedGenerically) {
  {
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_file_locking(fapl, false, true);
    hid_t file = H5Fopen(path_.c_str(), H5F_ACC_RDWR, fapl);
    H5Pclose(fapl);
    const hsize_t dims[1] = {200000}, chunk[1] = {65536};
    hid_t space = H5Screate_simple(1, dims, nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 1, chunk);
    H5Pset_deflate(dcpl, 1);
    H5Pset_fletcher32(dcpl);
    hid_t ds =
        H5Dcreate2(file, "/subjects/a/outside_offset", H5T_IEEE_F32LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    std::vector<float> values(200000);
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = float(i) * 0.5f;
    H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    H5Dclose(ds);
    H5Pclose(dcpl);
    H5Sclose(space);
    H5Fclose(file);
  }
  const VerifyReport clean = verify_bank(path_);
  EXPECT_TRUE(clean.ok()) << describe(clean);
  EXPECT_EQ(clean.datasets, 4u + 2 * 8u + 1u);
  // A flipped byte in its second chunk is found although verify has no rule for it.
  StoredChunk target;
  for (const StoredChunk& c : stored_chunks(path_))
    if (c.dataset == "/subjects/a/outside_offset") target = c;  // the last one
  ASSERT_GT(target.size, 0u);
  std::string bytes = file_bytes(path_);
  bytes[target.address + target.size / 2] ^= 0x20;
  put_bytes(path_, bytes);
  const VerifyReport r = verify_bank(path_);
  EXPECT_TRUE(names(r, "a", "/subjects/a/outside_offset")) << describe(r);
  EXPECT_EQ(r.problems.size(), 1u) << describe(r);
}

TEST_F(BankVerify, RangeAndCountDamageBehindValidChecksumsIsFound) {
  // Rewritten through HDF5, so every checksum is valid: only the range and count checks can tell.
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  hid_t file = H5Fopen(path_.c_str(), H5F_ACC_RDWR, fapl);
  H5Pclose(fapl);
  const auto write_one = [&](const char* dataset, hsize_t row, hsize_t col, int cols, hid_t type,
                             const void* v) {
    hid_t ds = H5Dopen2(file, dataset, H5P_DEFAULT);
    hid_t fs = H5Dget_space(ds);
    const hsize_t start[2] = {row, col}, count[2] = {1, 1};
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t ms = H5Screate_simple(cols == 1 ? 1 : 2, count, nullptr);
    H5Dwrite(ds, type, ms, fs, H5P_DEFAULT, v);
    H5Sclose(ms);
    H5Sclose(fs);
    H5Dclose(ds);
  };
  std::uint64_t first_mapped = 0;
  while (!a_.tuples[first_mapped].mapped()) ++first_mapped;
  const std::uint32_t far_triangle = 120u << 4;  // the domain has 120 * 4^2 triangles
  write_one("/subjects/a/skin/triangle", first_mapped, 0, 1, H5T_NATIVE_UINT32, &far_triangle);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::uint64_t second_mapped = first_mapped + 1;
  while (!a_.tuples[second_mapped].mapped()) ++second_mapped;
  write_one("/subjects/a/skin/uvd", second_mapped, 2, 3, H5T_NATIVE_FLOAT, &nan);
  const std::uint32_t far_vertex = 70000;
  write_one("/subjects/b/faces", 5, 1, 3, H5T_NATIVE_UINT32, &far_vertex);
  const std::uint8_t two = 2;
  write_one("/subjects/b/skin/mapped", 9, 0, 1, H5T_NATIVE_UINT8, &two);
  // b's mapped_count one too high: the rows no longer add up.
  hid_t g = H5Gopen2(file, "/subjects/b", H5P_DEFAULT);
  hid_t attr = H5Aopen(g, "mapped_count", H5P_DEFAULT);
  const std::uint64_t wrong = b_.info().mapped_count + 1;
  H5Awrite(attr, H5T_NATIVE_UINT64, &wrong);
  H5Aclose(attr);
  H5Gclose(g);
  H5Fclose(file);

  const VerifyReport r = verify_bank(path_);
  const std::string text = describe(r);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(text.find("subject 'a': /subjects/a/skin/triangle: row " + std::to_string(first_mapped) +
                      ": domain triangle 1920 is not below the domain's 1920 triangles"),
            std::string::npos)
      << text;
  EXPECT_TRUE(names(r, "a", "/subjects/a/skin/uvd")) << text;
  EXPECT_NE(text.find("subject 'b': /subjects/b/faces: row 5: index 70000 is not below the 70000"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("subject 'b': /subjects/b/skin/mapped: row 9: flag 2 is neither 0 nor 1"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("subject 'b': /subjects/b/skin/triangle: " + std::to_string(b_.info().mapped_count) +
                      " rows are mapped but attribute mapped_count is " + std::to_string(wrong)),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("/subjects/b/unmapped/vertex: has " +
                      std::to_string(b_.info().vertex_count - b_.info().mapped_count) + " rows"),
            std::string::npos)
      << text;
}

TEST_F(BankVerify, AFlippedByteInAnyStoredChunkNamesItsSubjectAndDataset) {
  const std::string pristine = file_bytes(path_);
  const std::vector<StoredChunk> chunks = stored_chunks(path_);
  ASSERT_GT(chunks.size(), 20u);
  std::mt19937 rng(8);
  std::map<std::string, int> hits;
  for (int trial = 0; trial < 40; ++trial) {
    const StoredChunk& c = chunks[rng() % chunks.size()];
    const std::uint64_t offset = c.address + rng() % c.size;
    std::string bytes = pristine;
    bytes[offset] = char(bytes[offset] ^ (1 << (rng() % 8)));
    put_bytes(path_, bytes);
    const VerifyReport r = verify_bank(path_);
    const std::string subject = c.dataset.substr(10, c.dataset.find('/', 10) - 10);
    EXPECT_TRUE(names(r, subject, c.dataset)) << "byte " << offset << " in " << c.dataset << "\n"
                                              << describe(r);
    // Nothing else is blamed.
    for (const auto& p : r.problems) EXPECT_EQ(p.dataset, c.dataset) << format_problem(p);
    ++hits[c.dataset];
  }
  EXPECT_GE(hits.size(), 10u) << "the trials spread over the datasets";
}

TEST_F(BankVerify, RandomByteFlipsAnywhereAreReportedOrHarmlessNeverACrash) {
  // Any offset of the file: metadata, chunks, free space. verify must not crash or throw; when it
  // passes, every subject still reads back exactly as written (the flip hit bytes nothing uses).
  const std::string pristine = file_bytes(path_);
  std::mt19937 rng(88);
  int reported = 0, harmless = 0;
  for (int trial = 0; trial < 80; ++trial) {
    std::string bytes = pristine;
    const std::size_t offset = rng() % bytes.size();
    bytes[offset] = char(bytes[offset] ^ (1 + rng() % 255));
    put_bytes(path_, bytes);
    VerifyReport r;
    ASSERT_NO_THROW(r = verify_bank(path_)) << "byte " << offset;
    if (!r.ok()) {
      ++reported;
      continue;
    }
    ++harmless;
    SCOPED_TRACE("verify passed after a flip of byte " + std::to_string(offset));
    Bank bank = Bank::open(path_, OpenMode::ReadOnly);
    expect_subject_identical(bank, a_);
    expect_subject_identical(bank, b_);
  }
  std::cout << "random flips: " << reported << " reported by verify, " << harmless << " harmless\n";
  EXPECT_GT(reported, 40);
}

TEST(BankVerifyFile, NotABankOrNewerLayoutIsReportedAtTheRoot) {
  TempDir dir;
  const auto path = dir / "x.h5";
  std::ofstream(path) << "not hdf5 at all";
  VerifyReport r = verify_bank(path);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].dataset, "/");
  EXPECT_NE(r.problems[0].message.find("not an HDF5 file"), std::string::npos) << r.problems[0].message;

  const auto bank = dir / "bank.h5";
  { Bank::create(bank, small_template()); }
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  hid_t file = H5Fopen(bank.c_str(), H5F_ACC_RDWR, fapl);
  H5Pclose(fapl);
  hid_t attr = H5Aopen(file, "layout_version", H5P_DEFAULT);
  const std::int32_t v = 2;
  H5Awrite(attr, H5T_NATIVE_INT32, &v);
  H5Aclose(attr);
  H5Fclose(file);
  r = verify_bank(bank);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].message.find("has layout_version 2, newer than this skinbank reads"),
            std::string::npos)
      << r.problems[0].message;
}

// The summary attribute commit writes is what info reads; a bank without it (older banks) reads the
// same from the attributes; a summary that names another id is passed over; verify compares the two.
TEST_F(BankVerify, SummaryIsReadWhenItAgreesAndCheckedAgainstTheAttributes) {
  const SubjectInfo before = Bank::open(path_, OpenMode::ReadOnly).info("a");
  const detail::Where where{path_.string(), "/subjects/a"};
  const auto edit = [&](const char* group_path, const std::function<void(hid_t)>& change) {
    const hid_t file = H5Fopen(path_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t g = H5Gopen2(file, group_path, H5P_DEFAULT);
    change(g);
    detail::write_string_attribute(g, detail::kAttributesChecksum, detail::attributes_checksum(g, where),
                                   where);
    H5Gclose(g);
    H5Fclose(file);
  };
  std::string summary;
  edit("/subjects/a", [&](hid_t g) {
    ASSERT_GT(H5Aexists(g, "summary"), 0);
    summary = detail::read_string_attribute(g, "summary", where);
    ASSERT_GE(H5Adelete(g, "summary"), 0);
  });
  {
    const SubjectInfo after = Bank::open(path_, OpenMode::ReadOnly).info("a");
    expect_same_info(after, before);
    EXPECT_EQ(after.created_utc, before.created_utc);
    EXPECT_EQ(after.parameters_json, before.parameters_json);
    const VerifyReport r = verify_bank(path_);
    EXPECT_TRUE(r.ok()) << describe(r);
  }
  // The summary back, with another mapped count than the attribute's.
  const std::string count = "\"mapped_count\":" + std::to_string(before.mapped_count);
  ASSERT_NE(summary.find(count), std::string::npos) << summary;
  std::string wrong = summary;
  wrong.replace(wrong.find(count), count.size(),
                "\"mapped_count\":" + std::to_string(before.mapped_count - 1));
  edit("/subjects/a", [&](hid_t g) { detail::write_string_attribute(g, "summary", wrong, where); });
  EXPECT_EQ(Bank::open(path_, OpenMode::ReadOnly).info("a").mapped_count, before.mapped_count - 1);
  const VerifyReport r = verify_bank(path_);
  EXPECT_NE(
      describe(r).find("subject 'a': /subjects/a: attribute summary disagrees with attribute mapped_count"),
      std::string::npos)
      << describe(r);
  // An id attribute changed by a tool that did not know of the summary: the summary is passed over.
  edit("/subjects/b", [&](hid_t g) { detail::write_string_attribute(g, "id", "renamed", where); });
  EXPECT_EQ(Bank::open(path_, OpenMode::ReadOnly).info("b").id, "renamed");
}

}  // namespace
}  // namespace skinbank::store
