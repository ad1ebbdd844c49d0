// skinbank center: the bank's center face written as a mesh; skinbank regions: the template-side
// regions file that steers exaggeration (pipeline/center.h, docs/regions.md).
#include <nlohmann/json.hpp>

#include <iomanip>
#include <memory>
#include <sstream>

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
  cmd->callback([o] {
    const int rc = run_command("center", [&] {
      const pipeline::CenterResult r = pipeline::center(o->center);
      const std::string& frame = o->center.frame;
      if (o->json) {
        say(nlohmann::json{{"output", o->center.output.string()},
                           {"subjects", r.subjects},
                           {"vertex_count", r.vertices},
                           {"triangle_count", r.triangles},
                           {"frame", frame.empty() ? "template" : frame},
                           {"provenance", r.provenance}}
                .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
        return;
      }
      std::string names;
      for (const std::string& id : r.subjects) names += (names.empty() ? "" : ",") + id;
      say("wrote " + o->center.output.string() + ": center face of " + std::to_string(r.subjects.size()) +
          " subjects (" + names + "), " + std::to_string(r.vertices) + " vertices, " +
          std::to_string(r.triangles) + " triangles, " +
          (frame.empty() ? std::string("template frame") : "frame of '" + frame + "'"));
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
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
  cmd->callback([o] {
    const int rc = run_command("regions", [&] {
      const FaceRegions regions = pipeline::write_regions(o->bank, o->output, o->growth).regions;
      if (o->json) {
        nlohmann::json members = nlohmann::json::object();
        for (std::size_t r = 0; r < regions.names.size(); ++r)
          members[regions.names[r]] = regions.members[r].size();
        say(nlohmann::json{{"output", o->output.string()},
                           {"template_vertices", regions.template_vertices},
                           {"regions", members},
                           {"falloff", regions.falloff}}
                .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
        return;
      }
      std::ostringstream s;
      s << "wrote " << o->output.string() << ":";
      std::size_t assigned = 0;
      for (std::size_t r = 0; r < regions.names.size(); ++r) {
        s << " " << regions.names[r] << " " << regions.members[r].size() << ",";
        assigned += regions.members[r].size();
      }
      s << " default " << (regions.template_vertices - assigned) << " template vertices; falloff "
        << std::setprecision(4) << regions.falloff << " template units";
      say(s.str());
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
