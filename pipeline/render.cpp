// The `render` operation (pipeline/render.h).
#include "pipeline/render.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>

#include "compute/embree_limits.h"
#include "compute/embree_scene.h"
#include "compute/landmarks/image_landmarks.h"
#include "compute/render/bitmap_font.h"
#include "compute/render/colormap.h"
#include "compute/render/typeface.h"
#include "core/errors.h"
#include "pipeline/bank_contents.h"
#include "pipeline/detail/subject_frames.h"
#include "pipeline/landmark_export.h"
#include "pipeline/operation_options.h"
#include "pipeline/reconstitute.h"
#include "store/bank.h"
#include "stream/file_hash.h"
#include "stream/font_file.h"
#include "stream/ibug68.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"
#include "stream/output_guard.h"
#include "stream/png_writer.h"
#include "stream/scan_extent.h"
#include "stream/texture_file.h"

namespace skinbank::pipeline {
namespace {

namespace fs = std::filesystem;
using render::Rgba8;

// A byte count as the command line writes it: 4GiB, 512MiB, 64KiB, or bytes.
std::string byte_size_text(std::uint64_t bytes) {
  if (bytes != 0 && bytes % (1ull << 30) == 0) return std::to_string(bytes >> 30) + "GiB";
  if (bytes != 0 && bytes % (1ull << 20) == 0) return std::to_string(bytes >> 20) + "MiB";
  if (bytes != 0 && bytes % (1ull << 10) == 0) return std::to_string(bytes >> 10) + "KiB";
  return std::to_string(bytes);
}

struct LoadedMesh {
  std::vector<Vec3f> vertices;
  std::vector<Tri> faces;
  // The surface's own colours (SurfaceColour::Colour), when the file has them: one per vertex, or a
  // texture image with one corner triple per face.
  std::vector<Rgba8> colours;
  std::optional<render::Image> texture;
  std::vector<std::array<float, 6>> corners;
};

constexpr std::size_t chunk = 1 << 20;

// Reads the vertices of an open reader in chunks into `out` (sized exactly, with room for the one
// padding element the Embree scene appends, so moving it in never reallocates).
std::vector<Vec3f> read_all_vertices(stream::MeshReader& reader, Progress* progress) {
  const std::uint64_t n = reader.info().vertex_count;
  std::vector<Vec3f> vertices;
  vertices.reserve(n + 1);
  vertices.resize(n);
  std::size_t done = 0;
  while (done < n) {
    const std::size_t got = reader.read_vertices(
        std::span<Vec3f>(vertices).subspan(done, std::min<std::size_t>(chunk, n - done)));
    if (got == 0) throw FormatError(reader.info().path.string(), "fewer vertices than the header declares");
    for (std::size_t i = done; i < done + got; ++i)
      if (!in_embree_range(vertices[i]))
        throw FormatError(reader.info().path.string(),
                          "vertex " + std::to_string(i) + " has a coordinate beyond 1e18");
    done += got;
    if (progress) progress->advance(got);
  }
  return vertices;
}

//! The sRGB colour of vertex i of attribute rows (8-bit as is, float clamped to [0, 1]).
Rgba8 row_colour(const stream::VertexAttributes& a, const stream::AttributeLayout& l, std::size_t i) {
  const std::size_t c = std::size_t(l.colour_channels);
  if (l.colour == stream::ColourType::UInt8)
    return {a.colour_u8[i * c], a.colour_u8[i * c + 1], a.colour_u8[i * c + 2], 255};
  const auto byte = [](float x) { return std::uint8_t(std::lround(std::clamp(x, 0.f, 1.f) * 255.f)); };
  return {byte(a.colour_f32[i * c]), byte(a.colour_f32[i * c + 1]), byte(a.colour_f32[i * c + 2]), 255};
}

//! The texture image a mesh file names, or nothing (with a warning saying why) when it cannot be drawn.
std::optional<render::Image> read_texture(const fs::path& mesh, const std::string& name, Progress& progress) {
  const fs::path image = stream::texture_path(mesh, name);
  try {
    stream::check_texture_file(image);
    stream::Rgba8Image png = stream::read_png_rgba8(image);
    render::Image out;
    out.width = png.width;
    out.height = png.height;
    out.rgba = std::move(png.rgba);
    return out;
  } catch (const FormatError& e) {
    progress.warn(std::string(e.what()) + ": the texture is not drawn (PNG textures are)");
    return std::nullopt;
  }
}

LoadedMesh load_mesh(const fs::path& path, SurfaceColour colour, Progress& progress) {
  auto reader = stream::MeshReader::open(path);
  const stream::MeshInfo info = reader->info();
  const stream::AttributeLayout& layout = info.attributes;
  progress.set_label("reading " + path.filename().string());
  LoadedMesh m;
  if (colour == SurfaceColour::Colour && !layout.texture.empty())
    m.texture = read_texture(path, layout.texture, progress);
  const bool colours = colour == SurfaceColour::Colour && layout.colour != stream::ColourType::None;
  const bool per_vertex_uv = m.texture && layout.texcoords == stream::TexCoordKind::PerVertex;
  std::vector<stream::TexCoord> uv;
  if (colours || per_vertex_uv) {
    const std::uint64_t n = info.vertex_count;
    m.vertices.reserve(n + 1);
    m.vertices.resize(n);
    stream::VertexAttributes rows;
    for (std::size_t done = 0; done < n;) {
      const std::size_t got = reader->read_vertices_and_attributes(
          std::span<Vec3f>(m.vertices).subspan(done, std::min<std::size_t>(chunk, n - done)), rows);
      if (got == 0) throw FormatError(path.string(), "fewer vertices than the header declares");
      for (std::size_t i = 0; i < got; ++i) {
        if (!in_embree_range(m.vertices[done + i]))
          throw FormatError(path.string(),
                            "vertex " + std::to_string(done + i) + " has a coordinate beyond 1e18");
        if (colours) m.colours.push_back(row_colour(rows, layout, i));
      }
      uv.insert(uv.end(), rows.texcoords.begin(), rows.texcoords.end());
      done += got;
      progress.advance(got);
    }
  } else {
    m.vertices = read_all_vertices(*reader, &progress);
  }
  // A closed mesh has about two triangles per vertex; polygons and strips make the record count a
  // poor guess, so take the larger and let the vector grow if needed.
  m.faces.reserve(std::max<std::uint64_t>(info.face_records, 2 * info.vertex_count));
  const bool per_corner_uv = m.texture && layout.texcoords == stream::TexCoordKind::PerCorner;
  while (true) {
    const std::size_t got = per_corner_uv ? reader->read_triangles_and_texcoords(m.faces, m.corners, chunk)
                                          : reader->read_triangles(m.faces, chunk);
    if (got == 0) break;
    progress.advance(got);
  }
  if (per_vertex_uv)
    for (const Tri& t : m.faces)
      m.corners.push_back({uv[t[0]][0], uv[t[0]][1], uv[t[1]][0], uv[t[1]][1], uv[t[2]][0], uv[t[2]][1]});
  if (m.texture && m.corners.size() != m.faces.size()) m.texture.reset();
  return m;
}

// Memory a whole-mesh render holds, per vertex (positions, normals, referenced flag, the normal sums
// while they accumulate) and per triangle (indices and Embree's BVH at medium build quality);
// docs/design-notes.md compares the estimate with a measured peak.
constexpr std::uint64_t render_bytes_per_vertex = 12 + 12 + 1 + 24;
constexpr std::uint64_t render_bytes_per_triangle = 12 + 72;

// Renders the mesh file behind `reader` from chunks of `chunk_triangles` triangles: the vertices and
// their normals are held, the triangles are read twice (normals, then the chunks), each chunk's BVH
// is built, traced for every view and dropped. Sets `chunk_count` to the chunks it took.
std::vector<render::Image> render_file_in_chunks(
    stream::MeshReader& reader, std::uint64_t chunk_triangles,
    const std::function<void(const render::SceneVertices&, std::vector<render::RenderOptions>&)>& prepare,
    Progress& progress, std::uint64_t& chunk_count) {
  const std::string name = reader.info().path.filename().string();
  progress.set_label("reading " + name);
  auto mesh = std::make_shared<render::SceneVertices>(read_all_vertices(reader, &progress));
  std::vector<Tri> faces;
  while (true) {
    faces.clear();
    if (reader.read_triangles(faces, chunk) == 0) break;
    mesh->add_faces(faces);
    progress.advance(faces.size());
  }
  mesh->finish();
  std::vector<render::RenderOptions> options;
  prepare(*mesh, options);
  const std::uint64_t total = mesh->face_count();
  const std::uint64_t chunks = (total + chunk_triangles - 1) / chunk_triangles;
  std::uint64_t done = 0;
  const render::ChunkSource source = [&](const render::ChunkVisitor& visit) {
    reader.rewind_triangles();
    for (std::uint64_t k = 0; k < chunks; ++k) {
      progress.set_label("rendering " + name + " chunk " + std::to_string(k + 1) + "/" +
                         std::to_string(chunks));
      std::vector<Tri> part;
      part.reserve(std::min<std::uint64_t>(chunk_triangles, total - done));
      while (part.size() < chunk_triangles) {
        if (reader.read_triangles(part, std::min<std::uint64_t>(chunk, chunk_triangles - part.size())) == 0)
          break;
      }
      if (part.empty()) break;
      done += part.size();
      const render::RenderScene scene(mesh, std::move(part));
      visit(scene);
      progress.advance(scene.face_count());
    }
    if (done != total)
      throw FormatError(reader.info().path.string(), "the triangles changed between two reads of the file");
  };
  auto images = render::render_chunked(*mesh, source, options);
  chunk_count = chunks;
  return images;
}

// Per-vertex scalars from a file of raw little-endian float32 values, one per vertex.
std::vector<float> read_heat_values(const fs::path& path, std::uint64_t vertex_count) {
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec) throw FormatError(path.string(), "cannot open file");
  if (size != vertex_count * 4)
    throw FormatError(path.string(), "holds " + std::to_string(size) + " bytes; expected " +
                                         std::to_string(vertex_count) + " float32 values (" +
                                         std::to_string(vertex_count * 4) + " bytes), one per vertex");
  std::vector<float> values(vertex_count);
  std::ifstream in(path, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(values.data()), std::streamsize(size)))
    throw FormatError(path.string(), "read failed");
  // The file is little-endian IEEE float32, read as is.
  static_assert(sizeof(float) == 4 && std::endian::native == std::endian::little);
  return values;
}

// Per-vertex distance from a mesh to the closest point of another surface (e.g. a base model or a
// reconstitution against its scan): an Embree BVH over that surface, the mesh's vertices streamed.
std::vector<float> surface_distances(const fs::path& mesh, const fs::path& surface) {
  const Mesh target = stream::read_mesh(surface);
  if (target.faces.empty()) throw InvalidInput("`heat_distance`: " + surface.string() + " has no triangles");
  const TriangleScene scene(target.vertices, target.faces);
  auto reader = stream::MeshReader::open(mesh);
  const std::uint64_t n = reader->info().vertex_count;
  std::vector<float> distances(n);
  std::uint64_t done = 0;
  std::vector<Vec3f> buf(std::min<std::uint64_t>(chunk, std::max<std::uint64_t>(n, 1)));
  while (done < n) {
    const std::size_t k = reader->read_vertices(buf);
    if (k == 0) throw FormatError(mesh.string(), "fewer vertices than the header declares");
    tbb::parallel_for(std::size_t(0), k, [&](std::size_t i) {
      distances[done + i] = scene.closest_point(buf[i], INFINITY).distance;
    });
    done += k;
  }
  return distances;
}

// Per-vertex distance |v_i - w_i| between a mesh and another with the same vertex order (e.g. two
// faces of one template connectivity), both streamed in chunks.
std::vector<float> vertex_distances(const fs::path& mesh, const fs::path& other) {
  auto a = stream::MeshReader::open(mesh);
  auto b = stream::MeshReader::open(other);
  const std::uint64_t n = a->info().vertex_count;
  if (b->info().vertex_count != n)
    throw InvalidInput("`heat_diff`: " + mesh.string() + " has " + std::to_string(n) + " vertices but " +
                       other.string() + " has " + std::to_string(b->info().vertex_count) +
                       " (per-vertex differences need the same vertex order)");
  std::vector<float> distances(n);
  std::vector<Vec3f> va(std::min<std::uint64_t>(chunk, n)), vb(va.size());
  std::uint64_t done = 0;
  while (done < n) {
    const std::size_t want = std::min<std::uint64_t>(chunk, n - done);
    std::size_t got_a = 0, got_b = 0;
    while (got_a < want) {
      const std::size_t k = a->read_vertices(std::span<Vec3f>(va).subspan(got_a, want - got_a));
      if (k == 0) throw FormatError(mesh.string(), "fewer vertices than the header declares");
      got_a += k;
    }
    while (got_b < want) {
      const std::size_t k = b->read_vertices(std::span<Vec3f>(vb).subspan(got_b, want - got_b));
      if (k == 0) throw FormatError(other.string(), "fewer vertices than the header declares");
      got_b += k;
    }
    for (std::size_t i = 0; i < want; ++i) distances[done + i] = norm(va[i] - vb[i]);
    done += want;
  }
  return distances;
}

// ---- Bank input -------------------------------------------------------------------------------

// A bank by its name (.h5) or by the HDF5 signature at the start of the file (a bank with a user
// block, where the signature sits at 512, 1024, ..., is only recognised by its name).
//! Landmarks of a file drawn on a bank subject must be in its scan frame: compared, by name, with the
//! landmarks it was fitted with (and an iBUG-68 file's, by number, with the 68 points found in its
//! pictures), they must lie within a quarter of its eye-mouth distance (RMS).
//! Points in another frame, such as the normalized frame of `export --bases`, would pile up in a
//! corner of the picture as if they were right. A file with fewer than three of the stored names is not
//! checked.
void check_landmark_frame(const std::string& file, const store::Bank& bank, const std::string& id,
                          const std::vector<render::Landmark>& given) {
  const store::LandmarkRecord stored = bank.landmarks(id);
  std::map<std::string, Vec3f> by_name;
  for (std::size_t i = 0; i < stored.names.size(); ++i) by_name[stored.names[i]] = stored.positions[i];
  // An iBUG-68 file's points are named by their numbers: compared with the 68 points found in pictures.
  for (std::size_t i = 0; i < stored.image_points.size() && i < stored.image_hit.size(); ++i)
    if (stored.image_hit[i]) by_name.emplace(std::to_string(i), stored.image_points[i]);
  const SimilarityTransform to_normalized = to_transform(bank.info(id).to_scan).inverse();
  double scan = 0, normalized = 0;
  std::size_t pairs = 0;
  for (const render::Landmark& l : given) {
    const auto it = by_name.find(l.name);
    if (it == by_name.end()) continue;
    scan += squared_norm(Vec3d(l.position) - Vec3d(it->second));
    normalized += squared_norm(Vec3d(l.position) - to_normalized.apply(Vec3d(it->second)));
    ++pairs;
  }
  if (pairs < 3) return;
  const auto at = [&](const char* name) {
    const auto it = by_name.find(name);
    return it == by_name.end() ? std::optional<Vec3f>() : std::optional<Vec3f>(it->second);
  };
  const auto er = at("eye_outer_right"), el = at("eye_outer_left"), mr = at("mouth_corner_right"),
             ml = at("mouth_corner_left");
  Box3f box;
  for (const Vec3f& p : stored.positions) box.add(p);
  const double unit = er && el && mr && ml ? double(norm((*er + *el) * 0.5f - (*mr + *ml) * 0.5f))
                                           : 0.3 * double(box.diagonal());
  const double rms_scan = std::sqrt(scan / double(pairs)),
               rms_normalized = std::sqrt(normalized / double(pairs));
  if (rms_scan <= 0.25 * unit) return;
  throw InvalidInput(file + ": the landmarks are not in the scan frame of subject '" + id +
                     "', which the picture is drawn in: " +
                     (rms_normalized < 0.25 * rms_scan
                          ? std::string("they are in its normalized frame (export them in the scan frame)")
                          : "they lie " + std::to_string(rms_scan / unit) +
                                " eye-mouth distances (RMS) from the landmarks it was fitted with"));
}

bool is_bank_file(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".h5" || ext == ".hdf5") return true;
  static constexpr char signature[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  char head[8] = {};
  std::ifstream in(path, std::ios::binary);
  return in.read(head, sizeof head) && std::equal(head, head + 8, signature);
}

// Per-vertex heat values of a subject, from its skin: the offset d (or |d|) with NaN
// for unmapped vertices (the renderer draws NaN in the plain surface colour), or 1 = mapped /
// 0 = unmapped.
std::vector<float> subject_heat(const fs::path& bank, const std::string& id, SubjectPicture what,
                                bool absolute) {
  const std::vector<SkinTuple> skin = read_skin(bank, id);
  std::vector<float> values(skin.size());
  for (std::size_t i = 0; i < skin.size(); ++i) {
    const SkinTuple& t = skin[i];
    if (what == SubjectPicture::Mapping)
      values[i] = t.mapped() ? 1.f : 0.f;
    else
      values[i] = !t.mapped() ? NAN : absolute ? std::abs(t.d) : t.d;
  }
  return values;
}

// The subject's base model (vertices in the scan frame, faces after base_loop_levels Loop steps).
LoadedMesh subject_base(const fs::path& bank, const std::string& id) {
  Mesh m = pipeline::read_base(bank, id);
  m.vertices.reserve(m.vertices.size() + 1);  // room for the Embree padding element
  LoadedMesh out;
  out.vertices = std::move(m.vertices);
  out.faces = std::move(m.faces);
  return out;
}

// The scan as the bank holds it: every mapped vertex reconstituted from its skin tuple on the
// subject's own domain (the exact round trip of method.md step 6), every unmapped vertex at its stored
// original position, and all stored triangles (also those touching unmapped vertices, which
// `reconstitute` leaves out, so the picture shows the whole scan).
// Collects a reconstituted face in memory with its attributes: positions, faces, one sRGB colour per
// vertex (when it has colours) and corner texture coordinates (when it has them).
class CapturingWriter final : public stream::MeshWriter {
 public:
  CapturingWriter(LoadedMesh& out, std::uint64_t vertices, std::uint64_t triangles,
                  const stream::AttributeLayout& layout)
      : out_(out), layout_(layout) {
    out_.vertices.reserve(vertices + 1);  // room for the Embree padding element
    out_.faces.reserve(triangles);
  }
  void write_vertices(std::span<const Vec3f> v) override {
    out_.vertices.insert(out_.vertices.end(), v.begin(), v.end());
  }
  void write_attributed_vertices(std::span<const Vec3f> v, const stream::VertexAttributes& a) override {
    write_vertices(v);
    if (layout_.colour != stream::ColourType::None)
      for (std::size_t i = 0; i < v.size(); ++i) out_.colours.push_back(row_colour(a, layout_, i));
    uv_.insert(uv_.end(), a.texcoords.begin(), a.texcoords.end());
  }
  void write_triangles(std::span<const Tri> t) override {
    out_.faces.insert(out_.faces.end(), t.begin(), t.end());
  }
  void write_textured_triangles(std::span<const Tri> t, std::span<const stream::CornerTexCoords> c) override {
    write_triangles(t);
    out_.corners.insert(out_.corners.end(), c.begin(), c.end());
  }
  void finish() override {
    if (layout_.texcoords == stream::TexCoordKind::PerVertex && uv_.size() == out_.vertices.size())
      for (const Tri& t : out_.faces)
        out_.corners.push_back(
            {uv_[t[0]][0], uv_[t[0]][1], uv_[t[1]][0], uv_[t[1]][1], uv_[t[2]][0], uv_[t[2]][1]});
  }

 private:
  LoadedMesh& out_;
  stream::AttributeLayout layout_;
  std::vector<stream::TexCoord> uv_;
};

// The scan as the bank holds it: every mapped vertex reconstituted from its skin tuple on the
// subject's own domain (the exact round trip of method.md step 6), every unmapped vertex at its stored
// original position, and all stored triangles (also those touching unmapped vertices, which
// `reconstitute` leaves out, so the picture shows the whole scan). With SurfaceColour::Colour also
// its stored colours, or its texture image where its scan had it (when it is still the same bytes).
LoadedMesh subject_scan(const fs::path& bank, const std::string& id, SurfaceColour colour,
                        Progress& progress) {
  progress.set_label("reconstituting " + id);
  ReconstituteOptions o;
  o.bank = bank;
  o.skin = id;
  o.unmapped = Unmapped::AsStored;
  o.attributes = colour == SurfaceColour::Colour;
  LoadedMesh m;
  reconstitute(
      o,
      [&](std::uint64_t vertices, std::uint64_t triangles, const stream::AttributeLayout& layout) {
        return std::make_unique<CapturingWriter>(m, vertices, triangles, layout);
      },
      progress);
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    if (!in_embree_range(m.vertices[i]))
      throw StoreError(bank.string() + ": subject '" + id + "': vertex " + std::to_string(i) +
                       " reconstitutes beyond 1e18 (damaged skin; run verify)");
  if (!m.corners.empty()) {
    const store::SubjectInfo info = store::Bank::open(bank, store::OpenMode::ReadOnly).info(id);
    try {
      if (!info.texture_source.empty() && stream::hash_file(info.texture_source) == info.texture_hash)
        m.texture = read_texture(info.texture_source, info.texture_source, progress);
    } catch (const FormatError& e) {
      progress.warn(std::string(e.what()) + ": the texture is not drawn");
    }
    if (!m.texture || m.corners.size() != m.faces.size()) m.corners.clear(), m.texture.reset();
  }
  return m;
}

// The edges of a subject's base model (scan frame), each once.
std::vector<std::pair<Vec3f, Vec3f>> base_edges(const fs::path& bank, const std::string& id) {
  const Mesh base = pipeline::read_base(bank, id);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (const Tri& t : base.faces)
    for (int k = 0; k < 3; ++k) edges.push_back(std::minmax(t[std::size_t(k)], t[std::size_t((k + 1) % 3)]));
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::vector<std::pair<Vec3f, Vec3f>> out;
  for (const auto& [a, b] : edges) out.push_back({base.vertices[a], base.vertices[b]});
  return out;
}

// The two mapping colours: the ends of the viridis map, as the heat map draws 0 and 1.
Rgba8 mapping_colour(bool mapped) { return render::to_srgb8(render::viridis(mapped ? 1.f : 0.f)); }

// A two-entry legend in the lower left corner: a swatch per class with its vertex count.
void draw_mapping_legend(render::Image& image, const store::SubjectInfo& info, Rgba8 background,
                         const render::Typeface* typeface) {
  const render::TextSetting t = render::text_setting_for(typeface, std::min(image.width, image.height));
  const int scale = std::max(1, t.height() / 8);
  const float luminance = 0.2126f * background.r + 0.7152f * background.g + 0.0722f * background.b;
  render::TextStyle style{{20, 20, 20, 255}, {255, 255, 255, 255}, scale};
  if (background.a > 127 && luminance < 110.f) style = {{235, 235, 235, 255}, {20, 20, 20, 255}, scale};
  const std::uint64_t total = std::max<std::uint64_t>(info.vertex_count, 1);
  const std::uint64_t unmapped = info.vertex_count - info.mapped_count;
  char mapped_text[96], unmapped_text[96];
  std::snprintf(mapped_text, sizeof mapped_text, "mapped %llu (%.1f%%)",
                static_cast<unsigned long long>(info.mapped_count),
                100.0 * double(info.mapped_count) / double(total));
  std::snprintf(unmapped_text, sizeof unmapped_text, "unmapped %llu (%.1f%%)",
                static_cast<unsigned long long>(unmapped), 100.0 * double(unmapped) / double(total));
  const int th = t.height(), swatch = th + 2 * scale, gap = 4 * scale;
  const int x = gap;
  int y = int(image.height) - gap - 2 * swatch - gap;
  for (const auto& [mapped, text] : {std::pair{true, mapped_text}, std::pair{false, unmapped_text}}) {
    image.fill_rect(x - 1, y - 1, swatch + 2, swatch + 2, style.colour);  // thin frame
    image.fill_rect(x, y, swatch, swatch, mapping_colour(mapped));
    t.draw(image, x + swatch + gap, y + (swatch - th) / 2, text, style);
    y += swatch + gap;
  }
}

}  // namespace

// A subject's face frame in its scan: the template's front (+z) and up (+y) turned by its fitted
// rotation.
std::pair<Vec3f, Vec3f> subject_face(const store::SubjectInfo& info) {
  const auto& r = info.to_scan.rotation;  // row-major
  const auto turn = [&](double x, double y, double z) {
    return Vec3f(Vec3d{r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z,
                       r[6] * x + r[7] * y + r[8] * z});
  };
  return {turn(0, 0, 1), turn(0, 1, 0)};
}

// A mesh's face frame, from the face dlib finds in pictures of it (the orientation search of the image
// landmarks, one close-up).
std::pair<Vec3f, Vec3f> detected_face(const render::RenderScene& scene, const fs::path& path,
                                      Progress& progress) {
  progress.set_label("finding the face of " + path.filename().string());
  const landmarks::FaceDetector detector(landmarks::default_shape_model());
  landmarks::ImageLandmarkOptions options;
  options.refinements = 1;
  options.surface_frame = false;
  options.final_readings = 1;
  const landmarks::ImageLandmarks found =
      landmarks::find_image_landmarks(scene.vertices(), scene.faces(), detector, nullptr, options);
  if (!found.found)
    throw InvalidInput("`view` face: no face found on " + path.string() +
                       "; give the view as a direction x,y,z");
  return {normalized(found.front), normalized(found.up - found.front * dot(found.up, found.front))};
}

SurfaceColour parse_surface_colour(const std::string& text) {
  if (text == "colour" || text == "color") return SurfaceColour::Colour;
  if (text == "shaded") return SurfaceColour::Shaded;
  throw InvalidInput("`colour`: '" + text + "' is not colour or shaded");
}

SubjectPicture parse_subject_picture(const std::string& text) {
  if (text == "base") return SubjectPicture::Base;
  if (text == "scan") return SubjectPicture::Scan;
  if (text == "skin-offset") return SubjectPicture::SkinOffset;
  if (text == "mapping") return SubjectPicture::Mapping;
  throw InvalidInput("`what`: '" + text + "' is not base, scan, skin-offset or mapping");
}

void validate(const RenderPictureOptions& o) {
  render_options().validate(o);
  stream::check_png_path(o.output);
  stream::InputFiles inputs;
  for (const fs::path& mesh : o.inputs) add_read_files(inputs, mesh, "input");
  for (const fs::path* file : {&o.landmarks, &o.heat_file})
    if (!file->empty()) inputs.add(*file, "input");
  inputs.check_output(o.output, "`output`");
  if (o.inputs.empty()) throw InvalidInput("render: no input given");
  if (o.views.empty()) throw InvalidInput("`view`: no view given");
  if (o.heat != HeatSource::None && o.heat_file.empty())
    throw InvalidInput("render: the heat map needs its file");
  if (o.picture.heat.min && o.picture.heat.max && *o.picture.heat.min > *o.picture.heat.max)
    throw InvalidInput("`range`: min > max");
}

namespace {

//! One render's state, shared by its stages: the picture options common to every cell, what is drawn
//! (mesh files or a bank's subjects), their heat values, and the pictures made.
class PictureRun {
 public:
  PictureRun(const RenderPictureOptions& o, Progress& progress)
      : o_(o), progress_(progress), base_(o.picture), landmarks_file_(o.landmarks.string()) {
    base_.view = {};
    base_.heat.values = {};
    base_.landmarks.clear();
    base_.focus.reset();
  }

  //! Labels in a real font when one is installed; else the built-in bitmap font, with a warning.
  void load_typeface();
  //! Landmarks as positions (CSV name,x,y,z or .pp), or as vertex indices (CSV name,vertex: the
  //! template's feature points), which are looked up in each mesh.
  void read_landmarks();
  //! What is drawn: the mesh files, or subjects of one bank.
  void choose_sources();
  //! The sheet's grid and the labels given, checked against the number of pictures.
  void lay_out_sheet();
  //! Heat values first (they need only vertices), so several meshes can share one colour range.
  void compute_heat();
  void draw_all();
  RenderPictureResult write(std::chrono::steady_clock::time_point started);

 private:
  void subject_heat_values();
  void file_heat_values();
  //! One RenderOptions per view, with mesh m's heat values, landmarks and close-up, in the face's frame
  //! (where it looks, its up) when a view asks for it.
  std::vector<render::RenderOptions> per_view(std::size_t m, std::span<const Vec3f> vertices,
                                              const Box3f& bounds,
                                              const std::optional<std::pair<Vec3f, Vec3f>>& face) const;
  //! Triangles per chunk for a mesh file whose whole-mesh render would exceed the budget (0: whole).
  std::uint64_t chunk_triangles(const stream::MeshInfo& info, const fs::path& path) const;
  std::vector<render::Image> draw(std::size_t m);
  void add_pictures(std::size_t m, std::vector<render::Image> pictures);

  const RenderPictureOptions& o_;
  Progress& progress_;
  render::RenderOptions base_;
  std::optional<render::Typeface> typeface_;
  const std::string landmarks_file_;
  std::vector<stream::NamedVertex> vertex_landmarks_;
  std::vector<std::string> sources_;
  std::optional<store::Bank> bank_;
  std::string bank_path_;
  std::vector<std::string> labels_;
  render::SheetOptions sheet_;
  std::vector<std::vector<float>> heat_;
  RenderPictureResult result_;
  std::vector<render::Image> images_;
};

void PictureRun::load_typeface() {
  if (const fs::path font = stream::default_font_path(); !font.empty()) {
    try {
      typeface_.emplace(stream::read_font_file(font));
    } catch (const Error& e) {
      progress_.warn(std::string(e.what()) + ": labels in the built-in bitmap font");
    }
  }
  base_.typeface = typeface_ ? &*typeface_ : nullptr;
}

void PictureRun::read_landmarks() {
  if (o_.landmarks.empty()) return;
  if (const std::optional<stream::Ibug68> ibug = stream::read_ibug68(o_.landmarks)) {
    // The 68 points, drawn by their numbers.
    for (std::size_t i = 0; i < ibug->vertices.size(); ++i) {
      if (ibug->by_vertex)
        vertex_landmarks_.push_back({std::to_string(i), ibug->vertices[i]});
      else
        base_.landmarks.push_back({std::to_string(i), ibug->positions[i]});
    }
    return;
  }
  try {
    for (const auto& p : stream::read_landmarks(o_.landmarks))
      base_.landmarks.push_back({p.name, p.position});
  } catch (const FormatError& as_points) {
    // Not name,x,y,z: maybe name,vertex. If that fails too, the first error is the one to report.
    try {
      vertex_landmarks_ = stream::read_template_landmarks(o_.landmarks);
    } catch (const FormatError&) {
      throw as_points;
    }
  }
}

void PictureRun::choose_sources() {
  for (const fs::path& p : o_.inputs) sources_.push_back(p.string());
  const bool bank_input =
      std::any_of(o_.inputs.begin(), o_.inputs.end(), [](const fs::path& p) { return is_bank_file(p); });
  bank_path_ = o_.inputs.front().string();
  if (!bank_input) {
    if (!o_.subjects.empty() || o_.what != SubjectPicture::Scan || o_.absolute || o_.stored_landmarks)
      throw InvalidInput("`subject`, `what`, `abs` and `stored_landmarks` need a bank input (.h5)");
    return;
  }
  if (o_.inputs.size() != 1)
    throw InvalidInput("render: give one bank, or mesh files, not both or several banks");
  if (o_.heat != HeatSource::None)
    throw InvalidInput(
        "`heat`, `heat_diff` and `heat_distance` apply to mesh files; for a bank use `what` skin-offset");
  if (o_.what == SubjectPicture::Mapping && (o_.picture.heat.min || o_.picture.heat.max))
    throw InvalidInput("`range` does not apply to `what` mapping (two classes)");
  bank_ = store::Bank::open(bank_path_, store::OpenMode::ReadOnly);
  sources_ = o_.subjects;
  std::erase(sources_, std::string());
  if (sources_.empty()) {
    std::string held;
    for (const auto& id : bank_->list()) held += (held.empty() ? "" : ", ") + id;
    throw InvalidInput("render: a bank needs `subject` ID (" + bank_path_ +
                       " holds: " + (held.empty() ? "no subjects" : held) + ")");
  }
  for (const auto& id : sources_)
    if (!bank_->contains(id)) throw InvalidInput("`subject`: no subject '" + id + "' in " + bank_path_);
}

void PictureRun::lay_out_sheet() {
  const std::size_t cells = sources_.size() * o_.views.size();
  if (!o_.labels.empty()) {
    labels_ = o_.labels;
    if (labels_.size() != cells)
      throw InvalidInput("`labels`: " + std::to_string(labels_.size()) + " labels for " +
                         std::to_string(cells) + " pictures (" + std::to_string(sources_.size()) +
                         " meshes x " + std::to_string(o_.views.size()) + " views)");
  }
  sheet_.background = base_.background;
  if (o_.grid_columns != 0 || o_.grid_rows != 0) {
    sheet_.columns = o_.grid_columns;
    sheet_.rows = o_.grid_rows;
    if (std::uint64_t(sheet_.columns) * sheet_.rows < cells)
      throw InvalidInput("`grid` " + std::to_string(sheet_.columns) + "x" + std::to_string(sheet_.rows) +
                         " has fewer cells than the " + std::to_string(cells) + " pictures");
  } else if (o_.views.size() > 1) {
    sheet_.columns = std::uint32_t(o_.views.size());  // one row per mesh, one column per view
  } else if (cells <= 4) {
    sheet_.columns = std::uint32_t(cells);  // a few meshes side by side
  }
}

void PictureRun::compute_heat() {
  heat_.resize(sources_.size());
  if (bank_ && o_.what != SubjectPicture::Base && o_.what != SubjectPicture::Scan)
    subject_heat_values();
  else if (o_.heat != HeatSource::None)
    file_heat_values();
}

void PictureRun::subject_heat_values() {
  for (std::size_t m = 0; m < sources_.size(); ++m)
    heat_[m] = subject_heat(bank_path_, sources_[m], o_.what, o_.absolute);
  if (o_.what == SubjectPicture::Mapping) {
    base_.heat.min = 0.f;
    base_.heat.max = 1.f;
    base_.heat.colour_bar = false;  // a two-colour legend instead (draw_mapping_legend)
  } else if (!base_.heat.min || !base_.heat.max) {
    // Signed offsets: symmetric about 0, so the middle of the colour map is the base surface. The
    // extent is the 99th percentile of |d|, not the maximum: a few large offsets at folds and
    // borders would otherwise squeeze the detail into one colour (larger values are clamped).
    std::vector<float> magnitudes;
    for (const auto& values : heat_)
      for (float v : values)
        if (std::isfinite(v)) magnitudes.push_back(std::abs(v));
    float extent = 0;
    if (!magnitudes.empty()) {
      const auto at = magnitudes.begin() + std::ptrdiff_t(0.99 * double(magnitudes.size() - 1));
      std::nth_element(magnitudes.begin(), at, magnitudes.end());
      extent = *at;
    }
    if (!base_.heat.min) base_.heat.min = o_.absolute ? 0.f : -extent;
    if (!base_.heat.max) base_.heat.max = extent;
  }
  // The bank records no unit names: offsets are in the subject's scan units.
  if (base_.heat.label.empty() && o_.what == SubjectPicture::SkinOffset)
    base_.heat.label = o_.absolute ? "|d|, scan units" : "d, scan units";
}

void PictureRun::file_heat_values() {
  for (std::size_t m = 0; m < sources_.size(); ++m) {
    if (o_.heat == HeatSource::SurfaceDistance) {
      heat_[m] = surface_distances(o_.inputs[m], o_.heat_file);
    } else if (o_.heat == HeatSource::VertexDistance) {
      heat_[m] = vertex_distances(o_.inputs[m], o_.heat_file);
    } else {
      const auto reader = stream::MeshReader::open(o_.inputs[m]);
      heat_[m] = read_heat_values(o_.heat_file, reader->info().vertex_count);
    }
  }
  if (!base_.heat.min || !base_.heat.max) {
    float lo = INFINITY, hi = -INFINITY;
    for (const auto& values : heat_)
      for (float v : values)
        if (std::isfinite(v)) {
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
    if (!base_.heat.min && std::isfinite(lo)) base_.heat.min = lo;
    if (!base_.heat.max && std::isfinite(hi)) base_.heat.max = hi;
  }
  if (base_.heat.label.empty() && o_.heat == HeatSource::VertexDistance) base_.heat.label = "distance";
  if (base_.heat.label.empty() && o_.heat == HeatSource::SurfaceDistance)
    base_.heat.label = "distance to surface";
}

std::vector<render::RenderOptions> PictureRun::per_view(
    std::size_t m, std::span<const Vec3f> vertices, const Box3f& bounds,
    const std::optional<std::pair<Vec3f, Vec3f>>& face) const {
  const std::string& path = sources_[m];
  render::RenderOptions picture = base_;
  picture.heat.values = heat_[m];
  if (bank_ && !picture.landmarks.empty())
    check_landmark_frame(landmarks_file_, *bank_, sources_[m], picture.landmarks);
  if (bank_ && o_.stored_landmarks)
    for (const stream::NamedPoint& p : subject_landmarks(*bank_, sources_[m], LandmarkFrame::Scan))
      picture.landmarks.push_back({p.name, p.position});
  if (bank_ && o_.base_overlay) picture.overlay.segments = base_edges(bank_path_, sources_[m]);
  for (const render::Landmark& l : picture.landmarks)
    stream::check_landmark_near(landmarks_file_, l.name, l.position, bounds);
  for (const auto& l : vertex_landmarks_) {
    if (l.vertex >= vertices.size())
      throw InvalidInput("`landmarks`: " + l.name + " is vertex " + std::to_string(l.vertex) + " but " +
                         path + " has " + std::to_string(vertices.size()) + " vertices");
    picture.landmarks.push_back({l.name, vertices[l.vertex]});
  }
  if (o_.zoom && !o_.zoom->landmark.empty()) {
    const auto it = std::find_if(picture.landmarks.begin(), picture.landmarks.end(),
                                 [&](const render::Landmark& l) { return l.name == o_.zoom->landmark; });
    if (it == picture.landmarks.end())
      throw InvalidInput("`zoom`: no landmark named '" + o_.zoom->landmark + "' in `landmarks`");
    picture.focus = render::Focus{it->position, o_.zoom->radius.value_or(0.1f * bounds.diagonal())};
  } else if (o_.zoom) {
    picture.focus = render::Focus{o_.zoom->center, o_.zoom->radius.value_or(0.1f * bounds.diagonal())};
  }
  std::vector<render::RenderOptions> views;
  for (const auto& view : o_.views) {
    picture.view = view;
    if (view.name == "face") {
      if (!face)
        throw InvalidInput(
            "`view` face: " + path +
            (bank_ ? ": no fitted frame" : " is rendered from chunks; face it with a direction"));
      picture.view = {"face", -face->first, face->second};
    }
    views.push_back(picture);
  }
  return views;
}

std::uint64_t PictureRun::chunk_triangles(const stream::MeshInfo& info, const fs::path& path) const {
  if (o_.chunk_triangles != 0) return o_.chunk_triangles;
  const std::uint64_t triangles = std::max<std::uint64_t>(info.face_records, 1);
  const std::uint64_t vertex_bytes = info.vertex_count * render_bytes_per_vertex;
  if (vertex_bytes + triangles * render_bytes_per_triangle <= o_.max_memory) return 0;
  std::uint64_t picture_bytes = 0;
  for (std::size_t v = 0; v < o_.views.size(); ++v) picture_bytes += render::chunked_render_bytes(base_);
  constexpr std::uint64_t smallest_chunk = 4096;
  const std::uint64_t need = vertex_bytes + picture_bytes + smallest_chunk * render_bytes_per_triangle;
  if (need > o_.max_memory)
    throw InvalidInput("`max_memory` " + byte_size_text(o_.max_memory) + " is too small for " +
                       path.string() + ": its " + std::to_string(info.vertex_count) +
                       " vertices, the picture buffers and a chunk of " + std::to_string(smallest_chunk) +
                       " triangles need " + std::to_string((need >> 20) + 1) + " MiB");
  return (o_.max_memory - vertex_bytes - picture_bytes) / render_bytes_per_triangle;
}

std::vector<render::Image> PictureRun::draw(std::size_t m) {
  const fs::path path = sources_[m];
  const bool face_view =
      std::any_of(o_.views.begin(), o_.views.end(), [](const render::View& v) { return v.name == "face"; });
  // A mesh file whose whole-mesh render would exceed the budget is rendered from chunks that fit.
  std::unique_ptr<stream::MeshReader> reader;
  std::uint64_t chunks_of = o_.chunk_triangles;
  if (!bank_) {
    reader = stream::MeshReader::open(path);
    chunks_of = chunk_triangles(reader->info(), path);
  }
  std::vector<render::Image> pictures;
  if (reader && chunks_of > 0) {
    std::uint64_t chunks = 0;
    pictures = render_file_in_chunks(
        *reader, chunks_of,
        [&](const render::SceneVertices& mesh, std::vector<render::RenderOptions>& options) {
          options = per_view(m, mesh.positions(), mesh.bounds(), std::nullopt);
        },
        progress_, chunks);
    result_.chunked.push_back({path.filename().string(), chunks, chunks_of});
    return pictures;
  }
  LoadedMesh loaded;
  if (bank_) {
    loaded = o_.what == SubjectPicture::Base ? subject_base(bank_path_, sources_[m])
                                             : subject_scan(bank_path_, sources_[m], o_.colour, progress_);
  } else {
    reader.reset();
    loaded = load_mesh(path, o_.colour, progress_);
  }
  const render::RenderScene scene(std::move(loaded.vertices), std::move(loaded.faces));
  std::optional<std::pair<Vec3f, Vec3f>> face;
  if (face_view)
    face = bank_ ? subject_face(bank_->info(sources_[m])) : detected_face(scene, path, progress_);
  for (render::RenderOptions& picture : per_view(m, scene.vertices(), scene.bounds(), face)) {
    picture.vertex_colours = loaded.colours;
    if (loaded.texture) picture.texture = {&*loaded.texture, loaded.corners};
    progress_.set_label("rendering " + path.filename().string() + " (" + picture.view.name + ")");
    pictures.push_back(render::render(scene, picture));
  }
  return pictures;
}

void PictureRun::add_pictures(std::size_t m, std::vector<render::Image> pictures) {
  const std::vector<render::View>& views = o_.views;
  for (std::size_t v = 0; v < views.size(); ++v) {
    images_.push_back(std::move(pictures[v]));
    if (bank_ && o_.what == SubjectPicture::Mapping)
      draw_mapping_legend(images_.back(), bank_->info(sources_[m]), base_.background, base_.typeface);
    if (o_.labels.empty()) {
      const std::string name = bank_ ? sources_[m] : fs::path(sources_[m]).stem().string();
      std::string label = sources_.size() > 1 ? name : "";
      if (views.size() > 1) label += (label.empty() ? "" : " ") + views[v].name;
      labels_.push_back(label);
    }
  }
}

void PictureRun::draw_all() {
  progress_.set_label("reading");
  for (std::size_t m = 0; m < sources_.size(); ++m) add_pictures(m, draw(m));
}

RenderPictureResult PictureRun::write(std::chrono::steady_clock::time_point started) {
  render::Image out;
  if (images_.size() == 1 && o_.labels.empty()) {
    out = std::move(images_.front());
  } else {
    sheet_.labels = labels_;
    sheet_.typeface = base_.typeface;
    out = render::compose_sheet(images_, sheet_);
  }
  stream::write_png(o_.output, out.width, out.height, out.rgba);
  result_.width = out.width;
  result_.height = out.height;
  result_.pictures = images_.size();
  result_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return std::move(result_);
}

}  // namespace

RenderPictureResult render_picture(const RenderPictureOptions& o, Progress& progress) {
  validate(o);
  const auto started = std::chrono::steady_clock::now();
  PictureRun run(o, progress);
  run.load_typeface();
  run.read_landmarks();
  run.choose_sources();
  run.lay_out_sheet();
  run.compute_heat();
  run.draw_all();
  return run.write(started);
}

}  // namespace skinbank::pipeline
