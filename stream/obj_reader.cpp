// Wavefront OBJ reader: `v x y z [w]` and `f` statements with `v`, `v/vt`, `v//vn` or `v/vt/vn`
// corners, negative (relative) indices and polygons (fan-triangulated); every other statement
// (vt, vn, g, o, s, usemtl, mtllib, l, p, ...) is ignored; texture coordinates, normals and materials
// are named in info().ignored. OBJ has no header, so open() makes one
// counting pass over the file; the vertex and face passes are then separate line-by-line scans.
// Relative indices count the `v` lines before the `f` line, which is why the face pass also counts
// vertices as it goes.
#include <cfloat>

#include "stream/detail/byte_source.h"
#include "stream/detail/readers.h"

namespace skinbank::stream::detail {
namespace {

enum class Statement { Vertex, Face, Other };

Statement classify(std::string_view line, std::string_view& rest) {
  rest = line;
  const std::string_view kw = next_word(rest);
  if (kw == "v") return Statement::Vertex;
  if (kw == "f") return Statement::Face;
  return Statement::Other;
}

class ObjReader final : public MeshReader {
 public:
  ObjReader(const std::filesystem::path& path, const ReaderOptions& options)
      : vsrc_(std::make_unique<ByteSource>(path)) {
    info_.path = path;
    info_.format = MeshFormat::Obj;
    info_.file_size = vsrc_->size();
    std::string_view line, rest;
    std::uint64_t texcoords = 0, normals = 0, materials = 0;
    while (next_line(*vsrc_, line)) {
      switch (classify(line, rest)) {
        case Statement::Vertex:
          ++info_.vertex_count;
          break;
        case Statement::Face:
          ++info_.face_records;
          break;
        case Statement::Other: {
          std::string_view r = line;
          const std::string_view kw = next_word(r);
          if (kw == "vt")
            ++texcoords;
          else if (kw == "vn")
            ++normals;
          else if (kw == "mtllib" || kw == "usemtl")
            ++materials;
          break;
        }
      }
    }
    // Named for the caller's warning: what this reader reads past.
    if (texcoords) info_.ignored.push_back(std::to_string(texcoords) + " texture coordinates (vt)");
    if (normals) info_.ignored.push_back(std::to_string(normals) + " normals (vn)");
    if (materials) info_.ignored.push_back("materials (mtllib/usemtl)");
    if (info_.vertex_count > options.max_elements || info_.face_records > options.max_elements)
      throw FormatError(vsrc_->file(),
                        "more vertices or faces than the limit of " + std::to_string(options.max_elements));
    vsrc_->seek(0, 1);
  }

  std::size_t read_vertices(std::span<Vec3f> out) override {
    ByteSource& s = *vsrc_;
    std::size_t done = 0;
    std::string_view line, rest;
    while (done < out.size() && v_read_ < info_.vertex_count && next_line(s, line)) {
      if (classify(line, rest) != Statement::Vertex) continue;
      double xyz[3];
      for (double& c : xyz) {
        const std::string_view w = next_word(rest);
        if (w.empty()) fail(s, "vertex with fewer than three coordinates");
        if (!parse_double(w, c)) fail(s, "malformed number '" + std::string(w) + "'");
        if (!(std::fabs(c) <= double(FLT_MAX))) fail(s, "non-finite or out-of-range vertex coordinate");
      }
      out[done++] = {float(xyz[0]), float(xyz[1]), float(xyz[2])};
      ++v_read_;
    }
    if (done < out.size() && v_read_ < info_.vertex_count)
      fail(s, "file changed while reading: fewer vertices than counted");
    return done;
  }
  void rewind_vertices() override {
    vsrc_->seek(0, 1);
    v_read_ = 0;
  }

  std::size_t read_triangles(std::vector<Tri>& out, std::size_t max_triangles) override {
    if (!fsrc_) fsrc_ = std::make_unique<ByteSource>(info_.path);
    ByteSource& s = *fsrc_;
    std::size_t appended = 0;
    std::string_view line, rest;
    while (appended < max_triangles && f_read_ < info_.face_records && next_line(s, line)) {
      const Statement st = classify(line, rest);
      if (st == Statement::Vertex) ++f_vertices_seen_;
      if (st != Statement::Face) continue;
      ++f_read_;
      polygon_.clear();
      for (std::string_view w = next_word(rest); !w.empty() && w.front() != '#'; w = next_word(rest)) {
        const std::string_view v = w.substr(0, w.find('/'));
        std::int64_t idx;
        if (!parse_int(v, idx)) fail(s, "malformed face corner '" + std::string(w) + "'");
        // 1-based; negative counts back from the last vertex defined so far.
        std::int64_t resolved = idx > 0 ? idx - 1 : static_cast<std::int64_t>(f_vertices_seen_) + idx;
        if (idx == 0 || resolved < 0 || static_cast<std::uint64_t>(resolved) >= info_.vertex_count)
          fail(s, "vertex index " + std::to_string(idx) + " outside the " +
                      std::to_string(info_.vertex_count) + " vertices");
        polygon_.push_back(static_cast<std::uint32_t>(resolved));
      }
      if (polygon_.size() < 3) fail(s, "face with fewer than three corners");
      for (std::size_t i = 2; i < polygon_.size(); ++i)
        out.push_back({polygon_[0], polygon_[i - 1], polygon_[i]});
      appended += polygon_.size() - 2;
    }
    if (appended < max_triangles && f_read_ < info_.face_records)
      fail(s, "file changed while reading: fewer faces than counted");
    return appended;
  }
  void rewind_triangles() override {
    if (fsrc_) fsrc_->seek(0, 1);
    f_read_ = 0;
    f_vertices_seen_ = 0;
  }

 private:
  [[noreturn]] static void fail(const ByteSource& s, const std::string& problem) {
    // line() already moved past the line being parsed.
    throw FormatError(s.file(), FormatError::Unit::Line, s.line() - 1, problem);
  }
  static bool next_line(ByteSource& s, std::string_view& line) {
    const auto st = s.read_line(line);
    if (st == ByteSource::LineStatus::TooLong)
      throw FormatError(s.file(), FormatError::Unit::Line, s.line(), "line longer than the read buffer");
    return st == ByteSource::LineStatus::Ok;
  }

  std::unique_ptr<ByteSource> vsrc_, fsrc_;
  std::uint64_t v_read_ = 0;
  std::uint64_t f_read_ = 0;
  std::uint64_t f_vertices_seen_ = 0;
  std::vector<std::uint32_t> polygon_;
};

}  // namespace

std::unique_ptr<MeshReader> open_obj(const std::filesystem::path& path, const ReaderOptions& options) {
  return std::make_unique<ObjReader>(path, options);
}

}  // namespace skinbank::stream::detail
