// skinbank add: fit a scan, capture its 3D skin, store both in the bank (pipeline/add.h).
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/add.h"
#include "pipeline/operation_options.h"
#include "pipeline/summary.h"

namespace skinbank::cli {
namespace {

struct AddArgs {
  pipeline::AddOptions add;
  int threads = 0;
  bool json = false;
};

void run_add(const AddArgs& a) {
  pipeline::map_large_blocks();
  ThreadLimit limit(a.threads);
  Progress progress("opening bank", 0);
  const pipeline::AddResult r = pipeline::add(a.add, progress);
  if (a.json) {
    say_json(pipeline::add_json(a.add, r));
    return;
  }
  for (const std::string& line : pipeline::add_lines(a.add, r)) say(line);
}

}  // namespace

void register_add(CLI::App& app) {
  auto a = std::make_shared<AddArgs>();
  pipeline::AddOptions* o = &a->add;
  CLI::App* cmd = app.add_subcommand("add", "Fit a scan, capture its 3D skin and store it in a bank");
  cmd->add_option("bank", o->bank, "Bank file (created if missing)")->required();
  cmd->add_option("scan", o->scan, "Scan mesh (.ply, .obj, .stl)")->required()->check(input_file());
  add_table_options(*cmd, pipeline::add_options(), *o);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  add_threads_option(*cmd, a->threads);
  on_run(*cmd, "add", [a] { run_add(*a); });
}

}  // namespace skinbank::cli
