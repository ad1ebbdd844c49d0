// skinbank render: pictures of meshes or of a bank's subjects as one PNG (pipeline/render.h).
#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "compute/core/errors.h"
#include "compute/print/print_units.h"
#include "pipeline/render.h"

namespace skinbank::cli {
namespace {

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
  std::string colour = "colour";  // mesh files: their vertex colours or texture, or shaded
  std::string grid;
  std::string labels;
  std::string landmarks;
  bool stored_landmarks = false;          // bank input only: each subject's stored landmarks
  std::string landmark_labels = "names";  // names, numbers or none
  float marker_size = 0;                  // landmark dot radius in pixels (0 = from the picture)
  std::string back_faces = "tinted";      // tinted (with a legend) or hidden
  std::string zoom;
  std::string heat, heat_diff, heat_distance, range, heat_label;
  std::string subjects;               // bank input only: comma-separated subject ids
  std::string what = "scan";          // bank input only: base, scan, skin-offset, mapping
  bool absolute = false;              // skin-offset: |d| instead of signed d
  std::string max_memory = "4GiB";    // mesh files: above this estimate, render from chunks
  std::uint64_t chunk_triangles = 0;  // mesh files: render from chunks of this many triangles (0 = auto)
  int threads = 0;
  bool json = false;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, ',')) parts.push_back(part);
  if (!s.empty() && s.back() == ',') parts.emplace_back();
  return parts;
}

pipeline::RenderPictureOptions to_options(const RenderArgs& args) {
  pipeline::RenderPictureOptions o;
  o.inputs.assign(args.meshes.begin(), args.meshes.end());
  o.output = args.output;
  o.landmarks = args.landmarks;
  o.stored_landmarks = args.stored_landmarks;
  for (const auto& [file, source] : {std::pair{&args.heat, pipeline::HeatSource::File},
                                     std::pair{&args.heat_diff, pipeline::HeatSource::VertexDistance},
                                     std::pair{&args.heat_distance, pipeline::HeatSource::SurfaceDistance}})
    if (!file->empty()) {
      o.heat = source;
      o.heat_file = *file;
    }
  pipeline::validate(o);  // the output and input paths first, before the other options' texts
  if (int(!args.heat.empty()) + int(!args.heat_diff.empty()) + int(!args.heat_distance.empty()) > 1)
    throw InvalidInput("--heat, --heat-diff and --heat-distance exclude each other");
  render::RenderOptions& p = o.picture;
  std::tie(p.width, p.height) = pipeline::parse_picture_size(args.size, "--size");
  p.samples = args.samples;
  p.projection = args.perspective ? render::Projection::Perspective : render::Projection::Orthographic;
  p.field_of_view = args.fov;
  p.background = pipeline::parse_background(args.background);
  p.smooth = !args.flat;
  p.shading = args.unlit ? render::Shading::Unlit : render::Shading::Lit;
  o.colour = pipeline::parse_surface_colour(args.colour);
  p.label_style = args.landmark_labels == "none"      ? render::LabelStyle::None
                  : args.landmark_labels == "numbers" ? render::LabelStyle::Numbers
                                                      : render::LabelStyle::Names;
  p.marker_radius = args.marker_size;
  p.back_faces = args.back_faces == "hidden" ? render::BackFaces::Hidden : render::BackFaces::Tinted;
  p.heat.label = args.heat_label;
  if (!args.range.empty()) std::tie(p.heat.min, p.heat.max) = pipeline::parse_range(args.range);
  if (!args.zoom.empty()) o.zoom = pipeline::parse_zoom(args.zoom);
  o.views = pipeline::parse_views(args.views);
  o.what = pipeline::parse_subject_picture(args.what);
  o.subjects = split(args.subjects);
  o.absolute = args.absolute;
  if (!args.labels.empty()) o.labels = split(args.labels);
  if (!args.grid.empty())
    std::tie(o.grid_columns, o.grid_rows) = pipeline::parse_picture_size(args.grid, "--grid");
  o.max_memory = print::parse_byte_size(args.max_memory);
  o.chunk_triangles = args.chunk_triangles;
  return o;
}

void run_render(const RenderArgs& args) {
  const ThreadLimit limit(args.threads);
  const pipeline::RenderPictureOptions o = to_options(args);
  Progress progress("reading", 0);
  const pipeline::RenderPictureResult r = pipeline::render_picture(o, progress);
  if (!args.json)
    for (const auto& c : r.chunked)
      say("rendered " + c.name + " from " + std::to_string(c.chunks) + " chunk" + (c.chunks == 1 ? "" : "s") +
          " of up to " + std::to_string(c.chunk_triangles) + " triangles");
  if (args.json) {
    say(nlohmann::json{{"output", args.output},
                       {"width", r.width},
                       {"height", r.height},
                       {"pictures", r.pictures},
                       {"seconds", r.seconds}}
            .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return;
  }
  char line[512];
  std::snprintf(line, sizeof line, "wrote %s (%ux%u, %zu picture%s, %.2f s)", args.output.c_str(), r.width,
                r.height, r.pictures, r.pictures == 1 ? "" : "s", r.seconds);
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
      "Views, comma-separated: front, back, left, right, top, bottom, three-quarter, face (upright from "
      "the face's front whatever the axes: a bank subject by its fit, a mesh by finding its face); or one "
      "direction x,y,z to look along (default front; front looks along -z with +y up)");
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
  cmd->add_option("--colour,--color", args->colour,
                  "Mesh files: colour (their vertex colours or PNG texture, when they have them; default) or "
                  "shaded (the shape alone)")
      ->check(CLI::IsMember({"colour", "color", "shaded"}));
  cmd->add_option("--grid", args->grid, "Sheet layout CxR: columns x rows (default: one row per mesh)");
  cmd->add_option("--labels", args->labels,
                  "Comma-separated labels, one per picture (mesh-major, then view)");
  cmd->add_option(
         "--landmarks", args->landmarks,
         "Landmarks to draw: CSV name,x,y,z, MeshLab .pp, CSV name,vertex (indices into each mesh) or an "
         "iBUG-68 file; on a bank subject they must be in its scan frame")
      ->check(input_file());
  cmd->add_flag("--stored-landmarks", args->stored_landmarks,
                "Bank input: draw each subject's stored landmarks (those it was fitted with)");
  cmd->add_option(
         "--landmark-labels", args->landmark_labels,
         "Landmark names: names (beside their dots, or with leader lines; numbered with a legend where "
         "none fits), numbers (all in a legend) or none (dots only)")
      ->check(CLI::IsMember({"names", "numbers", "none"}));
  cmd->add_option("--marker-size", args->marker_size,
                  "Radius of the landmark dots in pixels (default: from the picture size)")
      ->check(CLI::Range(0.5, 200.0));
  cmd->add_option(
         "--back-faces", args->back_faces,
         "tinted (drawn red, with a legend when any shows; default) or hidden (not drawn: what is behind "
         "them shows)")
      ->check(CLI::IsMember({"tinted", "hidden"}));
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
      "units, range +-(99th percentile of |d|) unless --range; unmapped vertices and their triangles in the "
      "plain grey "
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
