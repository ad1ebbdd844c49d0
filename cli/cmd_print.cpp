// skinbank print: a scan (or any surface) made into a closed mesh for 3D printing (issue 7): scaled to
// a height in millimetres, voxelised into a shell or a solid relief with a flat back
// (compute/print/printable_mesh.h), checked (compute/print/print_check.h) and written as binary STL,
// PLY or OBJ. The input is streamed: its vertices are held (scaled into millimetres in place), its
// triangles are read from the file chunk by chunk in each pass the geometry makes
// (compute/print/surface_source.h). A bank input is first reconstituted, streaming, to a temporary
// PLY beside the output, which is then read the same way.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/reconstitute_job.h"
#include "cli/subject_frames.h"
#include "compute/core/errors.h"
#include "compute/print/mesh_shells.h"
#include "compute/print/print_check.h"
#include "compute/print/print_units.h"
#include "compute/print/printable_mesh.h"
#include "stream/mesh_reader.h"
#include "store/bank.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::cli {
namespace {

namespace fs = std::filesystem;

struct PrintArgs {
  std::string input;
  std::string output;
  std::string height;  // a length; or
  double scale = 0;    // mesh units -> mm
  std::string shell = "1.5mm";
  bool solid = false;
  std::string base_plate = "3mm";
  std::string voxel;  // empty = default
  double adaptivity = 0;
  std::string max_memory = "8GiB";
  bool keep_holes = false;
  bool no_check = false;
  bool allow_shells = false;
  double min_shell = 0.01;  // fraction of the largest shell's volume
  int threads = 0;
  // Bank route: `print bank.h5 --skin id [--shape id] [--exaggerate ef] [--center a,b]`.
  std::string skin, shape, center;
  double exaggerate = 0;
  // `print bank.h5 --all [--subjects a,b] -o DIR/`: one file per subject, one after the other.
  bool all = false;
  std::string subjects, format = "stl";
};

std::string format_printf(const char* format, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

// Removes a file when it goes out of scope (the bank route's temporary PLY).
struct RemoveOnExit {
  fs::path path;
  RemoveOnExit() = default;
  RemoveOnExit(const RemoveOnExit&) = delete;
  RemoveOnExit& operator=(const RemoveOnExit&) = delete;
  ~RemoveOnExit() {
    std::error_code ec;
    if (!path.empty()) fs::remove(path, ec);
  }
};

//! The surface to print: its vertices in memory, its triangles streamed from `reader`.
struct StreamedInput {
  std::unique_ptr<stream::MeshReader> reader;
  std::vector<Vec3f> vertices;
  std::size_t chunk = 1 << 17;

  print::SurfaceSource source() {
    return {vertices, [this](const print::FaceChunkVisitor& visit) {
              reader->rewind_triangles();
              std::vector<Tri> part;
              part.reserve(chunk);
              while (true) {
                part.clear();
                if (reader->read_triangles(part, chunk) == 0) break;
                visit(part);
              }
            }};
  }
};

StreamedInput open_streamed(const fs::path& path, std::size_t chunk) {
  StreamedInput in;
  in.reader = stream::MeshReader::open(path);
  if (const std::string ignored = stream::ignored_attributes_message(in.reader->info()); !ignored.empty())
    warn(ignored);
  in.chunk = chunk;
  const std::uint64_t n = in.reader->info().vertex_count;
  in.vertices.resize(n);
  std::size_t done = 0;
  while (done < n) {
    const std::size_t got = in.reader->read_vertices(std::span<Vec3f>(in.vertices).subspan(done));
    if (got == 0) throw FormatError(path.string(), "fewer vertices than the header declares");
    done += got;
  }
  return in;
}

//! The path of the surface to print, in its own units: the mesh file itself, or a face reconstituted
//! from a bank into a temporary PLY beside the output (removed by `temporary` at the end).
fs::path input_path(const PrintArgs& a, RemoveOnExit& temporary) {
  const bool bank = fs::path(a.input).extension() == ".h5" || fs::path(a.input).extension() == ".hdf5";
  if (!bank) {
    if (!a.skin.empty()) throw InvalidInput("--skin is for a bank input (bank.h5)");
    return a.input;
  }
  if (a.skin.empty()) throw InvalidInput(a.input + ": a bank input needs --skin <subject>");
  ReconstituteOptions r;
  r.bank = a.input;
  r.skin = a.skin;
  r.shape = a.shape;
  r.center = a.center;
  r.exaggerate = a.exaggerate;
  r.output = fs::path(a.output).parent_path() / (fs::path(a.output).filename().string() + ".source.ply");
  temporary.path = r.output;
  reconstitute_to_file(r);
  return r.output;
}

void run_print(const PrintArgs& a) {
  if (a.height.empty() == (a.scale <= 0)) throw InvalidInput("give exactly one of --height and --scale");
  // Fail on a bad output name before the expensive work.
  stream::format_from_extension(a.output);
  stream::InputFiles({{a.input, "input"}}).check_output(a.output, "-o");
  print::PrintOptions o;
  o.mode = a.solid ? print::PrintMode::Solid : print::PrintMode::Shell;
  o.shell_mm = print::parse_length_mm(a.shell);
  o.base_plate_mm = print::parse_length_mm(a.base_plate);
  if (!a.voxel.empty()) {
    o.voxel_mm = print::parse_length_mm(a.voxel);
    if (!(o.voxel_mm > 0)) throw InvalidInput("--voxel must be positive");
  }
  o.adaptivity = a.adaptivity;
  o.max_memory_bytes = print::parse_byte_size(a.max_memory);
  o.fill_holes = !a.keep_holes;
  o.min_shell_fraction = a.min_shell;

  const auto start = std::chrono::steady_clock::now();
  RemoveOnExit temporary;
  StreamedInput input = open_streamed(input_path(a, temporary), o.chunk_triangles);
  const print::SurfaceSource mesh_mm = input.source();
  const Box3f box = print::referenced_bounds(mesh_mm);
  const double factor = a.scale > 0 ? a.scale : print::scale_for_height(box, print::surface_height_mm(print::parse_length_mm(a.height), o));
  print::scale_to_print(input.vertices, box, factor);
  const print::MemoryEstimate e = print::estimate_memory(mesh_mm, o);
  say(format_printf("input: %.0f vertices held, %.0f triangle records streamed, scale %.6g mm per unit",
          double(input.vertices.size()), double(input.reader->info().face_records), factor));
  say(format_printf("voxel %.4g mm, estimated %.0f active voxels, %.2f GiB", e.voxel_mm, e.voxels,
          e.bytes / double(1ull << 30)));

  // One progress line per stage; the library reports cumulative counts.
  std::unique_ptr<Progress> progress;
  std::string stage;
  std::uint64_t shown = 0;
  const print::PrintResult r =
      print::make_printable(mesh_mm, o, [&](std::string_view name, std::uint64_t done, std::uint64_t total) {
        if (!progress || name != stage) {
          stage = name;
          shown = 0;
          progress.reset();
          progress = std::make_unique<Progress>(stage, total);
        }
        if (done > shown) progress->advance(done - shown);
        shown = done;
      });
  progress.reset();
  if (r.islands_removed > 0)
    say(format_printf("dropped %.0f footprint columns of small islands", double(r.islands_removed)));
  if (r.shells_removed > 0)
    say(format_printf("removed %.0f small shells (%.0f triangles, %.3g mm^3 in all): below --min-shell of the "
                      "largest shell's volume",
                      double(r.shells_removed), double(r.shell_triangles_removed), r.shell_volume_removed));
  if (r.holes_filled > 0) say(format_printf("closed %.0f footprint columns of holes", double(r.holes_filled)));
  say(format_printf("meshed %.0f active voxels into %.0f triangles", double(r.active_voxels),
          double(r.mesh.faces.size())));

  stream::write_mesh(a.output, r.mesh);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  say("wrote " + a.output + format_printf(" (%.1f s)", seconds));
  if (a.no_check) return;

  print::PrintCheck c = print::check_printable(r.mesh);
  say(format_printf("size %.2f x %.2f x %.2f mm", c.bounds.hi.x - c.bounds.lo.x, c.bounds.hi.y - c.bounds.lo.y,
          c.bounds.hi.z - c.bounds.lo.z));
  say(format_printf("volume %.1f mm^3 (%.2f cm^3), surface area %.1f mm^2", c.volume, c.volume / 1000.0, c.area));
  say(format_printf("shells %.0f, boundary edges %.0f, non-manifold edges %.0f", double(c.shells),
          double(c.boundary_edges), double(c.nonmanifold_edges)));
  say(format_printf("misoriented edges %.0f, self-intersecting pairs %.0f, degenerate triangles %.0f",
          double(c.misoriented_edges), double(c.self_intersections), double(c.degenerate_triangles)));
  if (!c.printable())
    throw Error("the result failed the printability check (see above); it was written anyway");
  // A shell's sign tells a separate part (outward, positive volume) from the wall of an enclosed cavity
  // (inward, negative): the shell of a closed scan is hollow, one part around one cavity.
  std::uint64_t parts = 0, cavities = 0;
  if (c.shells > 1) {
    std::vector<print::Shell> shells = print::label_shells(r.mesh).shells;
    for (const print::Shell& s : shells) (s.volume > 0 ? parts : cavities) += 1;
    std::sort(shells.begin(), shells.end(),
              [](const print::Shell& x, const print::Shell& y) { return std::fabs(x.volume) > std::fabs(y.volume); });
    std::string list;
    for (std::size_t k = 0; k < std::min<std::size_t>(shells.size(), 5); ++k)
      list += (k ? ", " : "") + format_printf("%.4g mm^3 (%.0f triangles)", shells[k].volume, double(shells[k].triangles));
    say(format_printf("%.0f separate parts, %.0f enclosed cavities; shell volumes ", double(parts), double(cavities)) +
        list + (shells.size() > 5 ? ", ..." : "") + " (negative: a cavity)");
  } else {
    parts = c.shells;
  }
  if (parts > 1 && !a.allow_shells)
    throw Error(format_printf("the result has %.0f separate parts (see above; --allow-shells accepts them, "
                              "a larger --min-shell removes small ones); it was written anyway",
                              double(parts)));
  if (parts > 1)
    say("check passed: closed, consistently oriented, no self-intersections (several parts allowed)");
  else if (cavities > 0)
    say(format_printf("check passed: one closed part, hollow (%.0f enclosed cavities), consistently oriented, no "
                      "self-intersections",
                      double(cavities)));
  else
    say("check passed: one closed shell, consistently oriented, no self-intersections");
}

//! Prints every listed subject of the bank (all when none are listed) into the output folder, one at
//! a time, so that memory is that of one print; a subject that fails is reported and the others go on.
void run_print_all(const PrintArgs& a) {
  if (!a.skin.empty() || !a.shape.empty()) throw InvalidInput("--all prints each subject's own skin; drop --skin/--shape");
  std::vector<std::string> ids = split_list(a.subjects);
  if (ids.empty()) ids = store::Bank::open(a.input, store::OpenMode::ReadOnly).list();
  if (ids.empty()) throw InvalidInput(a.input + ": the bank holds no subjects");
  const fs::path dir = a.output;
  fs::create_directories(dir);
  std::size_t failed = 0;
  for (const std::string& id : ids) {
    PrintArgs one = a;
    one.all = false;
    one.skin = id;
    one.output = (dir / (id + "." + a.format)).string();
    say("subject " + id + " -> " + one.output);
    try {
      run_print(one);
    } catch (const Error& e) {
      ++failed;
      say("subject " + id + ": " + e.what());
    }
  }
  if (failed > 0)
    throw Error(std::to_string(failed) + " of " + std::to_string(ids.size()) + " subjects failed (see above)");
  say("printed " + std::to_string(ids.size()) + " subjects into " + dir.string());
}

}  // namespace

void register_print(CLI::App& app) {
  auto args = std::make_shared<PrintArgs>();
  CLI::App* cmd =
      app.add_subcommand("print", "Make a closed mesh for 3D printing (shell or solid relief), in mm");
  cmd->add_option("--skin", args->skin, "Bank input: subject whose skin is printed");
  cmd->add_option("--shape", args->shape, "Bank input: subject whose shape is used (default: the skin's)");
  cmd->add_option("--exaggerate", args->exaggerate,
                  "Bank input (--skin or --all): exaggeration factor against the center face");
  cmd->add_option("--center", args->center, "Bank input: center-face subjects, comma-separated (default: all)");
  cmd->add_option("input", args->input, "Surface mesh (.ply, .obj, .stl) or a bank (.h5) with --skin")
      ->required()
      ->check(input_file());
  cmd->add_option("-o,--output", args->output, "Output mesh: .stl (binary), .ply or .obj (a folder with --all)")
      ->required();
  cmd->add_flag("--all", args->all, "Bank input: print every subject (or --subjects) into the folder -o, one by one");
  cmd->add_option("--subjects", args->subjects, "With --all: subject ids, comma-separated (default: all)");
  cmd->add_option("--format", args->format, "With --all: stl (default), ply or obj")
      ->check(CLI::IsMember({"stl", "ply", "obj"}));
  cmd->add_option("--height", args->height,
                  "Height of the printed part along +y, shell included, e.g. 60mm or 6cm (bare numbers are mm)");
  cmd->add_option("--scale", args->scale, "Millimetres per mesh unit (instead of --height)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--shell", args->shell, "Shell wall thickness, centred on the surface (default 1.5mm)");
  cmd->add_flag("--solid", args->solid,
                "Solid relief: the surface seen from +z extruded back to a flat plate");
  cmd->add_option("--base-plate", args->base_plate,
                  "With --solid: plate thickness behind the deepest point (default 3mm)");
  cmd->add_option("--voxel", args->voxel,
                  "Voxel size (default: height/600, finer when the shell or plate needs it)");
  cmd->add_option("--adaptivity", args->adaptivity,
                  "Mesh adaptivity 0..1: fewer triangles on flat parts (default 0)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--max-memory", args->max_memory, "Refuse when the estimate exceeds this (default 8GiB)");
  cmd->add_flag("--keep-holes", args->keep_holes, "With --solid: leave enclosed holes as through-holes");
  cmd->add_flag("--no-check", args->no_check, "Skip the printability check of the result");
  cmd->add_option("--min-shell", args->min_shell,
                  "Remove shells smaller than this fraction of the largest shell's volume (default 0.01)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--allow-shells", args->allow_shells,
                "Let the check pass with more than one separate part (enclosed cavities always pass)");
  add_threads_option(*cmd, args->threads);
  cmd->callback([cmd, args] {
    const bool bank_input = cmd->count("--skin") > 0 || cmd->count("--all") > 0;
    if (cmd->count("--shape") > 0 && cmd->count("--skin") == 0)
      throw CLI::ValidationError("--shape", "applies only to a bank input with --skin");
    for (const char* name : {"--exaggerate", "--center"})
      if (cmd->count(name) > 0 && !bank_input)
        throw CLI::ValidationError(name, "applies only to a bank input with --skin or --all");
    if (cmd->count("--center") > 0 && cmd->count("--exaggerate") == 0)
      throw CLI::ValidationError("--center", "applies only with --exaggerate");
    const int code = run_command("print", [&] {
      ThreadLimit limit(args->threads);
      if (args->all)
        run_print_all(*args);
      else
        run_print(*args);
    });
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace skinbank::cli
