// Wavefront OBJ reader: `v x y z [w]` and `f` statements with `v`, `v/vt`, `v//vn` or `v/vt/vn`
// corners, negative (relative) indices and polygons (fan-triangulated). Vertex colours in the
// `v x y z r g b` extension that MeshLab, Open3D and ZBrush write are read as float RGB when every `v`
// line has them (a file with colours on some lines only would give the rest no colour, so it keeps
// none and says so). Texture coordinates (`vt`) are
// read per face corner when every corner names one, with the texture image of the material library
// (`map_Kd` of the material the faces use); normals (vn) and every other statement (g, o, s, l, p,
// ...) are skipped, and what is skipped is named in info().ignored / unreadable. OBJ has no header,
// so open() makes one counting pass over the file; the vertex and face passes are then separate
// line-by-line scans. Relative indices count the `v` (and `vt`) lines before the `f` line, which is
// why the face pass also counts them as it goes; the face pass with texture coordinates holds the
// `vt` values read so far (8 bytes each).
#include <cfloat>
#include <sstream>

#include "stream/detail/byte_source.h"
#include "stream/detail/readers.h"
#include "stream/detail/side_files.h"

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
    std::uint64_t texcoords = 0, normals = 0, materials = 0, corners_without_vt = 0, coloured = 0;
    std::string library, material;  // the first mtllib and usemtl
    std::string library_problem;    // why the library was not read
    while (next_line(*vsrc_, line)) {
      switch (classify(line, rest)) {
        case Statement::Vertex: {
          ++info_.vertex_count;
          int values = 0;
          for (std::string_view w = next_word(rest); !w.empty() && w.front() != '#'; w = next_word(rest))
            ++values;
          if (values == 6) ++coloured;
          break;
        }
        case Statement::Face:
          ++info_.face_records;
          for (std::string_view w = next_word(rest); !w.empty() && w.front() != '#'; w = next_word(rest)) {
            const std::size_t slash = w.find('/');
            if (slash == std::string_view::npos || slash + 1 >= w.size() || w[slash + 1] == '/')
              ++corners_without_vt;
          }
          break;
        case Statement::Other: {
          std::string_view r = line;
          const std::string_view kw = next_word(r);
          if (kw == "vt") {
            ++texcoords;
          } else if (kw == "vn") {
            ++normals;
          } else if (kw == "mtllib" || kw == "usemtl") {
            ++materials;
            std::string& name = kw == "mtllib" ? library : material;
            if (name.empty()) name = std::string(trimmed(r));
          }
          break;
        }
      }
    }
    // Named for the caller's warning: what this reader reads past.
    const std::string vt_entry = std::to_string(texcoords) + " texture coordinates (vt)";
    if (texcoords) info_.ignored.push_back(vt_entry);
    if (normals) info_.ignored.push_back(std::to_string(normals) + " normals (vn)");
    if (materials) info_.ignored.push_back("materials (mtllib/usemtl)");
    if (texcoords && corners_without_vt == 0 && info_.face_records > 0) {
      info_.attributes.texcoords = TexCoordKind::PerCorner;
      info_.attributes.texture = texture_of(path, library, material, library_problem);
    } else if (texcoords) {
      info_.unreadable.push_back(corners_without_vt ? vt_entry + ", " + std::to_string(corners_without_vt) +
                                                          " face corners without one"
                                                    : vt_entry);
    }
    if (normals) info_.unreadable.push_back(std::to_string(normals) + " normals (vn)");
    if (coloured && coloured == info_.vertex_count) {
      info_.attributes.colour = ColourType::Float32;
      info_.attributes.colour_channels = 3;
      info_.ignored.push_back("vertex colours (v x y z r g b)");
    } else if (coloured) {
      info_.ignored.push_back("vertex colours on " + std::to_string(coloured) + " of " +
                              std::to_string(info_.vertex_count) + " v lines");
      info_.unreadable.push_back(info_.ignored.back());
    }
    if (materials && info_.attributes.texture.empty())
      info_.unreadable.push_back(library_problem.empty() ? std::string("materials (mtllib/usemtl)")
                                                         : "materials (mtllib " + library + ": " +
                                                               library_problem + ", skipped)");
    if (info_.vertex_count > options.max_elements || info_.face_records > options.max_elements)
      throw FormatError(vsrc_->file(),
                        "more vertices or faces than the limit of " + std::to_string(options.max_elements));
    vsrc_->seek(0, 1);
  }

  std::size_t read_vertices(std::span<Vec3f> out) override { return read_vertex_lines(out, nullptr); }
  std::size_t read_vertices_and_attributes(std::span<Vec3f> out, VertexAttributes& attributes) override {
    attributes.clear();
    return read_vertex_lines(out, info_.attributes.colour == ColourType::None ? nullptr : &attributes);
  }
  std::size_t read_vertex_lines(std::span<Vec3f> out, VertexAttributes* attributes) {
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
      if (!attributes) continue;
      for (int k = 0; k < 3; ++k) {
        const std::string_view w = next_word(rest);
        double c;
        if (w.empty()) fail(s, "file changed while reading: a vertex without its colour");
        if (!parse_double(w, c) || !(std::fabs(c) <= double(FLT_MAX)))
          fail(s, "malformed vertex colour '" + std::string(w) + "'");
        attributes->colour_f32.push_back(float(c));
      }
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
    return read_faces(out, nullptr, max_triangles);
  }
  std::size_t read_triangles_and_texcoords(std::vector<Tri>& out, std::vector<CornerTexCoords>& texcoords,
                                           std::size_t max_triangles) override {
    return read_faces(out, info_.attributes.texcoords == TexCoordKind::PerCorner ? &texcoords : nullptr,
                      max_triangles);
  }

  std::size_t read_faces(std::vector<Tri>& out, std::vector<CornerTexCoords>* corners,
                         std::size_t max_triangles) {
    if (!fsrc_) fsrc_ = std::make_unique<ByteSource>(info_.path);
    ByteSource& s = *fsrc_;
    std::size_t appended = 0;
    std::string_view line, rest;
    while (appended < max_triangles && f_read_ < info_.face_records && next_line(s, line)) {
      const Statement st = classify(line, rest);
      if (st == Statement::Vertex) ++f_vertices_seen_;
      if (st == Statement::Other && line_is_texcoord(line)) {
        ++f_texcoords_seen_;
        if (corners) texcoords_.push_back(parse_texcoord(s, line));
      }
      if (st != Statement::Face) continue;
      ++f_read_;
      polygon_.clear();
      polygon_vt_.clear();
      for (std::string_view w = next_word(rest); !w.empty() && w.front() != '#'; w = next_word(rest)) {
        const std::size_t slash = w.find('/');
        const std::string_view v = w.substr(0, slash);
        std::int64_t idx;
        if (!parse_int(v, idx)) fail(s, "malformed face corner '" + std::string(w) + "'");
        // 1-based; negative counts back from the last vertex defined so far.
        std::int64_t resolved = idx > 0 ? idx - 1 : static_cast<std::int64_t>(f_vertices_seen_) + idx;
        if (idx == 0 || resolved < 0 || static_cast<std::uint64_t>(resolved) >= info_.vertex_count)
          fail(s, "vertex index " + std::to_string(idx) + " outside the " +
                      std::to_string(info_.vertex_count) + " vertices");
        polygon_.push_back(static_cast<std::uint32_t>(resolved));
        if (corners) {
          const std::string_view after =
              slash == std::string_view::npos ? std::string_view() : w.substr(slash + 1);
          std::int64_t t;
          if (!parse_int(after.substr(0, after.find('/')), t))
            fail(s, "face corner '" + std::string(w) + "' names no texture coordinate");
          const std::int64_t rt = t > 0 ? t - 1 : static_cast<std::int64_t>(f_texcoords_seen_) + t;
          if (t == 0 || rt < 0 || static_cast<std::uint64_t>(rt) >= texcoords_.size())
            fail(s, "texture coordinate index " + std::to_string(t) + " outside the " +
                        std::to_string(texcoords_.size()) + " vt defined before this face");
          polygon_vt_.push_back(static_cast<std::uint32_t>(rt));
        }
      }
      if (polygon_.size() < 3) fail(s, "face with fewer than three corners");
      for (std::size_t i = 2; i < polygon_.size(); ++i) {
        out.push_back({polygon_[0], polygon_[i - 1], polygon_[i]});
        if (corners) {
          const TexCoord &a = texcoords_[polygon_vt_[0]], &b = texcoords_[polygon_vt_[i - 1]],
                         &c = texcoords_[polygon_vt_[i]];
          corners->push_back({a[0], a[1], b[0], b[1], c[0], c[1]});
        }
      }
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
    f_texcoords_seen_ = 0;
    texcoords_ = {};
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
  std::uint64_t f_texcoords_seen_ = 0;
  std::vector<std::uint32_t> polygon_, polygon_vt_;
  std::vector<TexCoord> texcoords_;  //!< the vt read so far (face pass with texture coordinates)

  static bool line_is_texcoord(std::string_view line) {
    std::string_view r = line;
    return next_word(r) == "vt";
  }
  //! u and v of a `vt u [v [w]]` line (v = 0 when absent, as the format says).
  static TexCoord parse_texcoord(const ByteSource& s, std::string_view line) {
    std::string_view r = line;
    next_word(r);
    TexCoord uv{0, 0};
    for (int k = 0; k < 2; ++k) {
      const std::string_view w = next_word(r);
      if (w.empty() && k == 1) break;
      double x;
      if (!parse_double(w, x) || !(std::fabs(x) <= double(FLT_MAX)))
        fail(s, "malformed texture coordinate '" + std::string(w) + "'");
      uv[std::size_t(k)] = float(x);
    }
    return uv;
  }
  static std::string_view trimmed(std::string_view r) {
    while (!r.empty() && is_blank(r.front())) r.remove_prefix(1);
    const std::size_t hash = r.find('#');
    if (hash != std::string_view::npos) r = r.substr(0, hash);
    while (!r.empty() && is_blank(r.back())) r.remove_suffix(1);
    return r;
  }
  //! The map_Kd of `material` (or of the first material with one) in the library beside the OBJ, as
  //! a path relative to the OBJ's folder (or absolute); empty when there is none or the library is not
  //! read (`problem` then says why: it is read only as stream/detail/side_files.h allows). The texture image
  //! itself is only named, never read.
  static std::string texture_of(const std::filesystem::path& obj, const std::string& library,
                                const std::string& material, std::string& problem) {
    if (library.empty()) return {};
    const std::optional<std::string> text = read_side_file(obj, library, problem);
    if (!text) return {};
    std::istringstream in(*text);
    std::string line, current, first;
    while (std::getline(in, line)) {
      std::string_view r = line;
      const std::string_view kw = next_word(r);
      if (kw == "newmtl") current = std::string(trimmed(r));
      if (kw != "map_Kd") continue;
      // Options (-s 1 1 1, -o ...) come first, and then the file name is the last word; without
      // options the name is the whole rest of the line (it may hold spaces).
      std::string_view rest = trimmed(r), name = rest;
      if (!rest.empty() && rest.front() == '-')
        for (std::string_view w = next_word(rest); !w.empty(); w = next_word(rest)) name = w;
      if (name.empty()) continue;
      // The name is relative to the library; callers resolve it against the OBJ's folder.
      const std::filesystem::path named(name), folder = std::filesystem::path(library).parent_path();
      const std::string relative =
          named.is_absolute() || folder.empty() ? std::string(name) : (folder / named).string();
      if (current == material) return relative;
      if (first.empty()) first = relative;
    }
    return first;
  }
};

}  // namespace

std::unique_ptr<MeshReader> open_obj(const std::filesystem::path& path, const ReaderOptions& options) {
  return std::make_unique<ObjReader>(path, options);
}

}  // namespace skinbank::stream::detail
