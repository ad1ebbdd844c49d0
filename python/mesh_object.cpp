#include "python/mesh_object.h"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstring>

#include "core/errors.h"
#include "stream/mesh_reader.h"
#include "stream/texture_file.h"

namespace skinbank::python {
namespace {

class MemoryWriter final : public stream::MeshWriter {
 public:
  MemoryWriter(MeshData& out, std::uint64_t vertices, std::uint64_t triangles, const AttributeLayout& layout)
      : out_(out) {
    const AttributeLayout given = layout;  // `layout` may be out's own, reset here
    out_ = MeshData{};
    out_.layout = given;
    out_.mesh.vertices.reserve(vertices);
    out_.mesh.faces.reserve(triangles);
  }
  void write_vertices(std::span<const Vec3f> v) override {
    out_.mesh.vertices.insert(out_.mesh.vertices.end(), v.begin(), v.end());
  }
  void write_attributed_vertices(std::span<const Vec3f> v, const VertexAttributes& a) override {
    write_vertices(v);
    const auto append = [](auto& to, const auto& from) { to.insert(to.end(), from.begin(), from.end()); };
    append(out_.vertex.colour_u8, a.colour_u8);
    append(out_.vertex.colour_f32, a.colour_f32);
    append(out_.vertex.normals, a.normals);
    append(out_.vertex.texcoords, a.texcoords);
  }
  void write_triangles(std::span<const Tri> t) override {
    out_.mesh.faces.insert(out_.mesh.faces.end(), t.begin(), t.end());
  }
  void write_textured_triangles(std::span<const Tri> t, std::span<const CornerTexCoords> c) override {
    write_triangles(t);
    if (out_.layout.texcoords == TexCoordKind::PerCorner)
      out_.corners.insert(out_.corners.end(), c.begin(), c.end());
  }
  void finish() override {}

 private:
  MeshData& out_;
};

template <class T>
py::array_t<T> array_of(const T* data, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  if (a.size() > 0) std::memcpy(a.mutable_data(), data, std::size_t(a.size()) * sizeof(T));
  return a;
}

//! `a` as a C-contiguous array of T with `columns` columns (and n rows, or `rows` when it is given).
template <class T>
py::array_t<T, py::array::c_style | py::array::forcecast> checked(const py::object& a, const char* name,
                                                                  std::vector<py::ssize_t> tail,
                                                                  std::optional<std::size_t> rows,
                                                                  const char* expected) {
  const py::array any = py::array::ensure(a);
  if (!any) throw InvalidInput(std::string(name) + " must be an array (" + expected + ")");
  const auto v = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(any);
  bool ok = v && v.ndim() == py::ssize_t(1 + tail.size());
  for (std::size_t k = 0; ok && k < tail.size(); ++k) ok = v.shape(py::ssize_t(k + 1)) == tail[k];
  if (!ok) throw InvalidInput(std::string(name) + " must be " + expected);
  if (rows && std::size_t(v.shape(0)) != *rows)
    throw InvalidInput(std::string(name) + " has " + std::to_string(v.shape(0)) + " rows, not " +
                       std::to_string(*rows));
  if constexpr (std::is_floating_point_v<T>)
    for (py::ssize_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v.data()[i]))
        throw InvalidInput(std::string(name) + " has a value that is not finite");
  return v;
}

template <class T, class V>
void copy_into(std::vector<V>& out, const py::array_t<T, py::array::c_style | py::array::forcecast>& a,
               std::size_t count) {
  static_assert(std::is_trivially_copyable_v<V>);
  out.resize(count);
  if (count > 0) std::memcpy(static_cast<void*>(out.data()), a.data(), std::size_t(a.size()) * sizeof(T));
}

}  // namespace

std::unique_ptr<stream::MeshWriter> memory_writer(MeshData& out, std::uint64_t vertices,
                                                  std::uint64_t triangles, const AttributeLayout& layout) {
  return std::make_unique<MemoryWriter>(out, vertices, triangles, layout);
}

MeshData read_mesh_data(const std::filesystem::path& path) {
  MeshData m;
  auto reader = stream::MeshReader::open(path);
  m.layout = reader->info().attributes;
  constexpr std::size_t chunk = 1 << 16;
  std::vector<Vec3f> buffer(chunk);
  VertexAttributes part;
  MemoryWriter into(m, reader->info().vertex_count, 0, m.layout);
  for (std::size_t n; (n = reader->read_vertices_and_attributes(buffer, part)) > 0;)
    into.write_attributed_vertices(std::span<const Vec3f>(buffer).first(n), part);
  std::vector<Tri> triangles;
  std::vector<CornerTexCoords> corners;
  while (reader->read_triangles_and_texcoords(triangles, corners, chunk) > 0) {
    into.write_textured_triangles(triangles, corners);
    triangles.clear();
    corners.clear();
  }
  if (!m.layout.texture.empty()) m.texture = stream::texture_path(path, m.layout.texture);
  return m;
}

void write_mesh_data(const std::filesystem::path& path, const MeshData& m) {
  const stream::MeshFormat format = stream::format_from_extension(path);
  AttributeLayout layout = m.layout;
  layout.texture.clear();
  std::filesystem::path texture_target;
  if (!m.texture.empty() && format != stream::MeshFormat::Stl) {
    stream::check_texture_file(m.texture);
    layout.texture = m.texture.filename().string();
    texture_target = stream::texture_beside(path, layout.texture);
  }
  std::vector<std::string> comments = m.provenance;
  comments.push_back(std::string("written by skinbank ") + SKINBANK_VERSION + " (Python write_mesh)");
  auto writer = stream::MeshWriter::open(path, m.mesh.vertices.size(), m.mesh.faces.size(), comments, layout);
  writer->write_attributed_vertices(m.mesh.vertices, m.vertex);
  writer->write_textured_triangles(m.mesh.faces, m.corners);
  writer->finish();
  if (!texture_target.empty()) stream::place_texture(m.texture, texture_target, stream::TextureOutput::Copy);
}

PyMesh to_python(const MeshData& m) {
  const auto n = py::ssize_t(m.mesh.vertices.size());
  PyMesh p;
  p.vertices = array_of(reinterpret_cast<const float*>(m.mesh.vertices.data()), {n, 3});
  p.faces = array_of(reinterpret_cast<const std::uint32_t*>(m.mesh.faces.data()),
                     {py::ssize_t(m.mesh.faces.size()), 3});
  const py::ssize_t channels = m.layout.colour_channels;
  if (m.layout.colour == ColourType::UInt8)
    p.colors = array_of(m.vertex.colour_u8.data(), {n, channels});
  else if (m.layout.colour == ColourType::Float32)
    p.colors = array_of(m.vertex.colour_f32.data(), {n, channels});
  else
    p.colors = py::none();
  p.normals = m.layout.normals
                  ? py::object(array_of(reinterpret_cast<const float*>(m.vertex.normals.data()), {n, 3}))
                  : py::none();
  if (m.layout.texcoords == TexCoordKind::PerVertex)
    p.uvs = array_of(reinterpret_cast<const float*>(m.vertex.texcoords.data()), {n, 2});
  else if (m.layout.texcoords == TexCoordKind::PerCorner)
    p.uvs = array_of(reinterpret_cast<const float*>(m.corners.data()), {py::ssize_t(m.corners.size()), 3, 2});
  else
    p.uvs = py::none();
  if (!m.texture.empty()) p.texture = m.texture;
  p.provenance = m.provenance;
  return p;
}

MeshData from_python(const PyMesh& p) {
  MeshData m;
  const auto v = checked<float>(p.vertices, "vertices", {3}, std::nullopt, "an n x 3 array");
  const std::size_t n = std::size_t(v.shape(0));
  copy_into(m.mesh.vertices, v, n);
  const auto f =
      checked<std::uint32_t>(p.faces, "faces", {3}, std::nullopt, "an m x 3 array of vertex indices");
  copy_into(m.mesh.faces, f, std::size_t(f.shape(0)));
  for (const Tri& t : m.mesh.faces)
    for (std::uint32_t i : t)
      if (i >= n)
        throw InvalidInput("faces: index " + std::to_string(i) + " is out of range (" + std::to_string(n) +
                           " vertices)");
  if (!p.colors.is_none()) {
    const py::array c = py::array::ensure(p.colors);
    if (!c || c.ndim() != 2 || (c.shape(1) != 3 && c.shape(1) != 4))
      throw InvalidInput("colors must be an n x 3 or n x 4 array");
    m.layout.colour_channels = int(c.shape(1));
    if (c.dtype().is(py::dtype::of<std::uint8_t>())) {
      m.layout.colour = ColourType::UInt8;
      m.vertex.colour_u8.resize(n * std::size_t(c.shape(1)));
      const auto a = checked<std::uint8_t>(c, "colors", {c.shape(1)}, n, "an n x 3 or n x 4 array");
      copy_into(m.vertex.colour_u8, a, m.vertex.colour_u8.size());
    } else if (c.dtype().kind() == 'f') {
      m.layout.colour = ColourType::Float32;
      const auto a = checked<float>(c, "colors", {c.shape(1)}, n, "an n x 3 or n x 4 array");
      copy_into(m.vertex.colour_f32, a, n * std::size_t(c.shape(1)));
    } else {
      throw InvalidInput("colors must be uint8 (0-255) or floating point, not " +
                         py::str(c.dtype()).cast<std::string>());
    }
  }
  if (!p.normals.is_none()) {
    m.layout.normals = true;
    copy_into(m.vertex.normals, checked<float>(p.normals, "normals", {3}, n, "an n x 3 array"), n);
  }
  if (!p.uvs.is_none()) {
    const py::array u = py::array::ensure(p.uvs);
    if (u && u.ndim() == 3) {
      m.layout.texcoords = TexCoordKind::PerCorner;
      const auto a = checked<float>(u, "uvs", {3, 2}, m.mesh.faces.size(), "an n x 2 or m x 3 x 2 array");
      copy_into(m.corners, a, m.mesh.faces.size());
    } else {
      m.layout.texcoords = TexCoordKind::PerVertex;
      copy_into(m.vertex.texcoords, checked<float>(u, "uvs", {2}, n, "an n x 2 or m x 3 x 2 array"), n);
    }
  }
  if (p.texture) m.texture = *p.texture;
  m.provenance = p.provenance;
  return m;
}

void bind_mesh(py::module_& module) {
  py::class_<PyMesh>(module, "Mesh",
                     "A triangle mesh with its attributes, in the frame and unit of what it came from (a "
                     "scan file's coordinates, or the shape's scan frame for a reconstitution).\n\n"
                     "vertices: float32 n x 3. faces: uint32 m x 3, counter-clockwise seen from outside.\n"
                     "colors: n x 3 or n x 4, uint8 (0-255) or float32 (as the file stores them), or None.\n"
                     "normals: float32 n x 3 as stored (not renormalized), or None.\n"
                     "uvs: float32 texture coordinates with v upward (OBJ's convention), n x 2 (one per "
                     "vertex) or m x 3 x 2 (one per triangle corner), or None.\n"
                     "texture: the texture image's path (or its name when it was not found), or None.\n"
                     "provenance: what made the mesh, one line each (written into PLY and OBJ headers).")
      .def(py::init([](py::object vertices, py::object faces, py::object colors, py::object normals,
                       py::object uvs, std::optional<std::filesystem::path> texture,
                       std::vector<std::string> provenance) {
             PyMesh p{std::move(vertices), std::move(faces),   std::move(colors),    std::move(normals),
                      std::move(uvs),      std::move(texture), std::move(provenance)};
             return to_python(from_python(p));  // checked, and held as the library's arrays
           }),
           py::arg("vertices"), py::arg("faces"), py::arg("colors") = py::none(),
           py::arg("normals") = py::none(), py::arg("uvs") = py::none(), py::arg("texture") = py::none(),
           py::arg("provenance") = std::vector<std::string>{})
      .def_readwrite("vertices", &PyMesh::vertices)
      .def_readwrite("faces", &PyMesh::faces)
      .def_readwrite("colors", &PyMesh::colors)
      .def_readwrite("normals", &PyMesh::normals)
      .def_readwrite("uvs", &PyMesh::uvs)
      .def_readwrite("texture", &PyMesh::texture)
      .def_readwrite("provenance", &PyMesh::provenance)
      .def("__repr__", [](const PyMesh& p) {
        const auto rows = [](const py::object& a) {
          return a.is_none() ? std::string("None") : py::str(a.attr("shape")).cast<std::string>();
        };
        return "Mesh(vertices " + rows(p.vertices) + ", faces " + rows(p.faces) + ", colors " +
               rows(p.colors) + ", normals " + rows(p.normals) + ", uvs " + rows(p.uvs) + ")";
      });
}

}  // namespace skinbank::python
