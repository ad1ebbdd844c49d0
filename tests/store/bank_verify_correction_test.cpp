// store::verify_bank on the optional per-subject groups correction/ and two_stage/:
// a sound subject with them passes, every value-range and count check finds its damage behind valid
// checksums (values rewritten through HDF5), naming the subject, the dataset and the problem, and a
// two-stage subject's skin is checked against the simplified model's domain.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <limits>

#include "store/bank.h"
#include "store/verify.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

//! A consistent correction record of the tuples `tuples` (rows of unmapped_* = their unmapped ones):
//! the first half of the unmapped ones holes in two clusters (alternating), the rest outside; the
//! first four mapped vertices the centers.
CorrectionRecord correction_for(const std::vector<SkinTuple>& tuples, const std::vector<Vec3f>& positions) {
  CorrectionRecord c;
  c.neighbours = 12;
  std::uint32_t unmapped = 0;
  for (const SkinTuple& t : tuples) unmapped += !t.mapped();
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < tuples.size(); ++i) {
    if (tuples[i].mapped()) {
      if (c.center_vertex.size() < 4) {
        c.center_vertex.push_back(i);
        c.center_position.push_back(positions.empty() ? Vec3f{float(i), 1, 2} : positions[i]);
        c.center_tuple.push_back(tuples[i]);
      }
      continue;
    }
    const bool hole = k < unmapped / 2;
    c.unmapped_covered.push_back(hole ? 1 : 0);
    c.unmapped_cluster.push_back(hole ? k % 2 : CorrectionRecord::kOutside);
    ++k;
  }
  c.cluster_start = {0, 2, 3};
  c.cluster_centers = {0, 2, 1};
  c.outside_centers = {1, 3};
  return c;
}

std::string describe(const VerifyReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += format_problem(p) + "\n";
  return s;
}

//! Direct HDF5 access to the bank, to damage it with valid checksums.
class RawBank {
 public:
  explicit RawBank(const std::filesystem::path& path) {
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_file_locking(fapl, false, true);
    file_ = H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl);
    H5Pclose(fapl);
  }
  ~RawBank() { H5Fclose(file_); }
  RawBank(const RawBank&) = delete;
  RawBank& operator=(const RawBank&) = delete;
  bool ok() const { return file_ >= 0; }

  //! Overwrites element (row, col) of a dataset of `cols` columns.
  template <class T>
  void put(const std::string& dataset, hsize_t row, hsize_t col, int cols, T value) {
    hid_t ds = H5Dopen2(file_, dataset.c_str(), H5P_DEFAULT);
    ASSERT_GE(ds, 0) << dataset;
    hid_t fs = H5Dget_space(ds);
    const hsize_t start[2] = {row, col}, count[2] = {1, 1};
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t ms = H5Screate_simple(cols == 1 ? 1 : 2, count, nullptr);
    EXPECT_GE(H5Dwrite(ds, native<T>(), ms, fs, H5P_DEFAULT, &value), 0) << dataset;
    H5Sclose(ms);
    H5Sclose(fs);
    H5Dclose(ds);
  }
  template <class T>
  T get(const std::string& dataset, hsize_t row) {
    T value{};
    hid_t ds = H5Dopen2(file_, dataset.c_str(), H5P_DEFAULT);
    hid_t fs = H5Dget_space(ds);
    const hsize_t start[1] = {row}, count[1] = {1};
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t ms = H5Screate_simple(1, count, nullptr);
    H5Dread(ds, native<T>(), ms, fs, H5P_DEFAULT, &value);
    H5Sclose(ms);
    H5Sclose(fs);
    H5Dclose(ds);
    return value;
  }
  //! Replaces a dataset by one of `rows` rows (of `cols` columns) holding `values` (cycled).
  template <class T>
  void replace(const std::string& dataset, hsize_t rows, int cols, const std::vector<T>& values) {
    ASSERT_GE(H5Ldelete(file_, dataset.c_str(), H5P_DEFAULT), 0) << dataset;
    const hsize_t dims[2] = {rows, hsize_t(cols)};
    hid_t space = H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr);
    hid_t ds = H5Dcreate2(file_, dataset.c_str(), native<T>(), space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<T> data(rows * hsize_t(cols));
    for (std::size_t i = 0; i < data.size(); ++i) data[i] = values[i % values.size()];
    EXPECT_GE(H5Dwrite(ds, native<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0) << dataset;
    H5Dclose(ds);
    H5Sclose(space);
  }
  void remove(const std::string& object) {
    ASSERT_GE(H5Ldelete(file_, object.c_str(), H5P_DEFAULT), 0) << object;
  }
  void set_uint32_attribute(const std::string& object, const char* name, std::uint32_t value) {
    // Through the object (H5Aopen_by_name's handle fails to write here: "can't locate open attribute").
    hid_t obj = H5Oopen(file_, object.c_str(), H5P_DEFAULT);
    ASSERT_GE(obj, 0) << object;
    hid_t attr = H5Aopen(obj, name, H5P_DEFAULT);
    EXPECT_GE(attr, 0) << object << " " << name;
    EXPECT_GE(H5Awrite(attr, H5T_NATIVE_UINT32, &value), 0) << object << " " << name;
    H5Aclose(attr);
    H5Oclose(obj);
  }
  void remove_attribute(const std::string& object, const char* name) {
    ASSERT_GE(H5Adelete_by_name(file_, object.c_str(), name, H5P_DEFAULT), 0) << object << " " << name;
  }

 private:
  template <class T>
  static hid_t native() {
    if constexpr (std::is_same_v<T, float>) return H5T_NATIVE_FLOAT;
    if constexpr (std::is_same_v<T, std::uint8_t>) return H5T_NATIVE_UINT8;
    if constexpr (std::is_same_v<T, std::uint32_t>) return H5T_NATIVE_UINT32;
    return H5T_NATIVE_UINT64;
  }
  hid_t file_ = -1;
};

class BankVerifyOptionalGroups : public ::testing::Test {
 protected:
  void SetUp() override {
    // "c": one-stage with correction data. "t": two-stage (a simplified model of 30 vertices and 100
    // faces, one Loop level: its domain has 400 triangles, fewer than the base domain's 1,920, and the
    // skin refers to them), with the simplified model's correction and its own.
    for (SkinTuple& t : t_.tuples)
      if (t.mapped()) t.triangle %= 400;
    two_.levels = 1;
    for (std::uint32_t i = 0; i < 30; ++i) two_.simplified.vertices.push_back({float(i), float(i * i), 1});
    for (std::uint32_t i = 0; i < 100; ++i)
      two_.simplified.faces.push_back({i % 30, (i + 1) % 30, (i + 7) % 30});
    two_.tuples.resize(30);
    for (std::uint32_t i = 0; i < 30; ++i)
      if (i % 3) two_.tuples[i] = {i * 50, 0.25f, 0.25f, 0.5f};  // base-domain triangles < 1,920
    two_.correction = correction_for(two_.tuples, two_.simplified.vertices);
    // Two clusters with one center each (the CSR ranges [0, 1) and [1, 2)).
    two_.correction.cluster_start = {0, 1, 2};
    two_.correction.cluster_centers = {0, 1};
    two_.correction.outside_centers = {2, 3};

    Bank bank = Bank::create(path_, matching_template());
    {
      SubjectWriter w = bank.begin_subject(c_.header, false);
      append_all(w, c_, [] {});
      w.write_correction(correction_);
      w.commit(c_.info());
    }
    {
      SubjectWriter w = bank.begin_subject(t_.header, false);
      append_all(w, t_, [] {});
      w.write_two_stage(two_);
      w.write_correction(correction_for(t_.tuples, {}));
      w.commit(t_.info());
    }
  }
  //! Row k of the unmapped vertices of c that is a hole (hole = true) or outside, after `after`.
  std::uint64_t unmapped_row(bool hole, std::uint64_t after = 0) const {
    for (std::uint64_t k = after; k < correction_.unmapped_covered.size(); ++k)
      if ((correction_.unmapped_covered[k] == 1) == hole) return k;
    ADD_FAILURE() << "no such row";
    return 0;
  }
  VerifyReport verify_and_expect(const std::vector<std::string>& lines) {
    const VerifyReport r = verify_bank(path_);
    const std::string text = describe(r);
    EXPECT_FALSE(r.ok());
    for (const std::string& line : lines)
      EXPECT_NE(text.find(line), std::string::npos) << line << "\nin:\n" << text;
    return r;
  }

  TempDir dir_;
  std::filesystem::path path_ = dir_ / "bank.h5";
  SyntheticSubject c_ = make_subject("c", 5000, 9000, 3);
  SyntheticSubject t_ = make_subject("t", 4000, 6000, 5);
  CorrectionRecord correction_ = correction_for(c_.tuples, {});
  TwoStageRecord two_;
};

TEST_F(BankVerifyOptionalGroups, SoundSubjectsPassAndEveryDatasetIsReadOnce) {
  const VerifyReport r = verify_bank(path_);
  EXPECT_TRUE(r.ok()) << describe(r);
  // Template 4; per subject 8 of the core layout; correction/ 9 (c and t); two_stage/ 4 + its correction 9.
  EXPECT_EQ(r.datasets, 4u + 2 * 8u + 9u + (9u + 4u + 9u));
}

TEST_F(BankVerifyOptionalGroups, ValueDamageInTheScanCorrectionIsFound) {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const std::uint64_t hole = unmapped_row(true, 1), outside = unmapped_row(false),
                      hole2 = unmapped_row(true, hole + 1);
  {
    RawBank raw(path_);
    ASSERT_TRUE(raw.ok());
    const std::string g = "/subjects/c/correction/";
    raw.put<std::uint32_t>(g + "center_vertex", 3, 0, 1, 5000);
    raw.put<float>(g + "center_position", 0, 1, 3, nan);
    raw.put<std::uint32_t>(g + "center_triangle", 1, 0, 1, 1920);
    raw.put<std::uint32_t>(g + "center_triangle", 2, 0, 1, SkinTuple::kUnmapped);
    raw.put<float>(g + "center_uvd", 3, 2, 3, inf);
    raw.put<std::uint32_t>(g + "cluster_centers", 1, 0, 1, 4);
    raw.put<std::uint32_t>(g + "outside_centers", 0, 0, 1, 99);
    raw.put<std::uint64_t>(g + "cluster_start", 0, 0, 1, 1);
    raw.put<std::uint8_t>(g + "unmapped_covered", 0, 0, 1, 2);
    raw.put<std::uint32_t>(g + "unmapped_cluster", hole, 0, 1, 7);
    raw.put<std::uint32_t>(g + "unmapped_cluster", outside, 0, 1, 1);
    raw.put<std::uint32_t>(g + "unmapped_cluster", hole2, 0, 1, CorrectionRecord::kOutside);
  }
  const std::string s = "subject 'c': /subjects/c/correction/";
  const VerifyReport r = verify_and_expect({
      s + "center_vertex: row 3: vertex 5000 is not below the 5000 scan vertices (vertex_count)",
      s + "center_position: row 0: value 1 is not finite",
      s + "center_triangle: row 1: domain triangle 1920 is not below the domain's 1920 triangles",
      s + "center_triangle: row 2: is unmapped (0xffffffff), but every center has a skin tuple",
      s + "center_uvd: row 3: value 2 is not finite",
      s + "cluster_centers: row 1: index 4 is not below the 4 centers (rows of center_vertex)",
      s + "outside_centers: row 0: index 99 is not below the 4 centers (rows of center_vertex)",
      s + "cluster_start: row 0: the first offset is 1, not 0",
      s + "unmapped_covered: row 0: flag 2 is neither 0 nor 1",
      s + "unmapped_cluster: row " + std::to_string(hole) +
          ": cluster 7 is neither below the 2 clusters (rows of cluster_start - 1) nor 0xffffffff (outside)",
      s + "unmapped_cluster: row " + std::to_string(outside) +
          ": cluster 1 is a hole cluster, but unmapped_covered says outside",
      s + "unmapped_cluster: row " + std::to_string(hole2) +
          ": is 0xffffffff (outside), but unmapped_covered says covered (a hole)",
  });
  EXPECT_EQ(r.problems.size(), 12u) << describe(r);  // one per damaged value, nothing else blamed
}

TEST_F(BankVerifyOptionalGroups, ValueDamageInTheTwoStageGroupIsFound) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::uint64_t mapped = 0;
  while (!t_.tuples[mapped].mapped()) ++mapped;
  {
    RawBank raw(path_);
    ASSERT_TRUE(raw.ok());
    const std::string g = "/subjects/t/two_stage/";
    // Below the base domain's 1,920 triangles, but not below the simplified domain's 400.
    raw.put<std::uint32_t>("/subjects/t/skin/triangle", mapped, 0, 1, 1000);
    raw.put<float>(g + "vertices", 2, 0, 3, nan);
    raw.put<std::uint32_t>(g + "faces", 3, 1, 3, 30);
    raw.put<std::uint32_t>(g + "triangle", 1, 0, 1, 1920);
    raw.put<float>(g + "uvd", 2, 0, 3, nan);
    raw.put<std::uint32_t>(g + "correction/center_vertex", 1, 0, 1,
                           raw.get<std::uint32_t>(g + "correction/center_vertex", 0));
    raw.put<std::uint32_t>(g + "correction/center_triangle", 0, 0, 1, 1920);
    raw.put<std::uint64_t>(g + "correction/cluster_start", 2, 0, 1, 0);
  }
  const std::string s = "subject 't': /subjects/t/two_stage/";
  const VerifyReport r = verify_and_expect({
      "subject 't': /subjects/t/skin/triangle: row " + std::to_string(mapped) +
          ": domain triangle 1000 is not below the simplified model's domain's 400 triangles",
      s + "vertices: row 2: value 0 is not finite",
      s + "faces: row 3: index 30 is not below the 30 simplified vertices (two_stage/vertices)",
      s + "triangle: row 1: base-domain triangle 1920 is not below the base model's domain's 1920 triangles",
      s + "uvd: row 2: value 0 is not finite",
      s + "correction/center_vertex: row 1: vertex 1 does not increase",
      s + "correction/center_triangle: row 0: domain triangle 1920 is not below the base model's domain's "
          "1920 "
          "triangles",
      s + "correction/cluster_start: row 2: offset 0 is below the previous one, 1",
      s + "correction/cluster_start: ends at 0, not at the 2 rows of cluster_centers",
  });
  EXPECT_EQ(r.problems.size(), 9u) << describe(r);
}

TEST_F(BankVerifyOptionalGroups, CountAndAttributeDamageIsFound) {
  const std::uint64_t k = c_.info().vertex_count - c_.info().mapped_count;
  {
    RawBank raw(path_);
    ASSERT_TRUE(raw.ok());
    raw.set_uint32_attribute("/subjects/t/two_stage", "levels", 4);
    raw.replace<std::uint8_t>("/subjects/c/correction/unmapped_covered", k - 1, 1, {0});
    raw.replace<float>("/subjects/c/correction/center_uvd", 5, 3, {0.25f});
    raw.replace<std::uint64_t>("/subjects/c/correction/cluster_start", 2, 1, {0, 1});
    raw.remove_attribute("/subjects/c/correction", "neighbours");
    raw.replace<std::uint32_t>("/subjects/t/two_stage/triangle", 29, 1, {3});
    raw.remove("/subjects/t/two_stage/correction/outside_centers");
  }
  verify_and_expect({
      "subject 'c': /subjects/c/correction/unmapped_covered: has " + std::to_string(k - 1) +
          " rows, expected " + std::to_string(k) +
          " (vertex_count - mapped_count, the rows of unmapped/vertex)",
      "subject 'c': /subjects/c/correction/center_uvd: has 5 rows, expected 4 (rows of center_vertex)",
      "subject 'c': /subjects/c/correction/cluster_start: ends at 1, not at the 3 rows of cluster_centers",
      "subject 'c': /subjects/c/correction: attribute neighbours is missing",
      "subject 't': /subjects/t/two_stage: attribute levels 4 is outside [0, 3]",
      "subject 't': /subjects/t/two_stage/triangle: has 29 rows, expected 30 (rows of two_stage/vertices)",
      "subject 't': /subjects/t/two_stage/correction/outside_centers: is missing",
  });
}

TEST_F(BankVerifyOptionalGroups, EveryProblemAlsoStopsTheReader) {
  // What verify passes the reader accepts, and a range check verify makes is one the reader makes
  // too: the damaged simplified-domain triangle fails read_skin.
  {
    Bank bank = Bank::open(path_, OpenMode::ReadOnly);
    SubjectReader r = bank.open_subject("t");
    std::vector<SkinTuple> tuples(t_.tuples.size());
    r.read_skin(0, tuples);
    EXPECT_TRUE(r.read_two_stage().has_value());
    EXPECT_TRUE(r.read_correction().has_value());
  }
  std::uint64_t mapped = 0;
  while (!t_.tuples[mapped].mapped()) ++mapped;
  {
    RawBank raw(path_);
    raw.put<std::uint32_t>("/subjects/t/skin/triangle", mapped, 0, 1, 400);
  }
  EXPECT_FALSE(verify_bank(path_).ok());
  Bank bank = Bank::open(path_, OpenMode::ReadOnly);
  SubjectReader r = bank.open_subject("t");
  std::vector<SkinTuple> tuples(t_.tuples.size());
  EXPECT_THROW(r.read_skin(0, tuples), StoreError);
}

}  // namespace
}  // namespace skinbank::store
