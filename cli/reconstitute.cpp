// skinbank reconstitute: a skin on a base model (its own, exaggerated, or another subject's), streamed
// to a mesh file (pipeline/reconstitute.h).
#include <nlohmann/json.hpp>

#include <iomanip>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/operation_options.h"
#include "pipeline/reconstitute.h"

namespace skinbank::cli {
namespace {

struct ReconstituteArgs {
  pipeline::ReconstituteOptions options;
  int threads = 0;
  bool json = false;
};

void run_reconstitute(const ReconstituteArgs& a) {
  ThreadLimit limit(a.threads);
  pipeline::ReconstituteOptions o = a.options;
  Progress progress("reconstituting", 0);
  const pipeline::ReconstituteSummary r = pipeline::reconstitute_to_file(o, progress);
  const pipeline::ExaggerationReport& exaggeration = r.exaggeration;
  if (a.json) {
    say(nlohmann::json{
        {"output", o.output.string()},
        {"vertex_count", r.vertices},
        {"unmapped_count", r.unmapped},
        {"triangle_count", r.triangles},
        {"triangles_dropped", r.triangles_dropped},
        {"corrected", r.corrected},
        {"stages", r.stages},
        {"holes", r.holes},
        {"outside", r.outside},
        {"vertices_dropped", r.vertices_dropped},
        {"clusters", r.clusters},
        {"fallbacks", r.fallbacks},
        {"seconds", r.seconds},
        {"provenance", r.provenance},
        {"self_intersecting_pairs", exaggeration.checked ? exaggeration.safe.pairs : 0},
        {"largest_safe_exaggeration",
         exaggeration.checked ? nlohmann::json(exaggeration.safe.largest_safe) : nlohmann::json()}}
            .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return;
  }
  std::ostringstream s;
  s << std::setprecision(3);
  if (r.corrected) {
    s << "wrote " << o.output.string() << ": " << r.vertices << " vertices, " << r.triangles << " of "
      << (r.triangles + r.triangles_dropped) << " triangles in " << r.seconds << " s\n  " << r.holes
      << " unmapped vertices placed by detail correction (" << r.clusters << " clusters, " << r.fallbacks
      << " by mean displacement only); ";
    if (o.outside == pipeline::Outside::Crop)
      s << "outside the template cropped: " << r.vertices_dropped << " vertices, " << r.triangles_dropped
        << " triangles left out";
    else
      s << r.outside << " outside the template moved with the base model";
  } else {
    s << "wrote " << o.output.string() << ": " << r.vertices << " vertices (" << r.unmapped
      << " unmapped, at their stored position), " << r.triangles << " of "
      << (r.triangles + r.triangles_dropped) << " triangles (" << r.triangles_dropped
      << " touching unmapped vertices left out; the subject has no"
      << " correction data) in " << r.seconds << " s";
  }
  say(s.str());
}

}  // namespace

void register_reconstitute(CLI::App& app) {
  auto a = std::make_shared<ReconstituteArgs>();
  pipeline::ReconstituteOptions* o = &a->options;
  CLI::App* cmd = app.add_subcommand("reconstitute", "Rebuild a face from a bank skin on a base model");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  add_table_options(*cmd, pipeline::reconstitute_options(), *o);
  cmd->get_option("--skin")->required();
  cmd->add_option("-o,--output", o->output, "Output mesh (.ply, .obj, .stl)")->required();
  cmd->add_option_function<std::string>(
         "--texture", [o](const std::string& v) { o->texture = stream::parse_texture_output(v); },
         "The skin's texture image beside an output whose material names it: copy, link or none (copy)")
      ->check(CLI::IsMember({"copy", "link", "none"}));
  add_threads_option(*cmd, a->threads);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  cmd->callback([cmd, a] {
    check_exaggeration_usage(*cmd);
    const int rc = run_command("reconstitute", [&] { run_reconstitute(*a); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
