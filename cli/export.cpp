// skinbank export: datasets out of a bank (pipeline/export.h): every subject's base model with an
// index (--bases), or a subject's displacement map (--displacement-map).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "cli/common.h"
#include "compute/core/errors.h"
#include "pipeline/export.h"
#include "pipeline/subject_frames.h"

namespace skinbank::cli {
namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  std::string bank;
  std::string output;
  bool bases = false;
  std::string frame = "normalized";
  std::string subjects;  // comma-separated; empty = all
  std::string format = "ply";
  std::string subject;
  std::uint32_t displacement_map = 0;
  std::uint32_t padding = 4;
  fs::path template_obj;
  std::string normal_map;  // --normal-map FILE.png
  int threads = 0;
  bool json = false;
};

void export_bases(const ExportArgs& a) {
  pipeline::ExportBasesOptions o;
  o.frame = pipeline::parse_base_frame(a.frame);
  o.format = pipeline::parse_mesh_format(a.format);
  o.bank = a.bank;
  o.output = a.output;
  o.subjects = pipeline::split_list(a.subjects);
  Progress progress("exporting base models", 0);
  const pipeline::ExportBasesResult r = pipeline::export_bases(o, progress);
  if (a.json) {
    say(nlohmann::json{{"output", o.output.string()},
                       {"subjects", r.subjects},
                       {"triangle_count", r.triangles},
                       {"frame", a.frame},
                       {"format", a.format},
                       {"index", {(o.output / "index.csv").string(), (o.output / "index.json").string()}}}
            .dump(2));
    return;
  }
  say("wrote " + std::to_string(r.subjects.size()) + " base models (" + std::to_string(r.triangles) +
      " triangles each, " + a.frame + " frame) and index.csv, index.json to " + o.output.string());
}

void export_displacement_map(const ExportArgs& a) {
  pipeline::DisplacementMapOptions o;
  o.bank = a.bank;
  o.output = a.output;
  o.subject = a.subject;
  o.size = a.displacement_map;
  o.padding = a.padding;
  o.template_obj = a.template_obj;
  o.normal_map = a.normal_map;
  Progress progress("reading the skin", 0);
  const pipeline::DisplacementMapResult r = pipeline::export_displacement_map(o, progress);
  if (a.json) {
    nlohmann::json j{
        {"output", o.output.string()}, {"subject", a.subject},          {"size", r.size}, {"float", r.exr},
        {"covered_texels", r.covered}, {"sidecar", r.sidecar.string()}, {"d_min", r.min}, {"d_max", r.max}};
    if (!r.exr) j.update({{"offset", r.offset}, {"scale", r.scale}});
    j["normal_map"] = a.normal_map.empty() ? nlohmann::json() : nlohmann::json(a.normal_map);
    say(j.dump(2));
    return;
  }
  if (!a.normal_map.empty())
    say("wrote " + a.normal_map + " (tangent-space normal map, OpenGL convention: +x along u, +y along v)");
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
  cmd->add_option("bank", a->bank, "Skin bank (.h5)")->required()->check(input_file());
  cmd->add_option("-o,--output", a->output,
                  "Output folder (--bases), or .png (16-bit) / .exr (float) for --displacement-map")
      ->required();
  cmd->add_flag("--bases", a->bases,
                "Every subject's base model, one connectivity, with index.csv and index.json");
  cmd->add_option("--frame", a->frame, "--bases: normalized (the template's frame, default) or scan")
      ->check(CLI::IsMember({"normalized", "scan"}));
  cmd->add_option("--subjects", a->subjects, "--bases: subject ids, comma-separated (default: all)");
  cmd->add_option("--format", a->format, "--bases: ply (default) or obj")
      ->check(CLI::IsMember({"ply", "obj"}));
  cmd->add_option("--subject", a->subject, "--displacement-map: the subject whose skin is baked");
  cmd->add_option("--displacement-map", a->displacement_map, "Bake a displacement map of N x N texels")
      ->check(CLI::Range(1, 32768));
  cmd->add_option("--normal-map", a->normal_map,
                  "--displacement-map: also write the scan's tangent-space normal map (8-bit RGB PNG) here");
  cmd->add_option("--padding", a->padding, "--displacement-map: texels padded around the covered region (4)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--template", a->template_obj,
                  "--displacement-map: the bank's template OBJ with its texture coordinates "
                  "(default: canonical_face_model.obj of the data folder)")
      ->check(input_file());
  add_threads_option(*cmd, a->threads);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  cmd->callback([a] {
    if (a->bases == (a->displacement_map > 0))
      throw CLI::ValidationError("--bases", "give one of --bases and --displacement-map");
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
