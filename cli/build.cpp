// skinbank build: many scans into one bank from a CSV manifest (pipeline/build.h). A failed row is
// reported on one line as it ends and the batch goes on; a summary table (or --json) at the end; exit
// 1 if any row failed.
#include <nlohmann/json.hpp>

#include <memory>

#include "cli/build_report.h"
#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/build.h"

namespace skinbank::cli {
namespace {

struct BuildArgs {
  pipeline::BuildOptions build;
  int threads = 0;
  bool json = false;
};

//! "8G", "512M", "1.5GiB", or a number of bytes. \throw CLI::ValidationError (a usage error).
std::uint64_t parse_bytes(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  std::string unit(end);
  for (char& c : unit) c = char(std::toupper(static_cast<unsigned char>(c)));
  if (unit.ends_with("IB")) unit.resize(unit.size() - 2);
  if (unit.ends_with("B")) unit.pop_back();
  const double scale = unit.empty()  ? 1
                       : unit == "K" ? 1 << 10
                       : unit == "M" ? 1 << 20
                       : unit == "G" ? 1 << 30
                                     : 0;
  if (end == text.c_str() || scale == 0 || !(v > 0))
    throw CLI::ValidationError("--max-memory", "'" + text + "' is not a size such as 8G or 512M");
  return std::uint64_t(v * scale);
}

std::string gib(std::uint64_t bytes) { return format_number(double(bytes) / double(1ull << 30), 3) + " GiB"; }

//! Returns the number of failed rows.
std::size_t run_build(BuildArgs& a) {
  pipeline::map_large_blocks();
  ThreadLimit limit(a.threads);
  pipeline::BuildResult r;
  {
    Progress progress("build", 0);
    r = pipeline::build(a.build, progress, [](const pipeline::BuildRowResult& row) {
      if (row.status == pipeline::RowStatus::Failed)
        say_error("skinbank: build: row " + std::to_string(row.line) + " (id " +
                  (row.id.empty() ? "-" : row.id) + "): " + row.error);
    });
  }
  if (a.json) {
    nlohmann::json j = build_json(r, a.build.bank);
    j["jobs"] = r.jobs;
    j["max_memory"] = r.max_memory;
    j["most_at_once"] = r.most_at_once;
    if (a.build.shard.count > 1)
      j["shard"] = std::to_string(a.build.shard.index) + "/" + std::to_string(a.build.shard.count);
    say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return r.failed;
  }
  say(build_table(r) + " (up to " + std::to_string(r.jobs) + " adds at once within " + gib(r.max_memory) +
      ")");
  return r.failed;
}

}  // namespace

void register_build(CLI::App& app) {
  auto a = std::make_shared<BuildArgs>();
  CLI::App* cmd = app.add_subcommand(
      "build", "Add the scans of a CSV manifest to a bank (resumable; a failed row does not stop the rest)");
  add_build_options(*cmd, a->build);
  cmd->add_flag("--replace", a->build.replace,
                "Replace a stored subject whose scan changed (default: that row fails)");
  cmd->add_option("--jobs", a->build.jobs, "Adds at once at most (default: the number of cores)")
      ->check(CLI::Range(1, 256));
  cmd->add_option_function<std::string>(
      "--max-memory", [a](const std::string& v) { a->build.max_memory = parse_bytes(v); },
      "Memory the adds running at once may need together, e.g. 8G (default: half the physical "
      "memory); a scan needing more runs alone");
  cmd->add_option_function<std::string>(
      "--shard",
      [a](const std::string& v) {
        try {
          a->build.shard = pipeline::parse_shard(v);
        } catch (const pipeline::OptionError& e) {
          throw CLI::ValidationError("--shard", e.problem());
        }
      },
      "K/N: build only shard K (0 <= K < N) of N, into BANK (a shard bank; `skinbank merge INDEX "
      "SHARD...` links the shards into one bank). Rows are dealt deterministically: sorted by "
      "scan size (vertex count), largest first, ties in manifest order, then dealt round robin, "
      "so shard K gets the rows at positions K, K+N, K+2N, ... of that list (e.g. a Slurm array "
      "task: --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)");
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  add_threads_option(*cmd, a->threads);
  cmd->callback([a] {
    std::size_t failed = 0;
    const int rc = run_command("build", [&] { failed = run_build(*a); });
    if (rc != 0 || failed != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace skinbank::cli
