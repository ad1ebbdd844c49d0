// skinbank render: pictures of meshes. Reads each mesh in chunks straight into the vectors
// the Embree scene then owns, renders one picture per (mesh, view), and writes them as one PNG (a
// labelled sheet when there is more than one picture).
//
// A bank input (.h5 or an HDF5 signature) draws subjects instead of files (--subject, --what): the
// base model, the scan reconstituted from its skin (the bank stores the skin, not the scan
// positions), the skin's signed offsets d as a heat map, or which scan vertices are mapped.
#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "compute/embree_scene.h"
#include "compute/core/errors.h"
#include "compute/render/bitmap_font.h"
#include "compute/render/colormap.h"
#include "compute/print/print_units.h"
#include "compute/render/renderer.h"
#include "pipeline/bank_contents.h"
#include "pipeline/reconstitute.h"
#include "store/bank.h"
#include "compute/embree_limits.h"
#include "stream/landmarks.h"
#include "stream/output_guard.h"
#include "stream/scan_extent.h"
#include "stream/mesh_reader.h"
#include "stream/png_writer.h"

namespace skinbank::cli {
namespace {

namespace fs = std::filesystem;
using render::Rgba8;

struct RenderArgs {
  std::vector<std::string> meshes;
  std::string output;
  std::string views = "front";
  std::string size = "800x800";
  std::uint32_t samples = 2;
  bool perspective = false;
  float fov = 30.f;
  std::string background = "transparent";
  bool flat = false, unlit = false;
  std::string grid;
  std::string labels;
  std::string landmarks;
  std::string zoom;
  std::string heat, heat_diff, heat_distance, range, heat_label;
  std::string subjects;       // bank input only: comma-separated subject ids
  std::string what = "scan";  // bank input only: base, scan, skin-offset, mapping
  bool absolute = false;      // skin-offset: |d| instead of signed d
  std::string max_memory = "4GiB";     // mesh files: above this estimate, render from chunks
  std::uint64_t chunk_triangles = 0;   // mesh files: render from chunks of this many triangles (0 = auto)
  int threads = 0;
  bool json = false;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!s.empty() && s.back() == sep) parts.emplace_back();
  return parts;
}

// Parses a comma-separated list of exactly `count_min`..`count_max` finite floats.
std::vector<float> parse_floats(const std::string& s, std::size_t count_min, std::size_t count_max,
                                const std::string& option) {
  std::vector<float> values;
  for (const std::string& part : split(s, ',')) {
    char* end = nullptr;
    const float v = std::strtof(part.c_str(), &end);
    if (part.empty() || end != part.c_str() + part.size() || !std::isfinite(v))
      throw InvalidInput(option + ": '" + part + "' is not a number");
    values.push_back(v);
  }
  if (values.size() < count_min || values.size() > count_max)
    throw InvalidInput(option + ": expected " +
                       (count_min == count_max
                            ? std::to_string(count_min)
                            : std::to_string(count_min) + " or " + std::to_string(count_max)) +
                       " comma-separated numbers, got '" + s + "'");
  return values;
}

// "W x H" (or one number for a square).
std::pair<std::uint32_t, std::uint32_t> parse_size(const std::string& s, const std::string& option) {
  const auto x = s.find('x');
  auto number = [&](const std::string& part) {
    char* end = nullptr;
    const long v = std::strtol(part.c_str(), &end, 10);
    if (part.empty() || end != part.c_str() + part.size() || v <= 0 || v > 32768)
      throw InvalidInput(option + ": '" + s + "' is not WxH with sides 1..32768");
    return std::uint32_t(v);
  };
  if (x == std::string::npos) return {number(s), number(s)};
  return {number(s.substr(0, x)), number(s.substr(x + 1))};
}

Rgba8 parse_colour(const std::string& s) {
  if (s == "transparent" || s == "none") return {0, 0, 0, 0};
  if (s == "white") return {255, 255, 255, 255};
  if (s == "black") return {0, 0, 0, 255};
  if (s == "grey" || s == "gray") return {128, 128, 128, 255};
  auto hex = [&](std::size_t at) { return std::uint8_t(std::stoul(s.substr(at, 2), nullptr, 16)); };
  const bool digits = s.size() > 1 && std::all_of(s.begin() + 1, s.end(), [](char c) {
                        return std::isxdigit(static_cast<unsigned char>(c));
                      });
  if (s[0] == '#' && digits && s.size() == 7) return {hex(1), hex(3), hex(5), 255};
  if (s[0] == '#' && digits && s.size() == 9) return {hex(1), hex(3), hex(5), hex(7)};
  throw InvalidInput("--background: '" + s +
                     "' is not transparent, white, black, grey, #rrggbb or #rrggbbaa");
}

// Views: names separated by commas, or one explicit direction "x,y,z" (the direction looked along).
std::vector<render::View> parse_views(const std::string& s) {
  const auto parts = split(s, ',');
  bool numeric = parts.size() == 3;
  for (const auto& p : parts) {
    char* end = nullptr;
    std::strtof(p.c_str(), &end);
    numeric = numeric && !p.empty() && end == p.c_str() + p.size();
  }
  if (numeric) {
    const auto d = parse_floats(s, 3, 3, "--view");
    return {render::view_along({d[0], d[1], d[2]})};
  }
  std::vector<render::View> views;
  for (const auto& p : parts) views.push_back(render::named_view(p));
  if (views.empty()) throw InvalidInput("--view: no view given");
  return views;
}

struct LoadedMesh {
  std::vector<Vec3f> vertices;
  std::vector<Tri> faces;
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
        throw FormatError(reader.info().path.string(), "vertex " + std::to_string(i) + " has a coordinate beyond 1e18");
    done += got;
    if (progress) progress->advance(got);
  }
  return vertices;
}

LoadedMesh load_mesh(const fs::path& path, Progress& progress) {
  auto reader = stream::MeshReader::open(path);
  const stream::MeshInfo info = reader->info();
  progress.set_label("reading " + path.filename().string());
  LoadedMesh m;
  m.vertices = read_all_vertices(*reader, &progress);
  // A closed mesh has about two triangles per vertex; polygons and strips make the record count a
  // poor guess, so take the larger and let the vector grow if needed.
  m.faces.reserve(std::max<std::uint64_t>(info.face_records, 2 * info.vertex_count));
  while (true) {
    const std::size_t got = reader->read_triangles(m.faces, chunk);
    if (got == 0) break;
    progress.advance(got);
  }
  return m;
}

// Memory a whole-mesh render holds, per vertex (positions, normals, referenced flag, the normal sums
// while they accumulate) and per triangle (indices and Embree's BVH at medium build quality). Checked
// on igea subdivided 3 times (8.6M vertices, 17.2M triangles): estimate 1.87 GB, peak 1.98 GiB.
constexpr std::uint64_t render_bytes_per_vertex = 12 + 12 + 1 + 24;
constexpr std::uint64_t render_bytes_per_triangle = 12 + 72;

// Renders the mesh file behind `reader` from chunks of `chunk_triangles` triangles: the vertices and
// their normals are held, the triangles are read twice (normals, then the chunks), each chunk's BVH
// is built, traced for every view and dropped. Says how many chunks it took unless `quiet`.
std::vector<render::Image> render_file_in_chunks(stream::MeshReader& reader, std::uint64_t chunk_triangles,
                                                 const std::function<void(const render::SceneVertices&,
                                                                          std::vector<render::RenderOptions>&)>& prepare,
                                                 Progress& progress, bool quiet) {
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
      progress.set_label("rendering " + name + " chunk " + std::to_string(k + 1) + "/" + std::to_string(chunks));
      std::vector<Tri> part;
      part.reserve(std::min<std::uint64_t>(chunk_triangles, total - done));
      while (part.size() < chunk_triangles) {
        if (reader.read_triangles(part, std::min<std::uint64_t>(chunk, chunk_triangles - part.size())) == 0) break;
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
  if (!quiet)
    say("rendered " + name + " from " + std::to_string(chunks) + " chunk" + (chunks == 1 ? "" : "s") + " of up to " +
      std::to_string(chunk_triangles) + " triangles");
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
  if (target.faces.empty()) throw InvalidInput("--heat-distance: " + surface.string() + " has no triangles");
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
    throw InvalidInput("--heat-diff: " + mesh.string() + " has " + std::to_string(n) + " vertices but " +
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

enum class BankWhat { Base, Scan, SkinOffset, Mapping };

BankWhat parse_what(const std::string& s) {
  if (s == "base") return BankWhat::Base;
  if (s == "scan") return BankWhat::Scan;
  if (s == "skin-offset") return BankWhat::SkinOffset;
  if (s == "mapping") return BankWhat::Mapping;
  throw InvalidInput("--what: '" + s + "' is not base, scan, skin-offset or mapping");
}

// A bank by its name (.h5) or by the HDF5 signature at the start of the file (a bank with a user
// block, where the signature sits at 512, 1024, ..., is only recognised by its name).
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
std::vector<float> subject_heat(const fs::path& bank, const std::string& id, BankWhat what, bool absolute) {
  const std::vector<SkinTuple> skin = pipeline::read_skin(bank, id);
  std::vector<float> values(skin.size());
  for (std::size_t i = 0; i < skin.size(); ++i) {
    const SkinTuple& t = skin[i];
    if (what == BankWhat::Mapping)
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
  return {std::move(m.vertices), std::move(m.faces)};
}

// The scan as the bank holds it: every mapped vertex reconstituted from its skin tuple on the
// subject's own domain (the exact round trip of method.md step 6), every unmapped vertex at its stored
// original position, and all stored triangles (also those touching unmapped vertices, which
// `reconstitute` leaves out, so the picture shows the whole scan).
LoadedMesh subject_scan(const fs::path& bank, const std::string& id, Progress& progress) {
  progress.set_label("reconstituting " + id);
  pipeline::ReconstituteOptions o;
  o.bank = bank;
  o.skin = id;
  o.unmapped = pipeline::Unmapped::AsStored;
  Mesh m;
  pipeline::reconstitute_to_mesh(o, m, progress);
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    if (!in_embree_range(m.vertices[i]))
      throw StoreError(bank.string() + ": subject '" + id + "': vertex " + std::to_string(i) +
                       " reconstitutes beyond 1e18 (damaged skin; run verify)");
  return {std::move(m.vertices), std::move(m.faces)};
}

// The two mapping colours: the ends of the viridis map, as the heat map draws 0 and 1.
Rgba8 mapping_colour(bool mapped) { return render::to_srgb8(render::viridis(mapped ? 1.f : 0.f)); }

// A two-entry legend in the lower left corner: a swatch per class with its vertex count.
void draw_mapping_legend(render::Image& image, const store::SubjectInfo& info, Rgba8 background) {
  const int scale = render::auto_text_scale(std::min(image.width, image.height));
  const float luminance = 0.2126f * background.r + 0.7152f * background.g + 0.0722f * background.b;
  render::TextStyle style{{20, 20, 20, 255}, {255, 255, 255, 255}, scale};
  if (background.a > 127 && luminance < 110.f) style = {{235, 235, 235, 255}, {20, 20, 20, 255}, scale};
  const std::uint64_t total = std::max<std::uint64_t>(info.vertex_count, 1);
  const std::uint64_t unmapped = info.vertex_count - info.mapped_count;
  char mapped_text[96], unmapped_text[96];
  std::snprintf(mapped_text, sizeof mapped_text, "mapped %llu (%.1f%%)",
                static_cast<unsigned long long>(info.mapped_count), 100.0 * double(info.mapped_count) / double(total));
  std::snprintf(unmapped_text, sizeof unmapped_text, "unmapped %llu (%.1f%%)",
                static_cast<unsigned long long>(unmapped), 100.0 * double(unmapped) / double(total));
  const int th = render::text_height(scale), swatch = th + 2 * scale, gap = 4 * scale;
  const int x = gap;
  int y = int(image.height) - gap - 2 * swatch - gap;
  for (const auto& [mapped, text] : {std::pair{true, mapped_text}, std::pair{false, unmapped_text}}) {
    image.fill_rect(x - 1, y - 1, swatch + 2, swatch + 2, style.colour);  // thin frame
    image.fill_rect(x, y, swatch, swatch, mapping_colour(mapped));
    render::draw_text(image, x + swatch + gap, y + (swatch - th) / 2, text, style);
    y += swatch + gap;
  }
}

void run_render(const RenderArgs& args) {
  const ThreadLimit limit(args.threads);
  stream::check_png_path(args.output);
  stream::InputFiles inputs;
  for (const std::string& mesh : args.meshes) inputs.add(mesh, "input");
  for (const std::string* file : {&args.landmarks, &args.heat, &args.heat_diff, &args.heat_distance})
    if (!file->empty()) inputs.add(*file, "input");
  inputs.check_output(args.output, "-o");
  const auto started = std::chrono::steady_clock::now();
  if (int(!args.heat.empty()) + int(!args.heat_diff.empty()) + int(!args.heat_distance.empty()) > 1)
    throw InvalidInput("--heat, --heat-diff and --heat-distance exclude each other");

  render::RenderOptions base;
  std::tie(base.width, base.height) = parse_size(args.size, "--size");
  base.samples = args.samples;
  base.projection = args.perspective ? render::Projection::Perspective : render::Projection::Orthographic;
  base.field_of_view = args.fov;
  base.background = parse_colour(args.background);
  base.smooth = !args.flat;
  base.shading = args.unlit ? render::Shading::Unlit : render::Shading::Lit;
  base.heat.label = args.heat_label;
  if (!args.range.empty()) {
    const auto r = parse_floats(args.range, 2, 2, "--range");
    if (r[0] > r[1]) throw InvalidInput("--range: min > max");
    base.heat.min = r[0];
    base.heat.max = r[1];
  }
  // --zoom x,y,z[,r] or NAME[,r] (a landmark of --landmarks).
  std::optional<std::vector<float>> zoom;
  std::string zoom_landmark;
  if (!args.zoom.empty()) {
    const auto parts = split(args.zoom, ',');
    char* end = nullptr;
    std::strtof(parts.front().c_str(), &end);
    if (!parts.front().empty() && end != parts.front().c_str() + parts.front().size()) {
      zoom_landmark = parts.front();
      zoom = parts.size() > 1 ? parse_floats(args.zoom.substr(parts.front().size() + 1), 1, 1, "--zoom")
                              : std::vector<float>{};
    } else {
      zoom = parse_floats(args.zoom, 3, 4, "--zoom");
    }
  }
  // Landmarks as positions (CSV name,x,y,z or .pp), or as vertex indices (CSV name,vertex: the
  // template's feature points), which are looked up in each mesh.
  std::vector<stream::NamedVertex> vertex_landmarks;
  if (!args.landmarks.empty()) {
    try {
      for (const auto& p : stream::read_landmarks(args.landmarks))
        base.landmarks.push_back({p.name, p.position});
    } catch (const FormatError& as_points) {
      // Not name,x,y,z: maybe name,vertex. If that fails too, the first error is the one to report.
      try {
        vertex_landmarks = stream::read_template_landmarks(args.landmarks);
      } catch (const FormatError&) {
        throw as_points;
      }
    }
  }
  const auto views = parse_views(args.views);

  // What is drawn: the mesh files, or subjects of one bank.
  std::vector<std::string> sources = args.meshes;
  std::optional<store::Bank> bank;
  BankWhat what = BankWhat::Scan;
  const bool bank_input = std::any_of(args.meshes.begin(), args.meshes.end(),
                                      [](const std::string& p) { return is_bank_file(p); });
  if (bank_input) {
    if (args.meshes.size() != 1) throw InvalidInput("render: give one bank, or mesh files, not both or several banks");
    if (!args.heat.empty() || !args.heat_diff.empty() || !args.heat_distance.empty())
      throw InvalidInput("--heat, --heat-diff and --heat-distance apply to mesh files; for a bank use --what skin-offset");
    what = parse_what(args.what);
    if (what == BankWhat::Mapping && !args.range.empty())
      throw InvalidInput("--range does not apply to --what mapping (two classes)");
    bank = store::Bank::open(args.meshes.front(), store::OpenMode::ReadOnly);
    sources = split(args.subjects, ',');
    std::erase(sources, std::string());
    if (sources.empty()) {
      std::string held;
      for (const auto& id : bank->list()) held += (held.empty() ? "" : ", ") + id;
      throw InvalidInput("render: a bank needs --subject ID (" + args.meshes.front() + " holds: " +
                         (held.empty() ? "no subjects" : held) + ")");
    }
    for (const auto& id : sources)
      if (!bank->contains(id)) throw InvalidInput("--subject: no subject '" + id + "' in " + args.meshes.front());
  } else if (!args.subjects.empty() || args.what != "scan" || args.absolute) {
    throw InvalidInput("--subject, --what and --abs need a bank input (.h5)");
  }

  const std::size_t cells = sources.size() * views.size();
  std::vector<std::string> labels;
  if (!args.labels.empty()) {
    labels = split(args.labels, ',');
    if (labels.size() != cells)
      throw InvalidInput("--labels: " + std::to_string(labels.size()) + " labels for " +
                         std::to_string(cells) + " pictures (" + std::to_string(sources.size()) +
                         " meshes x " + std::to_string(views.size()) + " views)");
  }
  render::SheetOptions sheet;
  sheet.background = base.background;
  if (!args.grid.empty()) {
    std::tie(sheet.columns, sheet.rows) = parse_size(args.grid, "--grid");
    if (std::uint64_t(sheet.columns) * sheet.rows < cells)
      throw InvalidInput("--grid " + args.grid + " has fewer cells than the " + std::to_string(cells) +
                         " pictures");
  } else if (views.size() > 1) {
    sheet.columns = std::uint32_t(views.size());  // one row per mesh, one column per view
  } else if (cells <= 4) {
    sheet.columns = std::uint32_t(cells);  // a few meshes side by side
  }

  // Heat values first (they need only vertices), so several meshes can share one colour range.
  std::vector<std::vector<float>> heat(sources.size());
  if (bank && what != BankWhat::Base && what != BankWhat::Scan) {
    for (std::size_t m = 0; m < sources.size(); ++m) {
      heat[m] = subject_heat(args.meshes.front(), sources[m], what, args.absolute);
    }
    if (what == BankWhat::Mapping) {
      base.heat.min = 0.f;
      base.heat.max = 1.f;
      base.heat.colour_bar = false;  // a two-colour legend instead (draw_mapping_legend)
    } else if (!base.heat.min || !base.heat.max) {
      // Signed offsets: symmetric about 0, so the middle of the colour map is the base surface. The
      // extent is the 99th percentile of |d|, not the maximum: a few large offsets at folds and
      // borders would otherwise squeeze the detail into one colour (larger values are clamped).
      std::vector<float> magnitudes;
      for (const auto& values : heat)
        for (float v : values)
          if (std::isfinite(v)) magnitudes.push_back(std::abs(v));
      float extent = 0;
      if (!magnitudes.empty()) {
        const auto at = magnitudes.begin() + std::ptrdiff_t(0.99 * double(magnitudes.size() - 1));
        std::nth_element(magnitudes.begin(), at, magnitudes.end());
        extent = *at;
      }
      if (!base.heat.min) base.heat.min = args.absolute ? 0.f : -extent;
      if (!base.heat.max) base.heat.max = extent;
    }
    // The bank records no unit names: offsets are in the subject's scan units.
    if (base.heat.label.empty() && what == BankWhat::SkinOffset)
      base.heat.label = args.absolute ? "|d|, scan units" : "d, scan units";
  } else if (!args.heat.empty() || !args.heat_diff.empty() || !args.heat_distance.empty()) {
    for (std::size_t m = 0; m < sources.size(); ++m) {
      if (!args.heat_distance.empty()) {
        heat[m] = surface_distances(args.meshes[m], args.heat_distance);
      } else if (!args.heat_diff.empty()) {
        heat[m] = vertex_distances(args.meshes[m], args.heat_diff);
      } else {
        const auto reader = stream::MeshReader::open(args.meshes[m]);
        heat[m] = read_heat_values(args.heat, reader->info().vertex_count);
      }
    }
    if (!base.heat.min || !base.heat.max) {
      float lo = INFINITY, hi = -INFINITY;
      for (const auto& values : heat)
        for (float v : values)
          if (std::isfinite(v)) {
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
      if (!base.heat.min && std::isfinite(lo)) base.heat.min = lo;
      if (!base.heat.max && std::isfinite(hi)) base.heat.max = hi;
    }
    if (base.heat.label.empty() && !args.heat_diff.empty()) base.heat.label = "distance";
    if (base.heat.label.empty() && !args.heat_distance.empty()) base.heat.label = "distance to surface";
  }

  std::vector<render::Image> images;
  Progress progress("reading", 0);
  const std::uint64_t budget = print::parse_byte_size(args.max_memory);
  for (std::size_t m = 0; m < sources.size(); ++m) {
    const fs::path path = sources[m];
    std::optional<store::SubjectInfo> subject;
    // One RenderOptions per view, with this mesh's heat values, landmarks and close-up.
    auto prepare = [&](std::span<const Vec3f> vertices, const Box3f& bounds) {
      render::RenderOptions o = base;
      o.heat.values = heat[m];
      for (const render::Landmark& l : o.landmarks)
        stream::check_landmark_near(args.landmarks, l.name, l.position, bounds);
      for (const auto& l : vertex_landmarks) {
        if (l.vertex >= vertices.size())
          throw InvalidInput("--landmarks: " + l.name + " is vertex " + std::to_string(l.vertex) + " but " +
                             path.string() + " has " + std::to_string(vertices.size()) + " vertices");
        o.landmarks.push_back({l.name, vertices[l.vertex]});
      }
      if (zoom && !zoom_landmark.empty()) {
        const auto it = std::find_if(o.landmarks.begin(), o.landmarks.end(),
                                     [&](const render::Landmark& l) { return l.name == zoom_landmark; });
        if (it == o.landmarks.end())
          throw InvalidInput("--zoom: no landmark named '" + zoom_landmark + "' in --landmarks");
        const float radius = zoom->size() == 1 ? (*zoom)[0] : 0.1f * bounds.diagonal();
        o.focus = render::Focus{it->position, radius};
      } else if (zoom) {
        const float radius = zoom->size() == 4 ? (*zoom)[3] : 0.1f * bounds.diagonal();
        o.focus = render::Focus{{(*zoom)[0], (*zoom)[1], (*zoom)[2]}, radius};
      }
      std::vector<render::RenderOptions> per_view;
      for (const auto& view : views) {
        o.view = view;
        per_view.push_back(o);
      }
      return per_view;
    };
    // A mesh file whose whole-mesh render would exceed --max-memory is rendered from chunks that fit.
    std::uint64_t chunk_triangles = args.chunk_triangles;
    std::unique_ptr<stream::MeshReader> reader;
    if (!bank) {
      reader = stream::MeshReader::open(path);
      const stream::MeshInfo& info = reader->info();
      const std::uint64_t triangles = std::max<std::uint64_t>(info.face_records, 1);
      const std::uint64_t vertex_bytes = info.vertex_count * render_bytes_per_vertex;
      std::uint64_t picture_bytes = 0;
      for (std::size_t v = 0; v < views.size(); ++v) picture_bytes += render::chunked_render_bytes(base);
      if (chunk_triangles == 0 && vertex_bytes + triangles * render_bytes_per_triangle > budget) {
        constexpr std::uint64_t smallest_chunk = 4096;
        const std::uint64_t need = vertex_bytes + picture_bytes + smallest_chunk * render_bytes_per_triangle;
        if (need > budget)
          throw InvalidInput("--max-memory " + args.max_memory + " is too small for " + path.string() + ": its " +
                             std::to_string(info.vertex_count) + " vertices, the picture buffers and a chunk of " +
                             std::to_string(smallest_chunk) + " triangles need " + std::to_string((need >> 20) + 1) +
                             " MiB");
        chunk_triangles = (budget - vertex_bytes - picture_bytes) / render_bytes_per_triangle;
      }
    }
    std::vector<render::Image> pictures;
    if (reader && chunk_triangles > 0) {
      pictures = render_file_in_chunks(
          *reader, chunk_triangles,
          [&](const render::SceneVertices& mesh, std::vector<render::RenderOptions>& options) {
            options = prepare(mesh.positions(), mesh.bounds());
          },
          progress, args.json);
    } else {
      LoadedMesh loaded;
      if (bank) {
        subject = bank->info(sources[m]);
        loaded = what == BankWhat::Base ? subject_base(args.meshes.front(), sources[m])
                                        : subject_scan(args.meshes.front(), sources[m], progress);
      } else {
        reader.reset();
        loaded = load_mesh(path, progress);
      }
      const render::RenderScene scene(std::move(loaded.vertices), std::move(loaded.faces));
      for (const render::RenderOptions& o : prepare(scene.vertices(), scene.bounds())) {
        progress.set_label("rendering " + path.filename().string() + " (" + o.view.name + ")");
        pictures.push_back(render::render(scene, o));
      }
    }
    for (std::size_t v = 0; v < views.size(); ++v) {
      images.push_back(std::move(pictures[v]));
      if (bank && what == BankWhat::Mapping) draw_mapping_legend(images.back(), *subject, base.background);
      if (args.labels.empty()) {
        const std::string name = bank ? sources[m] : path.stem().string();
        std::string label = sources.size() > 1 ? name : "";
        if (views.size() > 1) label += (label.empty() ? "" : " ") + views[v].name;
        labels.push_back(label);
      }
    }
  }
  render::Image out;
  if (images.size() == 1 && args.labels.empty()) {
    out = std::move(images.front());
  } else {
    sheet.labels = labels;
    out = render::compose_sheet(images, sheet);
  }
  stream::write_png(args.output, out.width, out.height, out.rgba);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  if (args.json) {
    say(nlohmann::json{{"output", args.output},
                       {"width", out.width},
                       {"height", out.height},
                       {"pictures", images.size()},
                       {"seconds", seconds}}
            .dump(2));
    return;
  }
  char line[512];
  std::snprintf(line, sizeof line, "wrote %s (%ux%u, %zu picture%s, %.2f s)", args.output.c_str(), out.width,
                out.height, images.size(), images.size() == 1 ? "" : "s", seconds);
  say(line);
}

}  // namespace

void register_render(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd =
      app.add_subcommand("render", "Render meshes to a PNG picture (shaded, heat map, landmarks, sheets)");
  cmd->add_option("meshes", args->meshes, "Mesh files (.ply, .obj, .stl), or one skin bank (.h5)")
      ->required()
      ->check(input_file());
  cmd->add_option("-o,--output", args->output, "Output PNG")->required();
  cmd->add_option(
      "--view", args->views,
      "Views, comma-separated: front, back, left, right, top, bottom, three-quarter; or one direction "
      "x,y,z to look along (default front; front looks along -z with +y up)");
  cmd->add_option("--size", args->size, "Picture size WxH of each view in pixels (default 800x800)");
  cmd->add_option("--aa", args->samples, "Anti-aliasing: NxN jittered rays per pixel (default 2)")
      ->check(CLI::Range(1, 16));
  cmd->add_flag("--perspective", args->perspective, "Perspective camera (default orthographic)");
  cmd->add_option("--fov", args->fov,
                  "Perspective field of view across the shorter side, degrees (default 30)");
  cmd->add_option("--background", args->background,
                  "transparent (default), white, black, grey, #rrggbb or #rrggbbaa");
  cmd->add_flag("--flat", args->flat, "Flat faces instead of smooth shading");
  cmd->add_flag("--unlit", args->unlit, "Surface or heat colours without lighting");
  cmd->add_option("--grid", args->grid, "Sheet layout CxR: columns x rows (default: one row per mesh)");
  cmd->add_option("--labels", args->labels,
                  "Comma-separated labels, one per picture (mesh-major, then view)");
  cmd->add_option(
         "--landmarks", args->landmarks,
         "Landmarks to draw: CSV name,x,y,z, MeshLab .pp, or CSV name,vertex (indices into each mesh)")
      ->check(input_file());
  cmd->add_option(
      "--zoom", args->zoom,
      "Close-up x,y,z[,r] or NAME[,r]: centre in mesh coordinates (or a landmark of --landmarks) and "
      "half-width r of the picture's shorter side in mesh units (default r: 10% of the mesh's "
      "bounding-box diagonal)");
  cmd->add_option("--heat", args->heat, "Heat map: raw little-endian float32 file, one value per vertex")
      ->check(input_file());
  cmd->add_option("--heat-diff", args->heat_diff,
                  "Heat map of per-vertex distance to this mesh (same vertex count and order)")
      ->check(input_file());
  cmd->add_option("--heat-distance", args->heat_distance,
                  "Heat map of each vertex's distance to this surface (e.g. the scan; any connectivity)")
      ->check(input_file());
  cmd->add_option("--range", args->range, "Heat colour range min,max (default: the values' min and max)");
  cmd->add_option("--heat-label", args->heat_label, "Text above the colour bar");
  cmd->add_option("--subject", args->subjects,
                  "Bank input: subject ids to draw, comma-separated (one picture each)");
  cmd->add_option(
      "--what", args->what,
      "Bank input: base (the base model), scan (default: the scan reconstituted from its skin, all "
      "stored triangles), skin-offset (the scan coloured by the signed offset d in the subject's scan "
      "units, range +-(99th percentile of |d|) unless --range; unmapped vertices and their triangles in the plain grey "
      "surface colour), mapping (the scan with mapped vertices yellow, unmapped purple, and a legend)");
  cmd->add_flag("--abs", args->absolute, "Bank input, --what skin-offset: colour by |d| instead of d");
  cmd->add_option("--max-memory", args->max_memory,
                  "Mesh files: when a whole-mesh render is estimated above this (default 4GiB), render from "
                  "chunks of triangles that fit; accepts 512MiB, 2GiB, ...");
  cmd->add_option("--chunk-triangles", args->chunk_triangles,
                  "Mesh files: render from chunks of this many triangles (each with its own BVH) instead of "
                  "one scene; the picture is the same");
  cmd->add_flag("--json", args->json, "Print the summary as JSON");
  add_threads_option(*cmd, args->threads);
  cmd->callback([args] {
    const int code = run_command("render", [&] { run_render(*args); });
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace skinbank::cli
