// make_fuzz_seeds [<shared data dir>] <out dir>: the seed corpus of the fuzz harnesses, made from the
// shared meshes (never stored in the repository; without the first argument they are read from
// $SKINBANK_DATA, else from the configured ../shared/data, as the tests read them): small pieces of the face
// template and of a facefuns face in every encoding the readers know, landmark files with the template's
// feature points, small banks, and edit programs for the structure-aware bank harnesses. Writes
// <out>/{ply,obj,stl,landmarks_csv,landmarks_pp,bank,bank_attributes,bank_structure}/.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "store/bank.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"

using namespace skinbank;
namespace fs = std::filesystem;

namespace {

//! The first max_vertices vertices of a mesh file and the triangles that use only them.
Mesh piece(const fs::path& path, std::size_t max_vertices) {
  auto reader = stream::MeshReader::open(path);
  Mesh m;
  m.vertices.resize(std::min<std::uint64_t>(max_vertices, reader->info().vertex_count));
  std::size_t got = 0;
  while (got < m.vertices.size()) got += reader->read_vertices(std::span(m.vertices).subspan(got));
  std::vector<Tri> tris;
  while (reader->read_triangles(tris, 4096) > 0) {
    for (const Tri& t : tris)
      if (t[0] < got && t[1] < got && t[2] < got) m.faces.push_back(t);
    tris.clear();
  }
  return m;
}

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

template <class T>
void put(std::string& out, T value, bool big_endian = false) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (big_endian) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

std::string ply_header(const char* format, std::size_t vertices, const std::string& vertex_props,
                       const std::string& face_element) {
  std::ostringstream h;
  h << "ply\nformat " << format << " 1.0\ncomment made by make_fuzz_seeds\nelement vertex " << vertices
    << "\n"
    << vertex_props << face_element << "end_header\n";
  return h.str();
}

void write_plys(const Mesh& m, const fs::path& dir, const std::string& stem) {
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  const std::string faces =
      "element face " + std::to_string(m.faces.size()) + "\nproperty list uchar int vertex_indices\n";
  {  // ascii, with a pentagon and a quad at the end
    std::ostringstream s;
    s << ply_header(
        "ascii", m.vertices.size(), xyz,
        "element face " + std::to_string(m.faces.size() + 2) + "\nproperty list uchar int vertex_indices\n");
    for (const Vec3f& v : m.vertices) s << v.x << ' ' << v.y << ' ' << v.z << '\n';
    for (const Tri& t : m.faces) s << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
    s << "5 0 1 2 3 4\n4 4 3 2 1\n";
    write_file(dir / (stem + "_ascii.ply"), s.str());
  }
  {  // binary little endian with normals and colours to skip
    std::string s = ply_header("binary_little_endian", m.vertices.size(),
                               xyz +
                                   "property float nx\nproperty float ny\nproperty float nz\n"
                                   "property uchar red\nproperty uchar green\nproperty uchar blue\n",
                               "element face " + std::to_string(m.faces.size()) +
                                   "\nproperty list uchar uint vertex_indices\nproperty uchar flags\n");
    for (const Vec3f& v : m.vertices) {
      for (float c : {v.x, v.y, v.z, 0.f, 0.f, 1.f}) put(s, c);
      for (std::uint8_t c : {200, 150, 120}) put(s, c);
    }
    for (const Tri& t : m.faces) {
      put<std::uint8_t>(s, 3);
      for (std::uint32_t i : t) put(s, i);
      put<std::uint8_t>(s, 0);
    }
    write_file(dir / (stem + "_le.ply"), s);
  }
  {  // binary big endian, double coordinates, int counts, `vertex_index`
    std::string s = ply_header(
        "binary_big_endian", m.vertices.size(), "property double x\nproperty double y\nproperty double z\n",
        "element face " + std::to_string(m.faces.size()) + "\nproperty list int int vertex_index\n");
    for (const Vec3f& v : m.vertices)
      for (double c : {double(v.x), double(v.y), double(v.z)}) put(s, c, true);
    for (const Tri& t : m.faces) {
      put<std::int32_t>(s, 3, true);
      for (std::uint32_t i : t) put(s, std::int32_t(i), true);
    }
    write_file(dir / (stem + "_be.ply"), s);
  }
  {  // one tristrips element (as igea.ply stores its faces): each triangle a strip, -1 between
    std::string s = ply_header("binary_little_endian", m.vertices.size(), xyz,
                               "element tristrips 1\nproperty list int int vertex_indices\n");
    for (const Vec3f& v : m.vertices)
      for (float c : {v.x, v.y, v.z}) put(s, c);
    put<std::int32_t>(s, std::int32_t(4 * m.faces.size()));
    for (const Tri& t : m.faces) {
      for (std::uint32_t i : t) put(s, std::int32_t(i));
      put<std::int32_t>(s, -1);
    }
    write_file(dir / (stem + "_strips.ply"), s);
  }
  (void)faces;
}

void write_objs(const Mesh& m, const fs::path& dir, const std::string& stem) {
  std::ostringstream plain, forms;
  plain << "# made by make_fuzz_seeds\n";
  for (const Vec3f& v : m.vertices) plain << "v " << v.x << ' ' << v.y << ' ' << v.z << '\n';
  for (const Tri& t : m.faces) plain << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  write_file(dir / (stem + ".obj"), plain.str());
  // All index forms, negative (relative) indices, a quad, other statements to skip.
  forms << "mtllib none.mtl\no piece\n";
  for (const Vec3f& v : m.vertices)
    forms << "v " << v.x << ' ' << v.y << ' ' << v.z << "\nvt 0.5 0.5\nvn 0 0 1\n";
  forms << "g faces\nusemtl skin\ns 1\n";
  for (std::size_t i = 0; i < m.faces.size(); ++i) {
    const Tri& t = m.faces[i];
    switch (i % 4) {
      case 0:
        forms << "f " << t[0] + 1 << '/' << t[0] + 1 << ' ' << t[1] + 1 << '/' << t[1] + 1 << ' ' << t[2] + 1
              << '/' << t[2] + 1 << '\n';
        break;
      case 1:
        forms << "f " << t[0] + 1 << "//" << t[0] + 1 << ' ' << t[1] + 1 << "//" << t[1] + 1 << ' '
              << t[2] + 1 << "//" << t[2] + 1 << '\n';
        break;
      case 2:
        forms << "f " << t[0] + 1 << "/1/1 " << t[1] + 1 << "/1/1 " << t[2] + 1 << "/1/1\n";
        break;
      default: {
        const long n = long(m.vertices.size());
        forms << "f " << long(t[0]) - n << ' ' << long(t[1]) - n << ' ' << long(t[2]) - n << '\n';
      }
    }
  }
  forms << "f 1 2 3 4\nl 1 2\n";
  write_file(dir / (stem + "_forms.obj"), forms.str());
}

void write_stls(const Mesh& m, const fs::path& dir, const std::string& stem) {
  std::string bin(80, ' ');
  std::memcpy(bin.data(), "binary made by make_fuzz_seeds", 30);
  put<std::uint32_t>(bin, std::uint32_t(m.faces.size()));
  std::ostringstream ascii;
  ascii << "solid " << stem << '\n';
  for (const Tri& t : m.faces) {
    for (float c : {0.f, 0.f, 1.f}) put(bin, c);
    ascii << "  facet normal 0 0 1\n    outer loop\n";
    for (std::uint32_t i : t) {
      const Vec3f& v = m.vertices[i];
      for (float c : {v.x, v.y, v.z}) put(bin, c);
      ascii << "      vertex " << v.x << ' ' << v.y << ' ' << v.z << '\n';
    }
    put<std::uint16_t>(bin, 0);
    ascii << "    endloop\n  endfacet\n";
  }
  ascii << "endsolid " << stem << '\n';
  write_file(dir / (stem + "_binary.stl"), bin);
  write_file(dir / (stem + "_ascii.stl"), ascii.str());
}

void write_landmarks(const Mesh& tmpl, const std::vector<stream::NamedVertex>& names, const fs::path& data,
                     const fs::path& csv_dir, const fs::path& pp_dir) {
  std::ostringstream csv, pp;
  csv << "# template feature points\nname,x,y,z\n";
  pp << "<!DOCTYPE PickedPoints>\n<PickedPoints>\n <DocumentData>\n  <DataFileName name=\"face.ply\"/>\n"
        "  <templateName name=\"\"/>\n </DocumentData>\n";
  for (std::size_t i = 0; i < names.size(); ++i) {
    const Vec3f& p = tmpl.vertices[names[i].vertex];
    csv << names[i].name << ',' << p.x << ',' << p.y << ',' << p.z << '\n';
    pp << " <point x=\"" << p.x << "\" y=\"" << p.y << "\" z=\"" << p.z << "\" active=\"" << (i % 9 ? 1 : 0)
       << "\" name=\"" << names[i].name << "\"/>\n";
  }
  pp << " <!-- a comment -->\n</PickedPoints>\n";
  write_file(csv_dir / "template_points.csv", csv.str());
  write_file(pp_dir / "template_points.pp", pp.str());
  fs::copy_file(data / "canonical_face_landmarks.csv", csv_dir / "template_vertices.csv",
                fs::copy_options::overwrite_existing);
}

//! A subject whose "scan" is `scan`, fitted by nothing: base = the template, tuples made up (in
//! range), every 10th vertex unmapped. Enough for the readers, which check ranges, not geometry.
store::SubjectHeader subject_header(const std::string& id, const Mesh& tmpl, const Mesh& scan) {
  store::SubjectHeader h;
  h.info.id = id;
  h.info.source_file = id + ".ply";
  h.info.source_hash = "xxh3-64:0123456789abcdef";
  h.info.vertex_count = scan.vertices.size();
  h.info.triangle_count = scan.faces.size();
  h.info.base_loop_levels = 0;
  h.info.domain_levels = 1;
  h.info.parameters_json = "{\"seed\":true}";
  h.info.tool_version = SKINBANK_VERSION;
  h.info.created_utc = "2024-01-01T00:00:00Z";
  h.base_vertices = tmpl.vertices;
  h.base_faces = tmpl.faces;
  return h;
}

void add_subject(store::Bank& bank, const std::string& id, const Mesh& tmpl, const Mesh& scan) {
  store::SubjectHeader h = subject_header(id, tmpl, scan);
  store::SubjectWriter w = bank.begin_subject(h, false);
  std::vector<SkinTuple> tuples(scan.vertices.size());
  std::vector<Vec3f> unmapped;
  const std::uint32_t domain = std::uint32_t(tmpl.faces.size() * 4);
  for (std::size_t i = 0; i < tuples.size(); ++i) {
    if (i % 10 == 3) {
      tuples[i] = SkinTuple{};  // unmapped
      unmapped.push_back(scan.vertices[i]);
    } else {
      tuples[i] = SkinTuple{std::uint32_t(i * 7 % domain), 0.25f, 0.25f, 0.001f * float(i % 13)};
    }
  }
  w.append_skin(tuples, unmapped);
  w.append_faces(scan.faces);
  h.info.mapped_count = tuples.size() - unmapped.size();
  h.info.covered_count = h.info.mapped_count;
  w.commit(h.info);
}

//! Edit programs for the structure-aware bank harnesses (their input formats are at the top of
//! fuzz_bank_attributes.cpp and fuzz_bank_structure.cpp): one per kind of damage they look for.
void write_edit_seeds(const fs::path& attributes, const fs::path& structure) {
  const auto bytes = [](std::initializer_list<unsigned> b) {
    std::string s;
    for (unsigned v : b) s += char(v);
    return s;
  };
  const auto raw = [](auto value) {
    return std::string(reinterpret_cast<const char*>(&value), sizeof value);
  };
  // [attribute][kind][length][bytes]: attribute indices as in fuzz_bank_attributes.cpp's kTargets.
  write_file(attributes / "scale_nan", bytes({14, 3, 8}) + raw(std::nan("")));
  write_file(attributes / "scale_zero", bytes({14, 3, 8}) + raw(0.0));
  write_file(attributes / "deep_parameters", bytes({11, 2, 1, 100}));
  write_file(attributes / "parameters_not_json", bytes({11, 0, 5}) + "{\"a\":");
  write_file(attributes / "source_hash_vlen", bytes({2, 1, 24}) + "xxh3-64:0000000000000000");
  std::string rotation = bytes({15, 4, 72});
  for (int i = 0; i < 9; ++i) rotation += raw(i == 0 ? std::nan("") : double(i % 4 == 0));
  write_file(attributes / "rotation_nan", rotation);
  write_file(attributes / "no_checksum", bytes({17, 7, 0}));
  write_file(attributes / "vertex_count_huge", bytes({3, 5, 8}) + raw(std::uint64_t(1) << 40));
  write_file(attributes / "binary_id", bytes({0, 0, 6}) + std::string("a\x01\xff\n\x1b", 5) + "a");
  write_file(attributes / "layout_version", bytes({21, 6, 4}) + raw(std::int32_t(99)));
  // [operation][target][other][a u32][b u32]: target indices as in fuzz_bank_structure.cpp's kTargets.
  write_file(structure / "faces_declared_not_stored",
             bytes({1, 7, 0}) + raw(std::uint32_t(1) << 20) + raw(std::uint32_t(0x94)));
  write_file(structure / "uvd_deleted", bytes({0, 3, 0}) + raw(std::uint32_t(0)) + raw(std::uint32_t(0)));
  write_file(structure / "skin_links_to_subjects",
             bytes({7, 17, 19}) + raw(std::uint32_t(0)) + raw(std::uint32_t(1)));
  write_file(structure / "uvd_value_1e38", bytes({4, 3, 0}) + raw(std::uint32_t(5)) + raw(1e38f));
  write_file(structure / "template_faces_as_floats",
             bytes({5, 13, 0}) + raw(std::uint32_t(50)) + raw(std::uint32_t(0)));
  write_file(structure / "skin_triangle_shortened",
             bytes({3, 2, 0}) + raw(std::uint32_t(100)) + raw(std::uint32_t(0)));
  write_file(structure / "base_is_template",
             bytes({6, 0, 12}) + raw(std::uint32_t(0)) + raw(std::uint32_t(0)));
  write_file(structure / "contiguous_unallocated",
             bytes({2, 9, 0}) + raw(std::uint32_t(337)) + raw(std::uint32_t(0)));
}

//! $SKINBANK_DATA if set, else the data folder the build was configured with (tests/common/test_data.h
//! reads it the same way; that header needs GoogleTest, which this tool does not link).
fs::path shared_data_dir() {
  if (const char* env = std::getenv("SKINBANK_DATA"); env && *env) return env;
  return SKINBANK_DEFAULT_DATA;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::cerr << "usage: make_fuzz_seeds [<shared data dir>] <out dir>\n";
    return 2;
  }
  try {
    const fs::path data = argc == 3 ? fs::path(argv[1]) : shared_data_dir(), out = argv[argc - 1];
    for (const char* d :
         {"ply", "obj", "stl", "landmarks_csv", "landmarks_pp", "bank", "bank_attributes", "bank_structure"})
      fs::create_directories(out / d);
    write_edit_seeds(out / "bank_attributes", out / "bank_structure");
    const Mesh tmpl = stream::read_mesh(data / "canonical_face_model.obj");
    const Mesh tmpl_piece = piece(data / "canonical_face_model.obj", 60);
    const Mesh face_piece = piece(data / "facefuns" / "f26.ply", 150);
    for (const auto& [m, stem] : {std::pair{&tmpl_piece, "template"}, std::pair{&face_piece, "f26"}}) {
      write_plys(*m, out / "ply", stem);
      write_objs(*m, out / "obj", stem);
      write_stls(*m, out / "stl", stem);
    }
    const auto names = stream::read_template_landmarks(data / "canonical_face_landmarks.csv");
    write_landmarks(tmpl, names, data, out / "landmarks_csv", out / "landmarks_pp");

    store::TemplateRecord record;
    record.mesh = tmpl;
    record.source = "canonical_face_model.obj";
    for (const auto& n : names) {
      record.landmark_names.push_back(n.name);
      record.landmark_vertices.push_back(n.vertex);
    }
    for (const char* name : {"empty.h5", "two_subjects.h5"}) fs::remove(out / "bank" / name);
    { store::Bank::create(out / "bank" / "empty.h5", record); }
    {
      store::Bank bank = store::Bank::create(out / "bank" / "two_subjects.h5", record);
      add_subject(bank, "f26", tmpl, face_piece);
      add_subject(bank, "t", tmpl, tmpl_piece);
    }
    for (const char* name : {"empty.h5.lock", "two_subjects.h5.lock"}) fs::remove(out / "bank" / name);
  } catch (const std::exception& e) {
    std::cerr << "make_fuzz_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
