// Vertex colours, normals and texture coordinates through the readers and writers: PLY (ascii and
// binary, 8-bit and float colours, RGB and RGBA, texture coordinates per vertex or per face corner,
// the texture named by `comment TextureFile`, double normals as Open3D writes them) and OBJ (vt per
// corner, shared per vertex on output where they agree, the texture from the material library, float
// RGB on the v lines), exactly as stored; what a reader cannot read is still named.
#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <tuple>

#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "stream/obj_texcoords.h"
#include "tests/common/attribute_layouts.h"
#include "tests/common/attributed_meshes.h"
#include "tests/common/test_data.h"

namespace skinbank::testing {
namespace {

using stream::AttributeLayout;
using stream::ColourType;
using stream::TexCoordKind;

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Attributes, PlyRoundTripsEveryLayoutExactly) {
  TempDir dir;
  const Mesh face = stream::read_mesh(data_path("facefuns/f26.ply"));
  const AttributeLayout layouts[] = {
      layout_of(ColourType::UInt8, 3, true, TexCoordKind::None),
      layout_of(ColourType::Float32, 4, false, TexCoordKind::PerVertex, "skin.png"),
      layout_of(ColourType::None, 0, true, TexCoordKind::PerCorner, "maps/face texture.jpg"),
      layout_of(ColourType::UInt8, 4, false, TexCoordKind::None),
  };
  for (const AttributeLayout& l : layouts) {
    SCOPED_TRACE(stream::describe(l));
    const AttributedMesh want = with_attributes(face, l);
    write_attributed(dir / "a.ply", want);
    for (std::size_t chunk : {std::size_t(1000), std::size_t(1) << 16})
      expect_same_attributes(read_attributed(dir / "a.ply", chunk), want);
    // Geometry-only reads of the same file are unchanged, and name what they drop.
    const Mesh plain = stream::read_mesh(dir / "a.ply");
    EXPECT_TRUE(same_bytes(plain.vertices, face.vertices));
    EXPECT_TRUE(same_bytes(plain.faces, face.faces));
    const auto reader = stream::MeshReader::open(dir / "a.ply");
    EXPECT_FALSE(reader->info().ignored.empty());
    EXPECT_TRUE(reader->info().unreadable.empty());
    EXPECT_EQ(stream::ignored_attributes_message(reader->info(), stream::AttributeUse::Kept), "");
  }
}

TEST(Attributes, AsciiPlyWithOtherPropertiesKeepsTheKnownOnesAndNamesTheRest) {
  TempDir dir;
  std::ofstream(dir / "c.ply")
      << "ply\nformat ascii 1.0\ncomment TextureFile  tex.png \nelement vertex 4\n"
         "property float x\nproperty float y\nproperty float z\nproperty float quality\n"
         "property float nx\nproperty float ny\nproperty float nz\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
         "property double s\nproperty double t\n"
         "element face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n"
         "element material 2\nproperty uchar red\nend_header\n"
         "0 0 0 9 0 0 1 255 0 0 7 0 0\n1 0 0 9 0 0.6 0.8 0 255 0 8 1 0\n"
         "0 1 0 9 1e-7 0 1 0 0 255 9 0 1\n1 1 0 9 0 0 -1 1 2 3 4 1 1\n"
         "4 0 1 3 2 8 0 0 1 0 1 1 0.25 0.75\n1\n2\n";
  const auto reader = stream::MeshReader::open(dir / "c.ply");
  const stream::MeshInfo& info = reader->info();
  // s and t are double: not float, so not kept as stored; per-corner texcoord is taken instead.
  EXPECT_EQ(info.attributes, layout_of(ColourType::UInt8, 4, true, TexCoordKind::PerCorner, "tex.png"));
  EXPECT_EQ(info.unreadable,
            (std::vector<std::string>{"vertex properties quality, s, t", "element material (2)"}));
  EXPECT_EQ(stream::ignored_attributes_message(info, stream::AttributeUse::Kept),
            (dir / "c.ply").string() + ": not kept: vertex properties quality, s, t; element material (2)");
  const AttributedMesh got = read_attributed(dir / "c.ply", 3);
  EXPECT_EQ(got.vertex.colour_u8,
            (std::vector<std::uint8_t>{255, 0, 0, 7, 0, 255, 0, 8, 0, 0, 255, 9, 1, 2, 3, 4}));
  ASSERT_EQ(got.vertex.normals.size(), 4u);
  EXPECT_EQ(got.vertex.normals[2].x, 1e-7f);
  EXPECT_EQ(got.vertex.normals[3].z, -1.f);
  // The quad is split into two triangles; each keeps its corners' coordinates.
  ASSERT_EQ(got.mesh.faces.size(), 2u);
  EXPECT_EQ(got.corners,
            (std::vector<stream::CornerTexCoords>{{0, 0, 1, 0, 1, 1}, {0, 0, 1, 1, 0.25f, 0.75f}}));

  // A corner count that does not match the list of texture coordinates is an error with its line.
  std::ofstream(dir / "bad.ply")
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float "
         "y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
         "property list uchar float texcoord\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
         "3 0 1 2 4 0 0 1 0\n";
  try {
    read_attributed(dir / "bad.ply");
    ADD_FAILURE() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("texcoord values"), std::string::npos) << e.what();
  }
}

TEST(Attributes, ObjKeepsCornerTexCoordsAndTheMaterialsTexture) {
  TempDir dir;
  // The template's own vt (one per vertex), its corners naming them.
  const auto tmpl = stream::MeshReader::open(data_path("canonical_face_model.obj"));
  EXPECT_EQ(tmpl->info().attributes.texcoords, TexCoordKind::PerCorner);
  EXPECT_TRUE(tmpl->info().unreadable.empty());
  const AttributedMesh t = read_attributed(data_path("canonical_face_model.obj"), 100);
  ASSERT_EQ(t.corners.size(), t.mesh.faces.size());
  const std::vector<stream::TexCoord> per_vertex =
      stream::read_obj_vertex_texcoords(data_path("canonical_face_model.obj"));
  for (std::size_t f = 0; f < t.mesh.faces.size(); ++f)
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(t.corners[f][2 * i], per_vertex[t.mesh.faces[f][i]][0]);
      EXPECT_EQ(t.corners[f][2 * i + 1], per_vertex[t.mesh.faces[f][i]][1]);
    }

  // A scan written as OBJ with per-corner vt, normals and a texture: read back exactly, the texture
  // from the material library the writer put beside it.
  const Mesh face = stream::read_mesh(data_path("facefuns/f26.ply"));
  const AttributedMesh want =
      with_attributes(face, layout_of(ColourType::None, 0, true, TexCoordKind::PerCorner, "skin.png"));
  write_attributed(dir / "s.obj", want);
  EXPECT_NE(text_of(dir / "s.mtl").find("map_Kd skin.png"), std::string::npos);
  EXPECT_NE(text_of(dir / "s.obj").find("mtllib s.mtl"), std::string::npos);
  AttributedMesh got = read_attributed(dir / "s.obj", 777);
  // OBJ normals (vn) are written, not read back: named as not kept.
  AttributedMesh expected = want;
  expected.layout.normals = false;
  expected.vertex.normals.clear();
  expect_same_attributes(got, expected);
  const auto obj = stream::MeshReader::open(dir / "s.obj");
  EXPECT_EQ(obj->info().unreadable,
            std::vector<std::string>{std::to_string(face.vertices.size()) + " normals (vn)"});

  // Negative (relative) vt indices, a polygon, and a material library naming its map after options.
  std::ofstream(dir / "m.mtl") << "newmtl other\nmap_Kd wrong.png\nnewmtl skin\nmap_Kd -s 1 1 1 right.png\n";
  std::ofstream(dir / "r.obj") << "mtllib m.mtl\nusemtl skin\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                  "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/-4 2/-3 3/-2 4/-1\n";
  const AttributedMesh r = read_attributed(dir / "r.obj");
  EXPECT_EQ(r.layout.texture, "right.png");
  EXPECT_EQ(r.corners, (std::vector<stream::CornerTexCoords>{{0, 0, 1, 0, 1, 1}, {0, 0, 1, 1, 0, 1}}));

  // Corners without vt: texture coordinates are not kept, and said so.
  std::ofstream(dir / "part.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n";
  const auto part = stream::MeshReader::open(dir / "part.obj");
  EXPECT_EQ(part->info().attributes.texcoords, TexCoordKind::None);
  EXPECT_EQ(part->info().unreadable,
            std::vector<std::string>{"1 texture coordinates (vt), 2 face corners without one"});
}

TEST(Attributes, WritersCheckTheRowsAndKeepWhatTheirFormatCan) {
  TempDir dir;
  const Mesh face = stream::read_mesh(data_path("facefuns/f26.ply"));
  const AttributedMesh a =
      with_attributes(face, layout_of(ColourType::UInt8, 3, true, TexCoordKind::PerVertex, "t.png"));
  {
    auto w = stream::MeshWriter::open(dir / "x.ply", face.vertices.size(), face.faces.size(), {}, a.layout);
    EXPECT_THROW(w->write_vertices(face.vertices), InvalidInput);  // the attributes are missing
    stream::VertexAttributes short_rows = a.vertex;
    short_rows.normals.pop_back();
    EXPECT_THROW(w->write_attributed_vertices(face.vertices, short_rows), InvalidInput);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.ply"));
  // OBJ keeps the normals, the texture coordinates and the colours (as float RGB on the v lines).
  write_attributed(dir / "x.obj", a);
  AttributeLayout obj = a.layout;
  obj.colour = ColourType::Float32;
  EXPECT_EQ(stream::written_attributes(stream::MeshFormat::Obj, a.layout), obj);
  const std::string text = text_of(dir / "x.obj");
  EXPECT_NE(text.find("\nvn "), std::string::npos);
  const std::size_t f = text.find("\nf ");
  ASSERT_NE(f, std::string::npos);
  const std::string first_face = text.substr(f + 1, text.find('\n', f + 1) - f - 1);
  EXPECT_EQ(std::count(first_face.begin(), first_face.end(), '/'), 6) << first_face;  // v/vt/vn
  // STL keeps none.
  write_attributed(dir / "x.stl", a);
  EXPECT_EQ(stream::read_mesh(dir / "x.stl").faces.size(), face.faces.size());
}

//! Binary little-endian PLY as Open3D writes it: double x, y, z, nx, ny, nz and uchar RGB.
void write_double_normals_ply(const std::filesystem::path& path, const AttributedMesh& a, bool ascii) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat " << (ascii ? "ascii" : "binary_little_endian") << " 1.0\ncomment Created by Open3D\n"
      << "element vertex " << a.mesh.vertices.size()
      << "\nproperty double x\nproperty double y\nproperty double z\nproperty double nx\nproperty double ny\n"
         "property double nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face "
      << a.mesh.faces.size() << "\nproperty list uchar uint vertex_indices\nend_header\n";
  out.precision(17);
  for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i) {
    const Vec3f& p = a.mesh.vertices[i];
    const Vec3f& n = a.vertex.normals[i];
    // The normal in double, not a float's value: rounding it to float must be what is read.
    const double values[6] = {p.x, p.y, p.z, n.x + 1e-12, n.y, n.z};
    if (ascii) {
      for (double v : values) out << v << ' ';
      for (int k = 0; k < 3; ++k)
        out << int(a.vertex.colour_u8[3 * i + std::size_t(k)]) << (k < 2 ? ' ' : '\n');
    } else {
      out.write(reinterpret_cast<const char*>(values), sizeof values);
      out.write(reinterpret_cast<const char*>(&a.vertex.colour_u8[3 * i]), 3);
    }
  }
  for (const Tri& t : a.mesh.faces) {
    if (ascii) {
      out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
    } else {
      const char three = 3;
      out.write(&three, 1);
      out.write(reinterpret_cast<const char*>(t.data()), 12);
    }
  }
}

TEST(Attributes, DoubleNormalsAreKeptAsFloat) {
  TempDir dir;
  const Mesh face = stream::read_mesh(data_path("facefuns/f26.ply"));
  const AttributedMesh want =
      with_attributes(face, layout_of(ColourType::UInt8, 3, true, TexCoordKind::None));
  for (const bool ascii : {false, true}) {
    SCOPED_TRACE(ascii ? "ascii" : "binary");
    write_double_normals_ply(dir / "o3d.ply", want, ascii);
    const auto reader = stream::MeshReader::open(dir / "o3d.ply");
    EXPECT_TRUE(reader->info().unreadable.empty())
        << stream::ignored_attributes_message(reader->info(), stream::AttributeUse::Kept);
    AttributedMesh expected = want;
    for (Vec3f& n : expected.vertex.normals) n.x = float(double(n.x) + 1e-12);
    expect_same_attributes(read_attributed(dir / "o3d.ply", 1000), expected);
  }
}

TEST(Attributes, ObjVertexColoursRoundTrip) {
  TempDir dir;
  const Mesh face = stream::read_mesh(data_path("facefuns/f26.ply"));
  // Float RGB: exactly.
  const AttributedMesh rgb =
      with_attributes(face, layout_of(ColourType::Float32, 3, false, TexCoordKind::None));
  write_attributed(dir / "c.obj", rgb);
  expect_same_attributes(read_attributed(dir / "c.obj", 999), rgb);
  EXPECT_EQ(stream::read_mesh(dir / "c.obj").vertices.size(), face.vertices.size());
  EXPECT_NE(stream::MeshReader::open(dir / "c.obj")->info().ignored.front().find("vertex colours"),
            std::string::npos);
  // 8-bit RGBA: as value / 255, alpha dropped.
  const AttributedMesh rgba =
      with_attributes(face, layout_of(ColourType::UInt8, 4, false, TexCoordKind::None));
  write_attributed(dir / "u.obj", rgba);
  const AttributedMesh got = read_attributed(dir / "u.obj");
  EXPECT_EQ(got.layout, layout_of(ColourType::Float32, 3, false, TexCoordKind::None));
  ASSERT_EQ(got.vertex.colour_f32.size(), 3 * face.vertices.size());
  for (std::size_t i = 0; i < face.vertices.size(); ++i)
    for (std::size_t k = 0; k < 3; ++k)
      ASSERT_EQ(got.vertex.colour_f32[3 * i + k], float(rgba.vertex.colour_u8[4 * i + k]) / 255.f) << i;
  // Colours on some v lines only: none kept, and said so.
  std::ofstream(dir / "p.obj") << "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0 0 0 1\nf 1 2 3\n";
  const auto part = stream::MeshReader::open(dir / "p.obj");
  EXPECT_EQ(part->info().attributes.colour, ColourType::None);
  EXPECT_EQ(part->info().unreadable, std::vector<std::string>{"vertex colours on 2 of 3 v lines"});
}

//! The `vt` lines of an OBJ file.
std::size_t vt_lines(const std::filesystem::path& obj) {
  std::ifstream in(obj);
  std::size_t n = 0;
  for (std::string line; std::getline(in, line);) n += line.rfind("vt ", 0) == 0;
  return n;
}

TEST(Attributes, ObjSharesTexCoordsPerVertexWhereTheInputDid) {
  TempDir dir;
  // The template shares one vt per vertex: written back with as many, not one per corner.
  const AttributedMesh t = read_attributed(data_path("canonical_face_model.obj"));
  ASSERT_EQ(t.layout.texcoords, TexCoordKind::PerCorner);
  write_attributed(dir / "t.obj", t);
  EXPECT_EQ(vt_lines(dir / "t.obj"), vt_lines(data_path("canonical_face_model.obj")));
  expect_same_attributes(read_attributed(dir / "t.obj"), t);
  // Seams: a vertex's corners that differ get a vt each, and no more.
  const AttributedMesh seams =
      with_attributes(stream::read_mesh(data_path("facefuns/f26.ply")),
                      layout_of(ColourType::None, 0, false, TexCoordKind::PerCorner));
  std::set<std::tuple<std::uint32_t, float, float>> distinct;
  for (std::size_t f = 0; f < seams.mesh.faces.size(); ++f)
    for (int i = 0; i < 3; ++i)
      distinct.insert({seams.mesh.faces[f][i], seams.corners[f][2 * i], seams.corners[f][2 * i + 1]});
  write_attributed(dir / "s.obj", seams);
  EXPECT_EQ(vt_lines(dir / "s.obj"), distinct.size());
  EXPECT_LT(distinct.size(), 3 * seams.mesh.faces.size());
  expect_same_attributes(read_attributed(dir / "s.obj", 5000), seams);
}

}  // namespace
}  // namespace skinbank::testing
