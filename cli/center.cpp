// skinbank center: the bank's center face written as a mesh; skinbank regions: the template-side
// regions file that steers exaggeration (pipeline/center.h, docs/regions.md).
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/center.h"
#include "pipeline/operation_options.h"

namespace skinbank::cli {

void register_center(CLI::App& app) {
  struct Options {
    pipeline::CenterOptions center;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd =
      app.add_subcommand("center", "Write the center face (mean base model) of all or chosen subjects");
  cmd->add_option("bank", o->center.bank, "Bank file")->required()->check(input_file());
  add_table_options(*cmd, pipeline::center_options(), o->center);
  cmd->add_option("-o,--output", o->center.output, "Output mesh (.ply, .obj, .stl)")->required();
  cmd->add_flag("--json", o->json, "Print the summary as JSON");
  on_run(*cmd, "center", [o] {
    Progress progress("center face", 0);
    const pipeline::CenterResult r = pipeline::center(o->center, progress);
    if (o->json)
      say_json(pipeline::center_json(o->center, r));
    else
      say(pipeline::center_line(o->center, r));
  });
}

void register_regions(CLI::App& app) {
  struct Options {
    std::filesystem::path bank, output;
    RegionGrowthOptions growth;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "regions", "Write the template's face regions (nose, chin, brow, cheeks, mouth, eyes, jaw) as JSON");
  cmd->add_option("bank", o->bank, "Bank file (its template and feature points)")
      ->required()
      ->check(input_file());
  cmd->add_option("-o,--output", o->output, "Regions file (.json)")->required();
  add_table_options(*cmd, pipeline::regions_options(), o->growth);
  cmd->add_flag("--json", o->json, "Print the summary as JSON");
  on_run(*cmd, "regions", [o] {
    const pipeline::RegionsResult r = pipeline::write_regions(o->bank, o->output, o->growth);
    if (o->json)
      say_json(pipeline::regions_json(o->output, r));
    else
      say(pipeline::regions_line(o->output, r));
  });
}

}  // namespace skinbank::cli
