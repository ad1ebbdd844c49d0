// skinbank export: datasets out of a bank (pipeline/export.h): every subject's base model with an
// index (--bases), or a subject's displacement map (--displacement-map).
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
  Progress progress("exporting base models", 0);
  const pipeline::ExportBasesResult r = pipeline::export_bases(a.bases_options, progress);
  if (a.json)
    say_json(pipeline::export_bases_json(a.bases_options, r));
  else
    say(pipeline::export_bases_line(a.bases_options, r));
}

void export_displacement_map(const ExportArgs& a) {
  Progress progress("reading the skin", 0);
  const pipeline::DisplacementMapResult r = pipeline::export_displacement_map(a.map, progress);
  if (a.json)
    say_json(pipeline::displacement_map_json(a.map, r));
  else
    for (const std::string& line : pipeline::displacement_map_lines(a.map, r)) say(line);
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
