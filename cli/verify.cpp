// skinbank verify: reads a whole bank and checks it, then the round trip of every subject
// (pipeline/verify.h). Exit 0 only when everything holds; otherwise one line per problem, naming the
// subject and the dataset, and exit 1.
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/verify.h"

namespace skinbank::cli {
namespace {

struct Options {
  std::filesystem::path bank;
  bool json = false;
  int threads = 0;
};

void run_verify(const Options& o) {
  ThreadLimit limit(o.threads);
  pipeline::VerifyResult result;
  {
    Progress progress("verifying " + o.bank.filename().string(), 0);
    result = pipeline::verify(o.bank, progress);
  }
  const store::VerifyReport& report = result.report;
  if (o.json)
    say_json(pipeline::verify_json(o.bank, result));
  else
    for (const std::string& line : pipeline::verify_lines(o.bank, result)) say(line);
  if (!report.ok())
    throw StoreError(o.bank.string() + ": " + std::to_string(report.problems.size()) +
                     (report.problems.size() == 1 ? " problem" : " problems") + " found");
}

}  // namespace

void register_verify(CLI::App& app) {
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "verify",
      "Read a whole bank and check it: layout version, every checksum, value ranges, counts, and "
      "that each subject reconstitutes its scan's vertex count");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_flag("--json", o->json, "Print the report as JSON");
  add_threads_option(*cmd, o->threads);
  on_run(*cmd, "verify", [o] { run_verify(*o); });
}

}  // namespace skinbank::cli
