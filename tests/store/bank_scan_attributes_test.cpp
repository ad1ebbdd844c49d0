// The scan's attributes in the bank (/subjects/<id>/attributes): colours of either type and channel
// count, normals, texture coordinates per vertex or per corner and the texture's name, streamed in
// odd pieces and read back bit for bit; subjects without them (and banks written before) have no
// group and read as before; verify checks the datasets' shapes against the subject.
#include <gtest/gtest.h>
#include <hdf5.h>

#include "store/bank.h"
#include "store/verify.h"
#include "tests/common/attribute_layouts.h"
#include "tests/common/test_data.h"
#include "tests/store/bank_test_util.h"

namespace skinbank::store {
namespace {

using skinbank::testing::layout_of;
using skinbank::testing::TempDir;
using namespace skinbank::store::testing;

struct Attributed {
  SyntheticSubject s;
  VertexAttributes rows;
  std::vector<CornerTexCoords> corners;
};

//! A synthetic subject with every attribute of `layout`, values from a seeded generator (including
//! -0, denormals and NaN normals, which a lossy path would change).
Attributed make_attributed(const std::string& id, std::uint64_t vertices, std::uint64_t triangles,
                           const AttributeLayout& layout, std::uint32_t seed) {
  Attributed a{make_subject(id, vertices, triangles, seed), {}, {}};
  a.s.header.attributes = layout;
  a.s.header.info.texture_file = layout.texture;
  std::mt19937 rng(seed + 100);
  std::uniform_real_distribution<float> unit(-1.f, 1.f);
  const std::size_t channels = std::size_t(layout.colour_channels);
  for (std::uint64_t i = 0; i < vertices; ++i) {
    for (std::size_t c = 0; c < channels; ++c) {
      if (layout.colour == ColourType::UInt8) a.rows.colour_u8.push_back(std::uint8_t(rng()));
      if (layout.colour == ColourType::Float32) a.rows.colour_f32.push_back(unit(rng));
    }
    if (layout.normals)
      a.rows.normals.push_back(i % 1000 == 7 ? Vec3f{NAN, -0.f, 1e-40f}
                                             : Vec3f{unit(rng), unit(rng), unit(rng)});
    if (layout.texcoords == TexCoordKind::PerVertex) a.rows.texcoords.push_back({unit(rng), unit(rng)});
  }
  if (layout.texcoords == TexCoordKind::PerCorner)
    for (std::uint64_t f = 0; f < triangles; ++f)
      a.corners.push_back({unit(rng), unit(rng), unit(rng), unit(rng), unit(rng), -0.f});
  return a;
}

//! Rows [first, first + n) of all.
VertexAttributes slice(const VertexAttributes& all, std::size_t first, std::size_t n, int channels) {
  VertexAttributes out;
  const std::size_t c = std::size_t(channels);
  if (!all.colour_u8.empty())
    out.colour_u8.assign(all.colour_u8.begin() + std::ptrdiff_t(first * c),
                         all.colour_u8.begin() + std::ptrdiff_t((first + n) * c));
  if (!all.colour_f32.empty())
    out.colour_f32.assign(all.colour_f32.begin() + std::ptrdiff_t(first * c),
                          all.colour_f32.begin() + std::ptrdiff_t((first + n) * c));
  if (!all.normals.empty())
    out.normals.assign(all.normals.begin() + std::ptrdiff_t(first),
                       all.normals.begin() + std::ptrdiff_t(first + n));
  if (!all.texcoords.empty())
    out.texcoords.assign(all.texcoords.begin() + std::ptrdiff_t(first),
                         all.texcoords.begin() + std::ptrdiff_t(first + n));
  return out;
}

void add_attributed(Bank& bank, const Attributed& a) {
  SubjectWriter w = bank.begin_subject(a.s.header, false);
  const AttributeLayout& l = a.s.header.attributes;
  const bool per_vertex = l.colour != ColourType::None || l.normals || l.texcoords == TexCoordKind::PerVertex;
  const auto pieces = odd_pieces();
  std::size_t cursor = 0, piece = 0;
  for (std::size_t first = 0; first < a.s.tuples.size(); ++piece) {
    const std::size_t n = std::min(pieces[piece % pieces.size()], a.s.tuples.size() - first);
    w.append_skin(std::span(a.s.tuples).subspan(first, n), unmapped_of(a.s, first, n, cursor));
    if (per_vertex) w.append_attributes(slice(a.rows, first, n, l.colour_channels));
    first += n;
  }
  for (std::size_t first = 0; first < a.s.faces.size(); ++piece) {
    const std::size_t n = std::min(pieces[(piece * 3) % pieces.size()], a.s.faces.size() - first);
    w.append_faces(std::span(a.s.faces).subspan(first, n), a.corners.empty()
                                                               ? std::span<const CornerTexCoords>()
                                                               : std::span(a.corners).subspan(first, n));
    first += n;
  }
  w.commit(a.s.info());
}

std::string describe(const VerifyReport& r) {
  std::string s;
  for (const auto& p : r.problems) s += format_problem(p) + "\n";
  return s;
}

TEST(BankScanAttributes, EveryLayoutReadsBackBitForBit) {
  TempDir dir;
  const std::vector<Attributed> subjects = {
      make_attributed("rgb", 70000, 90000, layout_of(ColourType::UInt8, 3, true, TexCoordKind::None), 1),
      make_attributed("rgba", 40000, 30000,
                      layout_of(ColourType::Float32, 4, false, TexCoordKind::PerVertex, "skin.png"), 2),
      make_attributed("corners", 20000, 50000,
                      layout_of(ColourType::None, 0, true, TexCoordKind::PerCorner, "t.jpg"), 3),
      make_attributed("plain", 10000, 12000, AttributeLayout{}, 4),
  };
  {
    Bank bank = Bank::create(dir / "bank.h5", matching_template());
    for (const Attributed& a : subjects) add_attributed(bank, a);
  }
  const Bank bank = Bank::open(dir / "bank.h5", OpenMode::ReadOnly);
  for (const Attributed& a : subjects) {
    SCOPED_TRACE(a.s.info().id);
    expect_subject_identical(bank, a.s);
    SubjectReader r = bank.open_subject(a.s.info().id);
    EXPECT_EQ(r.attributes(), a.s.header.attributes);
    EXPECT_EQ(r.info().texture_file, a.s.header.attributes.texture);
    VertexAttributes back;
    r.read_attributes(0, a.s.tuples.size(), back);
    EXPECT_TRUE(same_bytes(back.colour_u8, a.rows.colour_u8));
    EXPECT_TRUE(same_bytes(back.colour_f32, a.rows.colour_f32));
    EXPECT_TRUE(same_bytes(back.normals, a.rows.normals));
    EXPECT_TRUE(same_bytes(back.texcoords, a.rows.texcoords));
    // A range inside.
    r.read_attributes(2345, 6777, back);
    EXPECT_TRUE(same_bytes(back.normals, slice(a.rows, 2345, 6777, 0).normals));
    EXPECT_TRUE(same_bytes(back.colour_u8,
                           slice(a.rows, 2345, 6777, a.s.header.attributes.colour_channels).colour_u8));
    if (!a.corners.empty()) {
      std::vector<CornerTexCoords> corners(a.corners.size());
      r.read_corner_texcoords(0, corners);
      EXPECT_TRUE(same_bytes(corners, a.corners));
    } else {
      std::vector<CornerTexCoords> one(1);
      EXPECT_THROW(r.read_corner_texcoords(0, one), StoreError);
    }
    EXPECT_THROW(r.read_attributes(a.s.tuples.size() - 1, 2, back), StoreError);
  }
  const VerifyReport v = verify_bank(dir / "bank.h5");
  EXPECT_TRUE(v.ok()) << describe(v);
  EXPECT_EQ(v.datasets, 4u + 4 * 8u + 2 + 2 + 2) << "the attribute datasets are read too";
}

TEST(BankScanAttributes, RowsThatDoNotMatchTheLayoutOrTheSubjectAreRefused) {
  TempDir dir;
  Bank bank = Bank::create(dir / "bank.h5", matching_template());
  Attributed a =
      make_attributed("a", 1000, 1000, layout_of(ColourType::UInt8, 3, true, TexCoordKind::None), 5);
  {
    SubjectWriter w = bank.begin_subject(a.s.header, false);
    VertexAttributes wrong = slice(a.rows, 0, 10, 3);
    wrong.normals.pop_back();
    EXPECT_THROW(w.append_attributes(wrong), InvalidInput);
    VertexAttributes no_normals = slice(a.rows, 0, 10, 3);
    no_normals.normals.clear();
    EXPECT_THROW(w.append_attributes(no_normals), InvalidInput);
    w.append_attributes(slice(a.rows, 0, 10, 3));
    EXPECT_THROW(w.append_attributes(slice(a.rows, 0, 1000, 3)), InvalidInput) << "more rows than vertices";
  }
  {
    // Committing without every vertex's attributes is refused.
    SubjectWriter w = bank.begin_subject(a.s.header, false);
    std::size_t cursor = 0;
    w.append_skin(a.s.tuples, unmapped_of(a.s, 0, a.s.tuples.size(), cursor));
    w.append_attributes(slice(a.rows, 0, 999, 3));
    w.append_faces(a.s.faces);
    EXPECT_THROW(w.commit(a.s.info()), StoreError);
  }
  EXPECT_FALSE(bank.contains("a"));
  SubjectHeader bad = a.s.header;
  bad.attributes.colour_channels = 2;
  EXPECT_THROW(bank.begin_subject(bad, false), InvalidInput);
}

//! Replaces dataset `name` of subject `id` by one of `rows` rows (float32, `cols` columns).
void replace_dataset(const std::filesystem::path& bank, const std::string& name, hsize_t rows, hsize_t cols,
                     hid_t type = H5T_IEEE_F32LE) {
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  hid_t file = H5Fopen(bank.c_str(), H5F_ACC_RDWR, fapl);
  H5Pclose(fapl);
  ASSERT_GE(H5Ldelete(file, name.c_str(), H5P_DEFAULT), 0) << name;
  const hsize_t dims[2] = {rows, cols};
  hid_t space = H5Screate_simple(2, dims, nullptr);
  hid_t ds = H5Dcreate2(file, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<double> zeros(rows * cols, 0.0);
  H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data());
  H5Dclose(ds);
  H5Sclose(space);
  H5Fclose(file);
}

TEST(BankScanAttributes, VerifyAndReadersCatchWrongShapes) {
  TempDir dir;
  const Attributed a =
      make_attributed("a", 30000, 20000, layout_of(ColourType::UInt8, 4, true, TexCoordKind::PerCorner), 6);
  const auto path = dir / "bank.h5";
  {
    Bank bank = Bank::create(path, matching_template());
    add_attributed(bank, a);
  }
  ASSERT_TRUE(verify_bank(path).ok());
  const auto copy = dir / "copy.h5";
  std::filesystem::copy_file(path, copy);

  replace_dataset(path, "/subjects/a/attributes/normal", 29999, 3);
  VerifyReport r = verify_bank(path);
  EXPECT_NE(describe(r).find("/subjects/a/attributes/normal: has 29999 rows, expected 30000"),
            std::string::npos)
      << describe(r);
  EXPECT_THROW(Bank::open(path, OpenMode::ReadOnly).open_subject("a"), StoreError);

  replace_dataset(copy, "/subjects/a/attributes/colour", 30000, 5, H5T_STD_U8LE);
  replace_dataset(copy, "/subjects/a/attributes/corner_texcoord", 20001, 6);
  r = verify_bank(copy);
  const std::string text = describe(r);
  EXPECT_NE(text.find("/subjects/a/attributes/colour: is not (rows, 3 or 4) uint8 or float32"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("/subjects/a/attributes/corner_texcoord: has 20001 rows, expected 20000"),
            std::string::npos)
      << text;
  EXPECT_THROW(Bank::open(copy, OpenMode::ReadOnly).open_subject("a"), StoreError);
}

TEST(BankScanAttributes, ASubjectWithoutTheGroupReadsAsWithoutAttributes) {
  // Banks written before attributes existed have no attributes group and no texture_file: the same
  // as a subject stored without attributes now.
  TempDir dir;
  const SyntheticSubject s = make_subject("old", 5000, 6000, 7);
  {
    Bank bank = Bank::create(dir / "bank.h5", matching_template());
    add_subject(bank, s);
  }
  hid_t file = H5Fopen((dir / "bank.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_EQ(H5Lexists(file, "/subjects/old/attributes", H5P_DEFAULT), 0);
  hid_t g = H5Gopen2(file, "/subjects/old", H5P_DEFAULT);
  EXPECT_EQ(H5Aexists(g, "texture_file"), 0);
  H5Gclose(g);
  H5Fclose(file);
  const Bank bank = Bank::open(dir / "bank.h5", OpenMode::ReadOnly);
  SubjectReader r = bank.open_subject("old");
  EXPECT_FALSE(r.attributes().any());
  VertexAttributes rows;
  r.read_attributes(0, 100, rows);
  EXPECT_TRUE(rows.normals.empty() && rows.colour_u8.empty() && rows.colour_f32.empty() &&
              rows.texcoords.empty());
  EXPECT_TRUE(verify_bank(dir / "bank.h5").ok());
}

}  // namespace
}  // namespace skinbank::store
