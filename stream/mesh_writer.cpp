// Streaming mesh writers. All three write through one 1 MiB buffer into `<path>.partial` and check
// every fwrite/fflush/fclose, so a full disk is a FormatError naming the file, and only finish()
// renames the complete file into place.
#include "stream/mesh_writer.h"

#include <array>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <string>
#include <unordered_map>
#include <vector>

#include "stream/partial_files.h"

namespace skinbank::stream {
namespace {

class FileSink {
 public:
  explicit FileSink(const std::filesystem::path& path)
      : path_(path),
        partial_(path.string() + ".partial"),
        registration_(partial_),
        buffer_(std::size_t(1) << 20) {
    fp_ = std::fopen(partial_.c_str(), "wb");
    if (!fp_) throw FormatError(path_.string(), std::string("cannot create file: ") + std::strerror(errno));
  }
  ~FileSink() {
    if (fp_) {
      std::fclose(fp_);
      std::error_code ec;
      std::filesystem::remove(partial_, ec);
    }
  }
  FileSink(const FileSink&) = delete;
  FileSink& operator=(const FileSink&) = delete;

  void write(const void* data, std::size_t n) {
    const auto* p = static_cast<const char*>(data);
    while (n > 0) {
      if (used_ == buffer_.size()) flush_buffer();
      const std::size_t k = std::min(n, buffer_.size() - used_);
      std::memcpy(buffer_.data() + used_, p, k);
      used_ += k;
      p += k;
      n -= k;
    }
  }
  void write(std::string_view s) { write(s.data(), s.size()); }
  //! Up to `records` records of `size` bytes written in place (at least one; size <= the buffer):
  //! fill them, then advance(). Writing many small records this way saves a copy call per record.
  std::span<char> room(std::size_t records, std::size_t size) {
    if (buffer_.size() - used_ < size) flush_buffer();
    const std::size_t n = std::min(records, (buffer_.size() - used_) / size);
    return {buffer_.data() + used_, n * size};
  }
  void advance(std::size_t bytes) { used_ += bytes; }

  //! Flushes, closes and renames the partial file onto the target.
  void commit() {
    flush_buffer();
    std::FILE* fp = fp_;
    fp_ = nullptr;
    const bool ok = std::fflush(fp) == 0 && std::fclose(fp) == 0;
    std::error_code ec;
    if (!ok) {
      const int err = errno;
      std::filesystem::remove(partial_, ec);
      throw FormatError(path_.string(), std::string("write failed: ") + std::strerror(err));
    }
    std::filesystem::rename(partial_, path_, ec);
    if (ec) {
      std::filesystem::remove(partial_, ec);
      throw FormatError(path_.string(), "cannot rename the finished file into place: " + ec.message());
    }
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  void flush_buffer() {
    if (used_ == 0) return;
    if (std::fwrite(buffer_.data(), 1, used_, fp_) != used_)
      throw FormatError(path_.string(), std::string("write failed (disk full?): ") + std::strerror(errno));
    used_ = 0;
  }

  std::filesystem::path path_;
  std::filesystem::path partial_;
  PartialFile registration_;  //!< removed by an interrupt handler while it exists
  std::FILE* fp_ = nullptr;
  std::vector<char> buffer_;
  std::size_t used_ = 0;
};

template <class T>
void put_le(FileSink& sink, T v) {
  static_assert(std::endian::native == std::endian::little, "writers assume a little-endian host");
  sink.write(&v, sizeof v);
}

class WriterBase : public MeshWriter {
 public:
  //! `given` is what the caller passes, `written` the part of it this format keeps.
  WriterBase(const std::filesystem::path& path, std::uint64_t vertex_count, std::uint64_t triangle_count,
             const AttributeLayout& given = {}, const AttributeLayout& written = {})
      : sink_(path),
        vertex_count_(vertex_count),
        triangle_count_(triangle_count),
        given_(given),
        layout_(written) {}

  void write_vertices(std::span<const Vec3f> vertices) final {
    if (given_.colour != ColourType::None || given_.normals || given_.texcoords == TexCoordKind::PerVertex)
      invalid("vertices written without their attributes (" + describe(given_) + ")");
    write_attributed_vertices(vertices, VertexAttributes{});
  }
  void write_attributed_vertices(std::span<const Vec3f> vertices, const VertexAttributes& a) final {
    if (triangles_written_ > 0) invalid("vertices written after triangles");
    if (vertices.size() > vertex_count_ - vertices_written_) invalid("more vertices than declared");
    for (const Vec3f& v : vertices)
      if (!is_finite(v)) invalid("non-finite vertex coordinate");
    const std::size_t n = vertices.size(), channels = std::size_t(given_.colour_channels);
    if (a.colour_u8.size() != (given_.colour == ColourType::UInt8 ? n * channels : 0) ||
        a.colour_f32.size() != (given_.colour == ColourType::Float32 ? n * channels : 0) ||
        a.normals.size() != (given_.normals ? n : 0) ||
        a.texcoords.size() != (given_.texcoords == TexCoordKind::PerVertex ? n : 0))
      invalid("vertex attributes do not match the " + std::to_string(n) + " vertices (" + describe(given_) +
              ")");
    put_vertices(vertices, a);
    vertices_written_ += vertices.size();
  }
  void write_triangles(std::span<const Tri> triangles) final {
    if (given_.texcoords == TexCoordKind::PerCorner)
      invalid("triangles written without their corners' texture coordinates");
    write_textured_triangles(triangles, {});
  }
  void write_textured_triangles(std::span<const Tri> triangles, std::span<const CornerTexCoords> uv) final {
    if (vertices_written_ != vertex_count_) invalid("triangles written before all vertices");
    if (triangles.size() > triangle_count_ - triangles_written_) invalid("more triangles than declared");
    if (uv.size() != (given_.texcoords == TexCoordKind::PerCorner ? triangles.size() : 0))
      invalid("corner texture coordinates do not match the " + std::to_string(triangles.size()) +
              " triangles");
    for (const Tri& t : triangles)
      for (std::uint32_t i : t)
        if (i >= vertex_count_) invalid("triangle index " + std::to_string(i) + " outside the vertices");
    put_triangles(triangles, uv);
    triangles_written_ += triangles.size();
  }
  void finish() final {
    if (finished_) invalid("finish() called twice");
    if (vertices_written_ != vertex_count_ || triangles_written_ != triangle_count_)
      invalid("wrote " + std::to_string(vertices_written_) + " vertices and " +
              std::to_string(triangles_written_) + " triangles, declared " + std::to_string(vertex_count_) +
              " and " + std::to_string(triangle_count_));
    finish_companions();
    sink_.commit();
    finished_ = true;
  }

 protected:
  virtual void put_vertices(std::span<const Vec3f> vertices, const VertexAttributes& attributes) = 0;
  virtual void put_triangles(std::span<const Tri> triangles, std::span<const CornerTexCoords> texcoords) = 0;
  //! Files written beside the mesh (an OBJ's material library), before the mesh is renamed into place.
  virtual void finish_companions() {}
  [[noreturn]] void invalid(const std::string& problem) const {
    throw InvalidInput(sink_.path().string() + ": " + problem);
  }

  FileSink sink_;
  std::uint64_t vertex_count_, triangle_count_;
  AttributeLayout given_;   //!< what the caller's rows carry
  AttributeLayout layout_;  //!< what this writer writes of them (written_attributes)
  std::uint64_t vertices_written_ = 0, triangles_written_ = 0;
  bool finished_ = false;
};

//! A header comment on one line: control characters (line breaks included) become spaces.
std::string comment_line(const std::string& text) {
  std::string out = text;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  return out;
}

//! Binary little-endian PLY: float x, y, z and `list uchar uint vertex_indices`.
class PlyWriter final : public WriterBase {
 public:
  PlyWriter(const std::filesystem::path& path, std::uint64_t vc, std::uint64_t tc,
            const std::vector<std::string>& comments, const AttributeLayout& attributes)
      : WriterBase(path, vc, tc, attributes, written_attributes(MeshFormat::Ply, attributes)) {
    std::string lines;
    for (const std::string& c : comments) lines += "comment " + comment_line(c) + "\n";
    if (!layout_.texture.empty()) lines += "comment TextureFile " + comment_line(layout_.texture) + "\n";
    std::string props = "property float x\nproperty float y\nproperty float z\n";
    if (layout_.normals) props += "property float nx\nproperty float ny\nproperty float nz\n";
    if (layout_.colour != ColourType::None) {
      const std::string type = layout_.colour == ColourType::UInt8 ? "uchar" : "float";
      for (const char* c : {"red", "green", "blue", "alpha"}) {
        if (std::string(c) == "alpha" && layout_.colour_channels != 4) break;
        props += "property " + type + " " + c + "\n";
      }
    }
    if (layout_.texcoords == TexCoordKind::PerVertex) props += "property float s\nproperty float t\n";
    std::string face_props = "property list uchar uint vertex_indices\n";
    if (layout_.texcoords == TexCoordKind::PerCorner) face_props += "property list uchar float texcoord\n";
    sink_.write("ply\nformat binary_little_endian 1.0\ncomment written by skinbank\n" + lines +
                "element vertex " + std::to_string(vc) + "\n" + props + "element face " + std::to_string(tc) +
                "\n" + face_props + "end_header\n");
  }

 private:
  void put_vertices(std::span<const Vec3f> vertices, const VertexAttributes& a) override {
    if (!layout_.any() || (!layout_.normals && layout_.colour == ColourType::None &&
                           layout_.texcoords != TexCoordKind::PerVertex)) {
      static_assert(sizeof(Vec3f) == 3 * sizeof(float), "a vertex is its three floats");
      sink_.write(vertices.data(), vertices.size_bytes());
      return;
    }
    const std::size_t channels = std::size_t(layout_.colour_channels);
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      const Vec3f& v = vertices[i];
      const float xyz[3] = {v.x, v.y, v.z};
      sink_.write(xyz, sizeof xyz);
      if (layout_.normals) {
        const float n[3] = {a.normals[i].x, a.normals[i].y, a.normals[i].z};
        sink_.write(n, sizeof n);
      }
      if (layout_.colour == ColourType::UInt8) sink_.write(a.colour_u8.data() + i * channels, channels);
      if (layout_.colour == ColourType::Float32)
        sink_.write(a.colour_f32.data() + i * channels, channels * sizeof(float));
      if (layout_.texcoords == TexCoordKind::PerVertex) sink_.write(a.texcoords[i].data(), 2 * sizeof(float));
    }
  }
  void put_triangles(std::span<const Tri> triangles, std::span<const CornerTexCoords> uv) override {
    if (uv.empty()) {
      for (std::size_t k = 0; k < triangles.size();) {
        const std::span<char> room = sink_.room(triangles.size() - k, 13);
        char* p = room.data();
        for (const std::size_t end = k + room.size() / 13; k < end; ++k, p += 13) {
          p[0] = 3;
          std::memcpy(p + 1, triangles[k].data(), 12);
        }
        sink_.advance(room.size());
      }
      return;
    }
    for (std::size_t k = 0; k < triangles.size(); ++k) {
      char rec[13];
      rec[0] = 3;
      std::memcpy(rec + 1, triangles[k].data(), 12);
      sink_.write(rec, sizeof rec);
      if (!uv.empty()) {
        const char six = 6;
        sink_.write(&six, 1);
        sink_.write(uv[k].data(), 6 * sizeof(float));
      }
    }
  }
};

//! OBJ with shortest round-trip float text (std::to_chars), so values read back bit-exact. Vertex
//! colours go on the `v` lines as float RGB (the extension MeshLab, Open3D and Blender read; 8-bit
//! values as value / 255). Corner texture coordinates are written as `vt` lines before the face that
//! first uses them, one per distinct (vertex, u, v): corners of one vertex that agree share a `vt`, as
//! they did in a file that shared them, and only seams get more than one. That needs, per vertex, its
//! first coordinate and `vt` number (16 bytes), and a map for the further ones along seams.
class ObjWriter final : public WriterBase {
 public:
  ObjWriter(const std::filesystem::path& path, std::uint64_t vc, std::uint64_t tc,
            const std::vector<std::string>& comments, const AttributeLayout& attributes)
      : WriterBase(path, vc, tc, attributes, written_attributes(MeshFormat::Obj, attributes)) {
    std::string lines = "# written by skinbank\n";
    for (const std::string& c : comments) lines += "# " + comment_line(c) + "\n";
    if (!layout_.texture.empty())
      lines += "mtllib " + material_library_path(path).filename().string() + "\nusemtl skinbank\n";
    sink_.write(lines);
    if (layout_.texcoords == TexCoordKind::PerCorner) first_vt_.resize(static_cast<std::size_t>(vc));
  }

 private:
  //! A statement keyword and its numbers, shortest round-trip text.
  template <std::size_t N>
  void put_line(const char* keyword, const std::array<float, N>& values) {
    char line[160];
    char* p = line;
    for (const char* k = keyword; *k; ++k) *p++ = *k;
    for (float c : values) {
      *p++ = ' ';
      p = std::to_chars(p, line + sizeof line, c).ptr;
    }
    *p++ = '\n';
    sink_.write(line, std::size_t(p - line));
  }
  void put_vertices(std::span<const Vec3f> vertices, const VertexAttributes& a) override {
    const std::size_t channels = std::size_t(given_.colour_channels);
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      const Vec3f& v = vertices[i];
      if (given_.colour == ColourType::UInt8) {
        const std::uint8_t* c = a.colour_u8.data() + i * channels;
        put_line<6>("v", {v.x, v.y, v.z, float(c[0]) / 255.f, float(c[1]) / 255.f, float(c[2]) / 255.f});
      } else if (given_.colour == ColourType::Float32) {
        const float* c = a.colour_f32.data() + i * channels;
        put_line<6>("v", {v.x, v.y, v.z, c[0], c[1], c[2]});
      } else {
        put_line<3>("v", {v.x, v.y, v.z});
      }
    }
    if (layout_.normals)
      for (const Vec3f& n : a.normals) put_line<3>("vn", {n.x, n.y, n.z});
    if (layout_.texcoords == TexCoordKind::PerVertex)
      for (const TexCoord& t : a.texcoords) put_line<2>("vt", t);
  }
  //! The `vt` number (1-based) of `uv` at `vertex`, writing a new `vt` line when it has none yet.
  std::uint64_t corner_vt(std::uint32_t vertex, float u, float v) {
    FirstVt& first = first_vt_[vertex];
    const std::uint32_t ub = std::bit_cast<std::uint32_t>(u), vb = std::bit_cast<std::uint32_t>(v);
    if (first.number != 0 && first.u == ub && first.v == vb) return first.number;
    if (first.number != 0) {
      const SeamKey key{vertex, ub, vb};
      const auto found = seams_.find(key);
      if (found != seams_.end()) return found->second;
      put_line<2>("vt", {u, v});
      seams_.emplace(key, ++vt_written_);
      return vt_written_;
    }
    put_line<2>("vt", {u, v});
    first = {ub, vb, ++vt_written_};
    return vt_written_;
  }
  void put_triangles(std::span<const Tri> triangles, std::span<const CornerTexCoords> uv) override {
    std::string line;
    const bool per_vertex = layout_.texcoords == TexCoordKind::PerVertex;
    const auto number = [&](std::uint64_t x) {
      char digits[24];
      line.append(digits, std::to_chars(digits, digits + sizeof digits, x).ptr);
    };
    for (std::size_t k = 0; k < triangles.size(); ++k) {
      std::uint64_t vt[3] = {0, 0, 0};
      if (!uv.empty())
        for (int i = 0; i < 3; ++i) vt[i] = corner_vt(triangles[k][i], uv[k][2 * i], uv[k][2 * i + 1]);
      line = "f";
      for (int i = 0; i < 3; ++i) {
        const std::uint64_t v = std::uint64_t(triangles[k][i]) + 1;
        line += ' ';
        number(v);
        if (!uv.empty() || per_vertex || layout_.normals) {
          line += '/';
          if (!uv.empty()) number(vt[i]);
          if (per_vertex) number(v);
          if (layout_.normals) {
            line += '/';
            number(v);
          }
        }
      }
      line += '\n';
      sink_.write(line);
    }
  }
  void finish_companions() override {
    if (layout_.texture.empty()) return;
    FileSink mtl(material_library_path(sink_.path()));
    mtl.write("# written by skinbank\nnewmtl skinbank\nmap_Kd " + comment_line(layout_.texture) + "\n");
    mtl.commit();
  }

  struct FirstVt {
    std::uint32_t u = 0, v = 0;  //!< the bits of the vertex's first texture coordinate
    std::uint64_t number = 0;    //!< its `vt` number, 0 before the vertex's first corner
  };
  struct SeamKey {
    std::uint32_t vertex, u, v;
    bool operator==(const SeamKey&) const = default;
  };
  struct SeamHash {
    std::size_t operator()(const SeamKey& k) const {
      return std::hash<std::uint64_t>()((std::uint64_t(k.vertex) << 32) ^
                                        (std::uint64_t(k.u) * 0x9e3779b97f4a7c15ull) ^ k.v);
    }
  };
  std::vector<FirstVt> first_vt_;
  std::unordered_map<SeamKey, std::uint64_t, SeamHash> seams_;
  std::uint64_t vt_written_ = 0;
};

//! Binary STL. A facet needs its corner positions, so this writer keeps a copy of every vertex it is
//! given (12 bytes each) until finish(); the facet normal is computed from the corners.
//! A binary STL keeps no attributes.
class StlWriter final : public WriterBase {
 public:
  StlWriter(const std::filesystem::path& path, std::uint64_t vc, std::uint64_t tc,
            const AttributeLayout& given)
      : WriterBase(path, vc, tc, given) {
    if (tc > 0xFFFFFFFFull) invalid("binary STL holds at most 2^32-1 facets");
    // The header must not start with "solid", or readers may take the file for ascii STL.
    char header[80] = {};
    std::memcpy(header, "binary STL written by skinbank", 30);
    sink_.write(header, sizeof header);
    put_le(sink_, static_cast<std::uint32_t>(tc));
    vertices_.reserve(static_cast<std::size_t>(vc));
  }

 private:
  void put_vertices(std::span<const Vec3f> vertices, const VertexAttributes&) override {
    vertices_.insert(vertices_.end(), vertices.begin(), vertices.end());
  }
  void put_triangles(std::span<const Tri> triangles, std::span<const CornerTexCoords>) override {
    for (const Tri& t : triangles) {
      const Vec3f a = vertices_[t[0]], b = vertices_[t[1]], c = vertices_[t[2]];
      const Vec3f n = normalized(cross(b - a, c - a));
      float rec[12] = {n.x, n.y, n.z, a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z};
      sink_.write(rec, sizeof rec);
      const std::uint16_t attribute = 0;
      sink_.write(&attribute, 2);
    }
  }
  std::vector<Vec3f> vertices_;
};

}  // namespace

AttributeLayout written_attributes(MeshFormat format, const AttributeLayout& a) {
  AttributeLayout w;
  if (format == MeshFormat::Stl) return w;
  w = a;
  if (w.texcoords == TexCoordKind::None) w.texture.clear();
  if (format == MeshFormat::Obj && w.colour != ColourType::None) {
    w.colour = ColourType::Float32;  // `v x y z r g b` holds float RGB only
    w.colour_channels = 3;
  }
  return w;
}

std::filesystem::path material_library_path(const std::filesystem::path& path) {
  std::filesystem::path mtl = path;
  mtl.replace_extension(".mtl");
  return mtl;
}

std::unique_ptr<MeshWriter> MeshWriter::open(const std::filesystem::path& path, std::uint64_t vertex_count,
                                             std::uint64_t triangle_count,
                                             const std::vector<std::string>& comments,
                                             const AttributeLayout& attributes) {
  if (vertex_count > 0x100000000ull)
    throw InvalidInput(path.string() + ": more vertices than 32-bit indices can address");
  const MeshFormat format = format_from_extension(path);
  switch (format) {
    case MeshFormat::Ply:
      return std::make_unique<PlyWriter>(path, vertex_count, triangle_count, comments, attributes);
    case MeshFormat::Obj:
      return std::make_unique<ObjWriter>(path, vertex_count, triangle_count, comments, attributes);
    case MeshFormat::Stl:
      return std::make_unique<StlWriter>(path, vertex_count, triangle_count, attributes);
  }
  throw InvalidInput(path.string() + ": unknown mesh format");
}

void write_mesh(const std::filesystem::path& path, const Mesh& mesh,
                const std::vector<std::string>& comments) {
  auto writer = MeshWriter::open(path, mesh.vertices.size(), mesh.faces.size(), comments);
  writer->write_vertices(mesh.vertices);
  writer->write_triangles(mesh.faces);
  writer->finish();
}

}  // namespace skinbank::stream
