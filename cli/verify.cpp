// skinbank verify: reads a whole bank and checks it, then the round trip of every subject
// (pipeline/verify.h). Exit 0 only when everything holds; otherwise one line per problem, naming the
// subject and the dataset, and exit 1.
#include <nlohmann/json.hpp>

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
  if (o.json) {
    nlohmann::json problems = nlohmann::json::array();
    for (const auto& p : report.problems)
      problems.push_back({{"subject", p.subject}, {"dataset", p.dataset}, {"problem", p.message}});
    say(nlohmann::json{{"bank", o.bank.string()},
                       {"ok", report.ok()},
                       {"subjects", report.subjects},
                       {"subjects_reconstituted", result.reconstituted},
                       {"datasets_read", report.datasets},
                       {"bytes_read", report.bytes},
                       {"problems", problems},
                       {"notes", report.notes},
                       {"forced", result.forced}}
            .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
  } else {
    for (const auto& p : report.problems) say(o.bank.string() + ": " + store::format_problem(p));
    for (const auto& n : report.notes) say(o.bank.string() + ": note: " + n);
    if (report.ok())
      say(o.bank.string() + ": ok: " + std::to_string(report.subjects) + " subjects (" +
          std::to_string(result.reconstituted) + " reconstituted to their vertex counts), " +
          std::to_string(report.datasets) + " datasets, " + std::to_string(report.bytes) +
          " bytes read, every checksum and range check passed");
  }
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
  cmd->callback([o] {
    const int rc = run_command("verify", [&] { run_verify(*o); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
