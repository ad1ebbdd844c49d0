// Damaged banks: a flipped bit in stored data is a StoreError naming the dataset, never a crash or
// silently wrong numbers; a truncated file is refused at open.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <fstream>
#include <iterator>
#include <random>

#include "store/bank.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

struct ChunkPlace {
  haddr_t address = 0;
  hsize_t size = 0;
};

//! File address and stored size of chunk `index` of a dataset, read with plain HDF5.
ChunkPlace chunk_place(const std::filesystem::path& path, const std::string& dataset, hsize_t index) {
  ChunkPlace place;
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);
  H5Pclose(fapl);
  hid_t ds = H5Dopen2(file, dataset.c_str(), H5P_DEFAULT);
  hid_t space = H5Dget_space(ds);
  hsize_t offset[2] = {0, 0};
  unsigned filter_mask = 0;
  EXPECT_GE(H5Dget_chunk_info(ds, space, index, offset, &filter_mask, &place.address, &place.size), 0);
  EXPECT_EQ(filter_mask, 0u) << "every filter applied to the chunk";
  H5Sclose(space);
  H5Dclose(ds);
  H5Fclose(file);
  return place;
}

void flip_byte(const std::filesystem::path& path, std::uint64_t offset) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(std::streamoff(offset));
  char c = 0;
  f.get(c);
  f.seekp(std::streamoff(offset));
  f.put(char(c ^ 0x10));
}

class BankCorruption : public ::testing::Test {
 protected:
  void SetUp() override {
    Bank bank = Bank::create(path_, small_template());
    add_subject(bank, subject_);
  }
  TempDir dir_;
  std::filesystem::path path_ = dir_ / "bank.h5";
  SyntheticSubject subject_ = make_subject("x", 300000, 300000, 11);
};

TEST_F(BankCorruption, FlippedByteInASkinChunkIsAChecksumError) {
  const ChunkPlace chunk = chunk_place(path_, "/subjects/x/skin/uvd", 4);  // rows 65536..81919
  ASSERT_GT(chunk.size, 100u);
  flip_byte(path_, chunk.address + chunk.size / 2);

  Bank bank = Bank::open(path_, OpenMode::ReadOnly);
  SubjectReader reader = bank.open_subject("x");
  std::vector<SkinTuple> tuples(subject_.tuples.size());
  // Chunks 0 to 3 are intact and still read.
  reader.read_skin(0, std::span(tuples).first(65536));
  EXPECT_EQ(std::memcmp(tuples.data(), subject_.tuples.data(), 65536 * sizeof(SkinTuple)), 0);
  const std::string message = store_error_of([&] { reader.read_skin(0, tuples); });
  EXPECT_EQ(message,
            "checksum mismatch in /subjects/x/skin/uvd (" + path_.string() + "): the stored data is corrupt");
  // The faces are elsewhere and unharmed.
  std::vector<Tri> faces(subject_.faces.size());
  reader.read_faces(0, faces);
  EXPECT_TRUE(same_bytes(faces, subject_.faces));
}

TEST_F(BankCorruption, FlippedBytesAnywhereInTheBigDatasetsAreErrors) {
  const std::string pristine = [&] {
    std::ifstream in(path_, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  std::mt19937 rng(5);
  const std::vector<std::pair<std::string, hsize_t>> datasets = {{"/subjects/x/skin/triangle", 5},
                                                                 {"/subjects/x/skin/uvd", 5},
                                                                 {"/subjects/x/skin/mapped", 5},
                                                                 {"/subjects/x/unmapped/position", 1},
                                                                 {"/subjects/x/faces", 5}};
  int errors = 0, trials = 0;
  for (const auto& [name, chunks] : datasets) {
    for (int k = 0; k < 4; ++k, ++trials) {
      { std::ofstream(path_, std::ios::binary | std::ios::trunc) << pristine; }
      const ChunkPlace chunk = chunk_place(path_, name, rng() % chunks);
      flip_byte(path_, chunk.address + rng() % chunk.size);
      try {
        Bank bank = Bank::open(path_, OpenMode::ReadOnly);
        expect_subject_identical(bank, subject_);
        ADD_FAILURE() << "a flipped byte in " << name << " went unnoticed";
      } catch (const StoreError& e) {
        ++errors;
        EXPECT_NE(std::string(e.what()).find("checksum mismatch in " + name), std::string::npos) << e.what();
      }
    }
  }
  EXPECT_EQ(errors, trials);
}

TEST_F(BankCorruption, TruncatedBankIsRefusedAtOpen) {
  const auto size = std::filesystem::file_size(path_);
  std::filesystem::resize_file(path_, size / 2);
  const std::string message = store_error_of([&] { Bank::open(path_, OpenMode::ReadOnly); });
  EXPECT_EQ(message.rfind(path_.string() + ": cannot open bank", 0), 0u) << message;
  EXPECT_NE(message.find("truncated"), std::string::npos) << message;
}

}  // namespace
}  // namespace skinbank::store
