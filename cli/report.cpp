// skinbank report: one HTML page showing a built bank at a glance (pipeline/report.h).
#include <nlohmann/json.hpp>

#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/report.h"

namespace skinbank::cli {

void register_report(CLI::App& app) {
  struct Args {
    pipeline::ReportOptions options;
    bool no_thumbnails = false;
    int threads = 0;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  pipeline::ReportOptions* o = &a->options;
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Write an HTML page of a bank: a picture and the fit of every subject, worst first, and the "
      "rows a build refused");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_option("-o,--output", o->output, "The page (.html); the pictures go into <name>_files/ beside it")
      ->required();
  cmd->add_option("--build-log", o->build_log,
                  "A build's JSON summary (skinbank build ... --json > build.json): its refused rows and why")
      ->check(input_file());
  cmd->add_option("--thumbnail", o->thumbnail, "Picture size in pixels (240)")->check(CLI::Range(32, 2048));
  cmd->add_flag("--no-thumbnails", a->no_thumbnails, "The page without pictures (fast)");
  cmd->add_option("--page-rows", o->page_rows, "Table rows per page (100)")->check(CLI::Range(1, 100000));
  add_threads_option(*cmd, a->threads);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  on_run(*cmd, "report", [a] {
    ThreadLimit limit(a->threads);
    Progress progress("report", 0);
    a->options.thumbnails = !a->no_thumbnails;
    const pipeline::ReportResult r = pipeline::write_report(a->options, progress);
    if (a->json) {
      say(nlohmann::json{{"output", a->options.output.string()},
                         {"pictures", r.folder.string()},
                         {"subjects", r.subjects},
                         {"with_warnings", r.warned},
                         {"refused", r.refused},
                         {"seconds", r.seconds}}
              .dump(2));
      return;
    }
    say("wrote " + a->options.output.string() + ": " + std::to_string(r.subjects) + " subjects (" +
        std::to_string(r.warned) + " with warnings), " + std::to_string(r.refused) + " refused rows, " +
        std::to_string(r.thumbnails) + " pictures in " + r.folder.string() + " in " +
        format_number(r.seconds, 3) + " s");
  });
}

}  // namespace skinbank::cli
