// skinbank print: a scan (or any surface, or a face reconstituted from a bank) made into a closed mesh
// for 3D printing (pipeline/print.h), written as binary STL, PLY or OBJ.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "compute/print/print_units.h"
#include "core/errors.h"
#include "pipeline/bank_contents.h"
#include "pipeline/print.h"
#include "pipeline/subject_frames.h"

namespace skinbank::cli {
namespace {

struct PrintArgs {
  pipeline::PrintJobOptions options;
  bool allow_shells = false;
  bool json = false;
  int threads = 0;
  // `print bank.h5 --all [--subjects a,b] -o DIR/`: one file per subject, one after the other.
  bool all = false;
  std::string subjects, format = "stl";
};

std::string format_printf(const char* format, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

void run_print(const PrintArgs& a) {
  pipeline::PrintJobOptions o = a.options;
  o.exaggeration.check = false;  // a plain exaggeration of the bank face, as `reconstitute` without weights
  const std::string input = o.input.string(), output = o.output.string();

  Progress progress("reading", 0);
  pipeline::PrintJob job(o, progress);
  const print::MemoryEstimate& e = job.estimate();
  nlohmann::json j{{"input", input},
                   {"output", output},
                   {"vertex_count", job.vertices()},
                   {"face_records", job.face_records()},
                   {"scale_mm_per_unit", job.factor()},
                   {"voxel_mm", e.voxel_mm},
                   {"estimated_voxels", e.voxels},
                   {"estimated_bytes", e.bytes}};
  const auto line = [&](const std::string& text) {
    if (!a.json) say(text);
  };
  line(format_printf("input: %.0f vertices held, %.0f triangle records streamed, scale %.6g mm per unit",
                     double(job.vertices()), double(job.face_records()), job.factor()));
  line(format_printf("voxel %.4g mm, estimated %.0f active voxels, %.2f GiB", e.voxel_mm, e.voxels,
                     e.bytes / double(1ull << 30)));
  const pipeline::PrintOutcome out = job.run(progress);
  const print::PrintResult& r = out.result;
  if (r.islands_removed > 0)
    line(format_printf("dropped %.0f footprint columns of small islands", double(r.islands_removed)));
  if (r.shells_removed > 0)
    line(format_printf(
        "removed %.0f small shells (%.0f triangles, %.3g mm^3 in all): below --min-shell of the "
        "largest shell's volume",
        double(r.shells_removed), double(r.shell_triangles_removed), r.shell_volume_removed));
  if (r.holes_filled > 0)
    line(format_printf("closed %.0f footprint columns of holes", double(r.holes_filled)));
  line(format_printf("meshed %.0f active voxels into %.0f triangles", double(r.active_voxels),
                     double(r.mesh.faces.size())));
  line("wrote " + output + format_printf(" (%.1f s)", out.seconds));
  j.update({{"islands_removed", r.islands_removed},
            {"shells_removed", r.shells_removed},
            {"holes_filled", r.holes_filled},
            {"active_voxels", r.active_voxels},
            {"triangle_count", r.mesh.faces.size()},
            {"seconds", out.seconds}});
  if (!out.check) {
    if (a.json) say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return;
  }
  const print::PrintCheck& c = *out.check;
  line(format_printf("size %.2f x %.2f x %.2f mm", c.bounds.hi.x - c.bounds.lo.x,
                     c.bounds.hi.y - c.bounds.lo.y, c.bounds.hi.z - c.bounds.lo.z));
  line(format_printf("volume %.1f mm^3 (%.2f cm^3), surface area %.1f mm^2", c.volume, c.volume / 1000.0,
                     c.area));
  line(format_printf("shells %.0f, boundary edges %.0f, non-manifold edges %.0f", double(c.shells),
                     double(c.boundary_edges), double(c.nonmanifold_edges)));
  line(format_printf("misoriented edges %.0f, self-intersecting pairs %.0f, degenerate triangles %.0f",
                     double(c.misoriented_edges), double(c.self_intersections),
                     double(c.degenerate_triangles)));
  j["check"] = {
      {"size_mm",
       {c.bounds.hi.x - c.bounds.lo.x, c.bounds.hi.y - c.bounds.lo.y, c.bounds.hi.z - c.bounds.lo.z}},
      {"volume_mm3", c.volume},
      {"area_mm2", c.area},
      {"shells", c.shells},
      {"parts", out.parts},
      {"cavities", out.cavities},
      {"boundary_edges", c.boundary_edges},
      {"nonmanifold_edges", c.nonmanifold_edges},
      {"misoriented_edges", c.misoriented_edges},
      {"self_intersecting_pairs", c.self_intersections},
      {"degenerate_triangles", c.degenerate_triangles},
      {"printable", c.printable()}};
  if (out.shells.size() > 1) {
    std::string list;
    for (std::size_t k = 0; k < std::min<std::size_t>(out.shells.size(), 5); ++k)
      list += (k ? ", " : "") + format_printf("%.4g mm^3 (%.0f triangles)", out.shells[k].volume,
                                              double(out.shells[k].triangles));
    line(format_printf("%.0f separate parts, %.0f enclosed cavities; shell volumes ", double(out.parts),
                       double(out.cavities)) +
         list + (out.shells.size() > 5 ? ", ..." : "") + " (negative: a cavity)");
  }
  if (a.json) say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
  if (!c.printable())
    throw Error("the result failed the printability check (see above); it was written anyway");
  if (out.parts > 1 && !a.allow_shells)
    throw Error(
        format_printf("the result has %.0f separate parts (see above; --allow-shells accepts them, "
                      "a larger --min-shell removes small ones); it was written anyway",
                      double(out.parts)));
  if (out.parts > 1)
    line("check passed: closed, consistently oriented, no self-intersections (several parts allowed)");
  else if (out.cavities > 0)
    line(format_printf(
        "check passed: one closed part, hollow (%.0f enclosed cavities), consistently oriented, no "
        "self-intersections",
        double(out.cavities)));
  else
    line("check passed: one closed shell, consistently oriented, no self-intersections");
}

//! Prints every listed subject of the bank (all when none are listed) into the output folder, one at
//! a time, so that memory is that of one print; a subject that fails is reported and the others go on.
void run_print_all(const PrintArgs& a) {
  std::vector<std::string> ids = pipeline::split_list(a.subjects);
  if (ids.empty()) ids = pipeline::list_subjects(a.options.input);
  if (ids.empty()) throw InvalidInput(a.options.input.string() + ": the bank holds no subjects");
  const std::filesystem::path dir = a.options.output;
  std::filesystem::create_directories(dir);
  std::size_t failed = 0;
  for (const std::string& id : ids) {
    PrintArgs one = a;
    one.all = false;
    one.options.skin = id;
    one.options.output = dir / (id + "." + a.format);
    say("subject " + id + " -> " + one.options.output.string());
    try {
      run_print(one);
    } catch (const Error& e) {
      ++failed;
      say("subject " + id + ": " + e.what());
    }
  }
  if (failed > 0)
    throw Error(std::to_string(failed) + " of " + std::to_string(ids.size()) +
                " subjects failed (see above)");
  say("printed " + std::to_string(ids.size()) + " subjects into " + dir.string());
}

}  // namespace

void register_print(CLI::App& app) {
  auto args = std::make_shared<PrintArgs>();
  CLI::App* cmd =
      app.add_subcommand("print", "Make a closed mesh for 3D printing (shell or solid relief), in mm");
  cmd->add_option("input", args->options.input, "Surface mesh (.ply, .obj, .stl) or a bank (.h5) with --skin")
      ->required()
      ->check(input_file());
  cmd->add_option("-o,--output", args->options.output,
                  "Output mesh: .stl (binary), .ply or .obj (a folder with --all)")
      ->required();
  add_table_options(*cmd, pipeline::print_options(), args->options);
  cmd->add_flag("--all", args->all,
                "Bank input: print every subject (or --subjects) into the folder -o, one by one");
  cmd->add_option("--subjects", args->subjects, "With --all: subject ids, comma-separated (default: all)");
  cmd->add_option("--format", args->format, "With --all: stl (default), ply or obj")
      ->check(CLI::IsMember({"stl", "ply", "obj"}));
  cmd->add_flag("--allow-shells", args->allow_shells,
                "Let the check pass with more than one separate part (enclosed cavities always pass)");
  cmd->add_flag("--json", args->json, "Print the summary as JSON");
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
    for (const char* name : {"--skin", "--shape"})
      if (cmd->count("--all") > 0 && cmd->count(name) > 0)
        throw CLI::ValidationError(name, "does not apply to --all (each subject's own skin is printed)");
    for (const char* name : {"--subjects", "--format"})
      if (cmd->count(name) > 0 && cmd->count("--all") == 0)
        throw CLI::ValidationError(name, "applies only with --all");
    if ((cmd->count("--height") > 0) == (cmd->count("--scale") > 0))
      throw CLI::ValidationError("--height", "give exactly one of --height and --scale");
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
