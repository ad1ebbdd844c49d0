// skinbank export: datasets out of a bank (pipeline/export.h): every subject's base model with an
// index (--bases), or a subject's displacement map (--displacement-map).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "core/errors.h"
#include "pipeline/export.h"
#include "pipeline/operation_options.h"

namespace skinbank::cli {
namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  pipeline::ExportBasesOptions bases_options;
  pipeline::DisplacementMapOptions map;
  bool bases = false;
  int threads = 0;
  bool json = false;
};

void export_bases(const ExportArgs& a) {
  const pipeline::ExportBasesOptions& o = a.bases_options;
  const std::string frame = o.frame == pipeline::BaseFrame::Scan ? "scan" : "normalized";
  const std::string format = o.format == pipeline::MeshFormat::Obj ? "obj" : "ply";
  Progress progress("exporting base models", 0);
  const pipeline::ExportBasesResult r = pipeline::export_bases(o, progress);
  if (a.json) {
    say(nlohmann::json{{"output", o.output.string()},
                       {"subjects", r.subjects},
                       {"triangle_count", r.triangles},
                       {"frame", frame},
                       {"format", format},
                       {"index", {(o.output / "index.csv").string(), (o.output / "index.json").string()}}}
            .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return;
  }
  say("wrote " + std::to_string(r.subjects.size()) + " base models (" + std::to_string(r.triangles) +
      " triangles each, " + frame + " frame) and index.csv, index.json to " + o.output.string());
}

void export_displacement_map(const ExportArgs& a) {
  const pipeline::DisplacementMapOptions& o = a.map;
  const std::string normal_map = o.normal_map.string();
  Progress progress("reading the skin", 0);
  const pipeline::DisplacementMapResult r = pipeline::export_displacement_map(o, progress);
  if (a.json) {
    nlohmann::json j{
        {"output", o.output.string()}, {"subject", o.subject},          {"size", r.size}, {"float", r.exr},
        {"covered_texels", r.covered}, {"sidecar", r.sidecar.string()}, {"d_min", r.min}, {"d_max", r.max}};
    if (!r.exr) j.update({{"offset", r.offset}, {"scale", r.scale}});
    j["normal_map"] = normal_map.empty() ? nlohmann::json() : nlohmann::json(normal_map);
    say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return;
  }
  if (!normal_map.empty())
    say("wrote " + normal_map + " (tangent-space normal map, OpenGL convention: +x along u, +y along v)");
  say("wrote " + o.output.string() + " (" + std::to_string(r.size) + "x" + std::to_string(r.size) +
      (r.exr ? ", float; " : ", 16-bit; ") + std::to_string(r.covered) + " texels covered) and " +
      r.sidecar.string());
  if (!r.exr)
    say("d = " + format_number(r.offset, 9) + " + " + format_number(r.scale, 9) + " * value; d in [" +
        format_number(r.min, 6) + ", " + format_number(r.max, 6) + "] scan units");
}

}  // namespace

void register_export(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand("export", "Export datasets from a bank: base models, displacement maps");
  cmd->add_option("bank", a->bases_options.bank, "Skin bank (.h5)")->required()->check(input_file());
  cmd->add_option("-o,--output", a->bases_options.output,
                  "Output folder (--bases), or .png (16-bit) / .exr (float) for --displacement-map")
      ->required();
  cmd->add_flag("--bases", a->bases,
                "Every subject's base model, one connectivity, with index.csv and index.json");
  add_table_options(*cmd, pipeline::export_bases_options(), a->bases_options);
  add_table_options(*cmd, pipeline::displacement_map_options(), a->map);
  add_threads_option(*cmd, a->threads);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  cmd->callback([cmd, a] {
    if (a->bases == (a->map.size > 0))
      throw CLI::ValidationError("--bases", "give one of --bases and --displacement-map");
    // The options of the other mode do not apply.
    const auto& other = a->bases ? pipeline::displacement_map_options().names(pipeline::kCommandLine)
                                 : pipeline::export_bases_options().names(pipeline::kCommandLine);
    for (const std::string& name : other)
      if (cmd->count("--" + pipeline::dashed(name)) > 0)
        throw CLI::ValidationError(
            "--" + pipeline::dashed(name),
            std::string("does not apply to ") + (a->bases ? "--bases" : "--displacement-map"));
    a->map.bank = a->bases_options.bank;
    a->map.output = a->bases_options.output;
    const int code = run_command("export", [&] {
      ThreadLimit limit(a->threads);
      if (a->bases)
        export_bases(*a);
      else
        export_displacement_map(*a);
    });
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace skinbank::cli
