// skinbank reconstitute: a skin on a base model (its own, exaggerated, or another subject's), streamed
// to a mesh file (pipeline/reconstitute.h).
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/operation_options.h"
#include "pipeline/reconstitute.h"
#include "pipeline/summary.h"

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
  const pipeline::ReconstituteResult r = pipeline::reconstitute_to_file(o, progress);
  if (a.json) {
    say_json(pipeline::reconstitute_json(o, r));
    return;
  }
  say(pipeline::reconstitute_text(o, r));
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
