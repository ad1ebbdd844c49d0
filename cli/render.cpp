// skinbank render: pictures of meshes or of a bank's subjects as one PNG (pipeline/render.h).
#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "core/errors.h"
#include "pipeline/operation_options.h"
#include "pipeline/render.h"

namespace skinbank::cli {
namespace {

struct RenderArgs {
  pipeline::RenderPictureOptions options;
  int threads = 0;
  bool json = false;
};

void run_render(const RenderArgs& args) {
  const ThreadLimit limit(args.threads);
  const pipeline::RenderPictureOptions& o = args.options;
  Progress progress("reading", 0);
  const pipeline::RenderPictureResult r = pipeline::render_picture(o, progress);
  if (!args.json)
    for (const auto& c : r.chunked)
      say("rendered " + c.name + " from " + std::to_string(c.chunks) + " chunk" + (c.chunks == 1 ? "" : "s") +
          " of up to " + std::to_string(c.chunk_triangles) + " triangles");
  if (args.json) {
    say_json(nlohmann::json{{"output", o.output.string()},
                            {"width", r.width},
                            {"height", r.height},
                            {"pictures", r.pictures},
                            {"seconds", r.seconds}});
    return;
  }
  char line[512];
  std::snprintf(line, sizeof line, "wrote %s (%ux%u, %zu picture%s, %.2f s)", o.output.c_str(), r.width,
                r.height, r.pictures, r.pictures == 1 ? "" : "s", r.seconds);
  say(line);
}

}  // namespace

void register_render(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd =
      app.add_subcommand("render", "Render meshes to a PNG picture (shaded, heat map, landmarks, sheets)");
  cmd->add_option("meshes", args->options.inputs, "Mesh files (.ply, .obj, .stl), or one skin bank (.h5)")
      ->required()
      ->check(input_file());
  cmd->add_option("-o,--output", args->options.output, "Output PNG")->required();
  add_table_options(*cmd, pipeline::render_options(), args->options);
  cmd->add_flag("--json", args->json, "Print the summary as JSON");
  add_threads_option(*cmd, args->threads);
  cmd->callback([cmd, args] {
    if (cmd->count("--heat") + cmd->count("--heat-diff") + cmd->count("--heat-distance") > 1)
      throw CLI::ValidationError("--heat", "--heat, --heat-diff and --heat-distance exclude each other");
    const int code = run_command("render", [&] { run_render(*args); });
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace skinbank::cli
