// Streaming mesh writers. All three write through one 1 MiB buffer into `<path>.partial` and check
// every fwrite/fflush/fclose, so a full disk is a FormatError naming the file, and only finish()
// renames the complete file into place.
#include "stream/mesh_writer.h"

#include <bit>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <string>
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
  WriterBase(const std::filesystem::path& path, std::uint64_t vertex_count, std::uint64_t triangle_count)
      : sink_(path), vertex_count_(vertex_count), triangle_count_(triangle_count) {}

  void write_vertices(std::span<const Vec3f> vertices) final {
    if (triangles_written_ > 0) invalid("vertices written after triangles");
    if (vertices.size() > vertex_count_ - vertices_written_) invalid("more vertices than declared");
    for (const Vec3f& v : vertices)
      if (!is_finite(v)) invalid("non-finite vertex coordinate");
    put_vertices(vertices);
    vertices_written_ += vertices.size();
  }
  void write_triangles(std::span<const Tri> triangles) final {
    if (vertices_written_ != vertex_count_) invalid("triangles written before all vertices");
    if (triangles.size() > triangle_count_ - triangles_written_) invalid("more triangles than declared");
    for (const Tri& t : triangles)
      for (std::uint32_t i : t)
        if (i >= vertex_count_) invalid("triangle index " + std::to_string(i) + " outside the vertices");
    put_triangles(triangles);
    triangles_written_ += triangles.size();
  }
  void finish() final {
    if (finished_) invalid("finish() called twice");
    if (vertices_written_ != vertex_count_ || triangles_written_ != triangle_count_)
      invalid("wrote " + std::to_string(vertices_written_) + " vertices and " +
              std::to_string(triangles_written_) + " triangles, declared " + std::to_string(vertex_count_) +
              " and " + std::to_string(triangle_count_));
    sink_.commit();
    finished_ = true;
  }

 protected:
  virtual void put_vertices(std::span<const Vec3f> vertices) = 0;
  virtual void put_triangles(std::span<const Tri> triangles) = 0;
  [[noreturn]] void invalid(const std::string& problem) const {
    throw InvalidInput(sink_.path().string() + ": " + problem);
  }

  FileSink sink_;
  std::uint64_t vertex_count_, triangle_count_;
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
            const std::vector<std::string>& comments)
      : WriterBase(path, vc, tc) {
    std::string lines;
    for (const std::string& c : comments) lines += "comment " + comment_line(c) + "\n";
    sink_.write("ply\nformat binary_little_endian 1.0\ncomment written by skinbank\n" + lines +
                "element vertex " + std::to_string(vc) +
                "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(tc) +
                "\nproperty list uchar uint vertex_indices\nend_header\n");
  }

 private:
  void put_vertices(std::span<const Vec3f> vertices) override {
    for (const Vec3f& v : vertices) {
      const float xyz[3] = {v.x, v.y, v.z};
      sink_.write(xyz, sizeof xyz);
    }
  }
  void put_triangles(std::span<const Tri> triangles) override {
    for (const Tri& t : triangles) {
      char rec[13];
      rec[0] = 3;
      std::memcpy(rec + 1, t.data(), 12);
      sink_.write(rec, sizeof rec);
    }
  }
};

//! OBJ with shortest round-trip float text (std::to_chars), so values read back bit-exact.
class ObjWriter final : public WriterBase {
 public:
  ObjWriter(const std::filesystem::path& path, std::uint64_t vc, std::uint64_t tc,
            const std::vector<std::string>& comments)
      : WriterBase(path, vc, tc) {
    std::string lines = "# written by skinbank\n";
    for (const std::string& c : comments) lines += "# " + comment_line(c) + "\n";
    sink_.write(lines);
  }

 private:
  void put_vertices(std::span<const Vec3f> vertices) override {
    char line[128];
    for (const Vec3f& v : vertices) {
      char* p = line;
      *p++ = 'v';
      for (float c : {v.x, v.y, v.z}) {
        *p++ = ' ';
        p = std::to_chars(p, line + sizeof line, c).ptr;
      }
      *p++ = '\n';
      sink_.write(line, std::size_t(p - line));
    }
  }
  void put_triangles(std::span<const Tri> triangles) override {
    char line[64];
    for (const Tri& t : triangles) {
      char* p = line;
      *p++ = 'f';
      for (std::uint32_t i : t) {
        *p++ = ' ';
        p = std::to_chars(p, line + sizeof line, std::uint64_t(i) + 1).ptr;
      }
      *p++ = '\n';
      sink_.write(line, std::size_t(p - line));
    }
  }
};

//! Binary STL. A facet needs its corner positions, so this writer keeps a copy of every vertex it is
//! given (12 bytes each) until finish(); the facet normal is computed from the corners.
class StlWriter final : public WriterBase {
 public:
  StlWriter(const std::filesystem::path& path, std::uint64_t vc, std::uint64_t tc)
      : WriterBase(path, vc, tc) {
    if (tc > 0xFFFFFFFFull) invalid("binary STL holds at most 2^32-1 facets");
    // The header must not start with "solid", or readers may take the file for ascii STL.
    char header[80] = {};
    std::memcpy(header, "binary STL written by skinbank", 30);
    sink_.write(header, sizeof header);
    put_le(sink_, static_cast<std::uint32_t>(tc));
    vertices_.reserve(static_cast<std::size_t>(vc));
  }

 private:
  void put_vertices(std::span<const Vec3f> vertices) override {
    vertices_.insert(vertices_.end(), vertices.begin(), vertices.end());
  }
  void put_triangles(std::span<const Tri> triangles) override {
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

std::unique_ptr<MeshWriter> MeshWriter::open(const std::filesystem::path& path, std::uint64_t vertex_count,
                                             std::uint64_t triangle_count,
                                             const std::vector<std::string>& comments) {
  if (vertex_count > 0x100000000ull)
    throw InvalidInput(path.string() + ": more vertices than 32-bit indices can address");
  switch (format_from_extension(path)) {
    case MeshFormat::Ply:
      return std::make_unique<PlyWriter>(path, vertex_count, triangle_count, comments);
    case MeshFormat::Obj:
      return std::make_unique<ObjWriter>(path, vertex_count, triangle_count, comments);
    case MeshFormat::Stl:
      return std::make_unique<StlWriter>(path, vertex_count, triangle_count);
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
