// libFuzzer harness of `verify` and the readers behind `reconstitute` on structure-mutated banks: each
// edit of the input changes the seed bank's layout through HDF5 (tests/fuzz/bank_edits.h): a link
// deleted, a dataset replaced by one declaring other rows (with no data stored, contiguous or
// chunked), resized, given another element type, replaced by a group or a hard or soft link to
// another object, or one element overwritten. Every checksum stays valid; reading and verifying
// the result must end in a skinbank Error at worst, never a crash, a hang or an unbounded
// allocation.
//   input: repeated [operation u8][target u8][other u8][a u32][b u32]
#include <cstdint>
#include <string>
#include <vector>

#include "tests/fuzz/bank_edits.h"
#include "tests/fuzz/read_bank.h"

using namespace skinbank;

namespace {

constexpr const char* kTargets[] = {
    "/subjects/a/base/vertices",
    "/subjects/a/base/faces",
    "/subjects/a/skin/triangle",
    "/subjects/a/skin/uvd",
    "/subjects/a/skin/mapped",
    "/subjects/a/unmapped/vertex",
    "/subjects/a/unmapped/position",
    "/subjects/a/faces",
    "/subjects/b/skin/triangle",
    "/subjects/b/skin/uvd",
    "/subjects/b/faces",
    "/subjects/b/base/vertices",
    "/template/vertices",
    "/template/faces",
    "/template/landmark_names",
    "/template/landmark_vertices",
    "/subjects/a",
    "/subjects/a/skin",
    "/subjects/b",
    "/subjects",
    "/template",
    "/staging",
    "/subjects/a/correction",
    "/subjects/a/two_stage",
};

//! The dataset's columns (1 for a 1-D dataset), its element type and its chunk rows (0: contiguous).
struct Shape {
  hsize_t cols = 1;
  hid_t type = -1;
  hsize_t chunk = 0;
};

Shape shape_of(hid_t file, const char* path) {
  Shape s;
  const hid_t ds = H5Dopen2(file, path, H5P_DEFAULT);
  if (ds < 0) return s;
  const hid_t space = H5Dget_space(ds);
  hsize_t dims[2] = {0, 1};
  if (H5Sget_simple_extent_ndims(space) == 2) {
    H5Sget_simple_extent_dims(space, dims, nullptr);
    s.cols = dims[1];
  }
  H5Sclose(space);
  s.type = H5Dget_type(ds);
  const hid_t dcpl = H5Dget_create_plist(ds);
  hsize_t chunk[2] = {0, 0};
  if (H5Pget_layout(dcpl) == H5D_CHUNKED && H5Pget_chunk(dcpl, 2, chunk) > 0) s.chunk = chunk[0];
  H5Pclose(dcpl);
  H5Dclose(ds);
  return s;
}

//! Replaces the dataset at path by an empty one of `rows` rows (nothing stored).
void replace_dataset(hid_t file, const char* path, const Shape& s, hid_t type, hsize_t rows, bool chunked) {
  H5Ldelete(file, path, H5P_DEFAULT);
  const hsize_t dims[2] = {rows, s.cols}, max[2] = {H5S_UNLIMITED, s.cols};
  const int rank = s.cols > 1 ? 2 : 1;
  const hid_t space = H5Screate_simple(rank, dims, chunked ? max : nullptr);
  const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  if (chunked) {
    const hsize_t chunk[2] = {s.chunk ? s.chunk : 16384, s.cols};
    H5Pset_chunk(dcpl, rank, chunk);
  }
  const hid_t ds = H5Dcreate2(file, path, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (ds >= 0) H5Dclose(ds);
  H5Pclose(dcpl);
  H5Sclose(space);
}

void edit(hid_t file, std::uint8_t operation, const char* target, const char* other, std::uint32_t a,
          std::uint32_t b) {
  const Shape s = shape_of(file, target);
  // A row count from a and b: small, near the real ones, or up to 2^63.
  const hsize_t rows = (b & 0x80) ? hsize_t(a) << (b % 32) : hsize_t(a % 100000);
  switch (operation % 8) {
    case 0:
      H5Ldelete(file, target, H5P_DEFAULT);
      break;
    case 1:
    case 2:
      if (s.type >= 0) replace_dataset(file, target, s, s.type, rows, operation % 8 == 1);
      break;
    case 3:
      if (s.type >= 0) {  // resize a chunked dataset (the seed's streamed datasets are)
        const hid_t ds = H5Dopen2(file, target, H5P_DEFAULT);
        const hsize_t dims[2] = {rows, s.cols};
        H5Dset_extent(ds, dims);
        H5Dclose(ds);
      }
      break;
    case 4:
      if (s.type >= 0) {  // one element overwritten with the raw bits of b
        const hid_t ds = H5Dopen2(file, target, H5P_DEFAULT);
        const hid_t fs = H5Dget_space(ds);
        hsize_t dims[2] = {0, 1};
        H5Sget_simple_extent_dims(fs, dims, nullptr);
        if (dims[0] > 0) {
          const hsize_t start[2] = {a % dims[0], (b >> 8) % s.cols}, count[2] = {1, 1};
          const int rank = H5Sget_simple_extent_ndims(fs);
          H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr);
          const hid_t ms = H5Screate_simple(rank, count, nullptr);
          const hid_t native = H5Tget_class(s.type) == H5T_FLOAT ? H5T_NATIVE_FLOAT : H5T_NATIVE_UINT32;
          if (H5Tget_class(s.type) != H5T_STRING) H5Dwrite(ds, native, ms, fs, H5P_DEFAULT, &b);
          H5Sclose(ms);
        }
        H5Sclose(fs);
        H5Dclose(ds);
      }
      break;
    case 5:
      if (s.type >= 0)  // another element type, same shape
        replace_dataset(file, target, s, H5Tget_class(s.type) == H5T_FLOAT ? H5T_STD_U32LE : H5T_IEEE_F32LE,
                        rows, (b & 1) != 0);
      break;
    case 6:  // a hard link to another object in its place
      H5Ldelete(file, target, H5P_DEFAULT);
      H5Lcreate_hard(file, other, file, target, H5P_DEFAULT, H5P_DEFAULT);
      break;
    case 7:  // a group, or a soft link (cycles included)
      H5Ldelete(file, target, H5P_DEFAULT);
      if (b & 1) {
        H5Lcreate_soft(other, file, target, H5P_DEFAULT, H5P_DEFAULT);
      } else {
        const hid_t g = H5Gcreate2(file, target, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        if (g >= 0) H5Gclose(g);
      }
      break;
  }
  if (s.type >= 0) H5Tclose(s.type);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch_file(".h5");
  const hid_t file = fuzz::open_seed_copy(path);
  fuzz::InputBytes in(data, size);
  for (int edits = 0; !in.done() && edits < 8; ++edits) {
    const std::uint8_t operation = in.u8();
    const char* target = kTargets[in.u8() % std::size(kTargets)];
    const char* other = kTargets[in.u8() % std::size(kTargets)];
    const std::uint32_t a = in.u32(), b = in.u32();
    edit(file, operation, target, other, a, b);
  }
  H5Fclose(file);
  fuzz::read_and_verify(path);
  return 0;
}
