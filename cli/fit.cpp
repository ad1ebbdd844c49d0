// skinbank fit: the base model only (method.md steps 1-4), written as a mesh (pipeline/fit.h).
#include <nlohmann/json.hpp>

#include <iomanip>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/fit.h"
#include "pipeline/operation_options.h"

namespace skinbank::cli {

void register_fit(CLI::App& app) {
  struct Options {
    std::filesystem::path output;
    std::optional<std::filesystem::path> template_mesh, template_landmarks;
    pipeline::FitJobOptions fit;
    int threads = 0;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("fit", "Fit the template to a scan and write the base model");
  cmd->add_option("scan", o->fit.scan, "Scan mesh (.ply, .obj, .stl)")->required()->check(input_file());
  cmd->add_option("-o,--output", o->output, "Base model mesh (.ply, .obj, .stl)")->required();
  add_template_options(*cmd, o->template_mesh, o->template_landmarks);
  add_table_options(*cmd, pipeline::fit_options(), o->fit);
  add_threads_option(*cmd, o->threads);
  cmd->add_flag("--json", o->json, "Print the summary as JSON");
  on_run(*cmd, "fit", [o] {
    ThreadLimit limit(o->threads);
    Progress progress("fitting", 0);
    const pipeline::FitScanResult s = pipeline::fit_scan(
        {pipeline::find_template(o->template_mesh, o->template_landmarks), o->fit, o->output}, progress);
    const pipeline::FitJobResult& r = s.fit;
    if (o->json) {
      say_json(nlohmann::json{{"output", o->output.string()},
                              {"base_vertex_count", r.fit.base.size()},
                              {"base_triangle_count", s.base_faces.size()},
                              {"landmarks", r.automatic ? "automatic" : "given"},
                              {"fit_check", pipeline::fit_check_json(r)},
                              {"fit_rms", r.distances.rms / r.scan_diagonal},
                              {"fit_max", r.distances.max / r.scan_diagonal},
                              {"refined_vertices", r.fit.projected},
                              {"kept_rbf_vertices", r.fit.kept},
                              {"proxy_triangles", r.proxy_triangles}});
      return;
    }
    std::ostringstream line;
    line << std::setprecision(4) << "wrote " << o->output.string() << ": base model " << r.fit.base.size()
         << " vertices, " << s.base_faces.size() << " triangles; landmarks "
         << (r.automatic ? "automatic" : "given") << "; fit RMS " << r.distances.rms / r.scan_diagonal
         << " / max " << r.distances.max / r.scan_diagonal << " of the scan diagonal; refined "
         << r.fit.projected << ", kept " << r.fit.kept;
    say(line.str());
    say("  " + pipeline::describe_fit(r));
  });
}

}  // namespace skinbank::cli
