// skinbank render: pictures of meshes (issue 6). Reads each mesh in chunks straight into the vectors
// the Embree scene then owns, renders one picture per (mesh, view), and writes them as one PNG (a
// labelled sheet when there is more than one picture).
#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/common.h"
#include "compute/core/errors.h"
#include "compute/render/renderer.h"
#include "stream/landmarks.h"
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
  std::string heat, heat_diff, range, heat_label;
  int threads = 0;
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

void run_render(const RenderArgs& args) {
  const ThreadLimit limit(args.threads);
  const auto started = std::chrono::steady_clock::now();
  if (!args.heat.empty() && !args.heat_diff.empty())
    throw InvalidInput("--heat and --heat-diff exclude each other");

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

  const std::size_t cells = args.meshes.size() * views.size();
  std::vector<std::string> labels;
  if (!args.labels.empty()) {
    labels = split(args.labels, ',');
    if (labels.size() != cells)
      throw InvalidInput("--labels: " + std::to_string(labels.size()) + " labels for " +
                         std::to_string(cells) + " pictures (" + std::to_string(args.meshes.size()) +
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
  std::vector<std::vector<float>> heat(args.meshes.size());
  if (!args.heat.empty() || !args.heat_diff.empty()) {
    for (std::size_t m = 0; m < args.meshes.size(); ++m) {
      if (!args.heat_diff.empty()) {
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
  }

  std::vector<render::Image> images;
  Progress progress("reading", 0);
  for (std::size_t m = 0; m < args.meshes.size(); ++m) {
    const fs::path path = args.meshes[m];
    LoadedMesh loaded = load_mesh(path, progress);
    const render::RenderScene scene(std::move(loaded.vertices), std::move(loaded.faces));
    render::RenderOptions o = base;
    o.heat.values = heat[m];
    for (const auto& l : vertex_landmarks) {
      if (l.vertex >= scene.vertex_count())
        throw InvalidInput("--landmarks: " + l.name + " is vertex " + std::to_string(l.vertex) + " but " +
                           path.string() + " has " + std::to_string(scene.vertex_count()) + " vertices");
      o.landmarks.push_back({l.name, scene.vertices()[l.vertex]});
    }
    if (zoom && !zoom_landmark.empty()) {
      const auto it = std::find_if(o.landmarks.begin(), o.landmarks.end(),
                                   [&](const render::Landmark& l) { return l.name == zoom_landmark; });
      if (it == o.landmarks.end())
        throw InvalidInput("--zoom: no landmark named '" + zoom_landmark + "' in --landmarks");
      const float radius = zoom->size() == 1 ? (*zoom)[0] : 0.1f * scene.bounds().diagonal();
      o.focus = render::Focus{it->position, radius};
    } else if (zoom) {
      const float radius = zoom->size() == 4 ? (*zoom)[3] : 0.1f * scene.bounds().diagonal();
      o.focus = render::Focus{{(*zoom)[0], (*zoom)[1], (*zoom)[2]}, radius};
    }
    for (const auto& view : views) {
      progress.set_label("rendering " + path.filename().string() + " (" + view.name + ")");
      o.view = view;
      images.push_back(render::render(scene, o));
      if (args.labels.empty()) {
        std::string label = args.meshes.size() > 1 ? path.stem().string() : "";
        if (views.size() > 1) label += (label.empty() ? "" : " ") + view.name;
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
  cmd->add_option("meshes", args->meshes, "Mesh files (.ply, .obj, .stl)")
      ->required()
      ->check(CLI::ExistingFile);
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
      ->check(CLI::ExistingFile);
  cmd->add_option(
      "--zoom", args->zoom,
      "Close-up x,y,z[,r] or NAME[,r]: centre in mesh coordinates (or a landmark of --landmarks) and "
      "half-width r of the picture's shorter side in mesh units (default r: 10% of the mesh's "
      "bounding-box diagonal)");
  cmd->add_option("--heat", args->heat, "Heat map: raw little-endian float32 file, one value per vertex")
      ->check(CLI::ExistingFile);
  cmd->add_option("--heat-diff", args->heat_diff,
                  "Heat map of per-vertex distance to this mesh (same vertex count and order)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--range", args->range, "Heat colour range min,max (default: the values' min and max)");
  cmd->add_option("--heat-label", args->heat_label, "Text above the colour bar");
  add_threads_option(*cmd, args->threads);
  cmd->callback([args] {
    const int code = run_command("render", [&] { run_render(*args); });
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace skinbank::cli
