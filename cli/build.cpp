// skinbank build: many scans into one bank from a CSV manifest (pipeline/build.h). A failed row is
// reported on one line as it ends and the batch goes on; a summary table (or --json) at the end; exit
// 1 if any row failed.
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/build.h"
#include "pipeline/operation_options.h"
#include "pipeline/summary.h"

namespace skinbank::cli {
namespace {

struct BuildArgs {
  pipeline::BuildOptions build;
  int threads = 0;
  bool json = false;
};

std::string gib(std::uint64_t bytes) { return format_number(double(bytes) / double(1ull << 30), 3) + " GiB"; }

//! Returns the number of failed rows.
std::size_t run_build(BuildArgs& a) {
  pipeline::map_large_blocks();
  ThreadLimit limit(a.threads);
  pipeline::BuildResult r;
  {
    Progress progress("build", 0, "skinbank: build: ");
    r = pipeline::build(a.build, progress);
  }
  if (a.json) {
    say_json(pipeline::build_json(a.build, r));
    return r.failed;
  }
  say(pipeline::build_table(r) + " (up to " + std::to_string(r.jobs) + " adds at once within " +
      gib(r.max_memory) + ")");
  return r.failed;
}

}  // namespace

void register_build(CLI::App& app) {
  auto a = std::make_shared<BuildArgs>();
  CLI::App* cmd = app.add_subcommand(
      "build", "Add the scans of a CSV manifest to a bank (resumable; a failed row does not stop the rest)");
  add_build_options(*cmd, a->build);
  add_table_options(*cmd, pipeline::build_options(), a->build);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  add_threads_option(*cmd, a->threads);
  cmd->callback([a] {
    std::size_t failed = 0;
    const int rc = run_command("build", [&] { failed = run_build(*a); });
    if (rc != 0 || failed != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace skinbank::cli
