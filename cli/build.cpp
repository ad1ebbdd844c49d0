// skinbank build: many scans into one bank from a CSV manifest (pipeline/build.h). A failed row is
// reported on one line as it ends and the batch goes on; a summary table (or --json) at the end; exit
// 1 if any row failed.
#include <nlohmann/json.hpp>

#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/build.h"
#include "stream/message_text.h"

namespace skinbank::cli {
namespace {

struct BuildArgs {
  pipeline::BuildOptions build;
  std::string max_memory;
  int threads = 0;
  bool json = false;
};

//! "8G", "512M", "1.5GiB", or a number of bytes. \throw InvalidInput.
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
    throw InvalidInput("--max-memory '" + text + "' is not a size such as 8G or 512M");
  return std::uint64_t(v * scale);
}

std::string gib(std::uint64_t bytes) { return format_number(double(bytes) / double(1ull << 30), 3) + " GiB"; }

nlohmann::json row_json(const pipeline::BuildRowResult& r) {
  nlohmann::json j = {{"line", r.line},
                      {"id", r.id},
                      {"scan", r.scan.string()},
                      {"status", pipeline::row_status_name(r.status)},
                      {"estimated_bytes", r.estimated_bytes},
                      {"seconds", r.seconds}};
  if (r.status == pipeline::RowStatus::Failed) j["error"] = r.error;
  if (r.result) {
    j["vertex_count"] = r.result->info.vertex_count;
    j["triangle_count"] = r.result->info.triangle_count;
    j["mapped_count"] = r.result->info.mapped_count;
    j["fit_rms"] = r.result->info.fit_rms;
    j["fit_quality"] = r.result->info.fit_quality;
  }
  return j;
}

//! Returns the number of failed rows.
std::size_t run_build(BuildArgs& a) {
  pipeline::map_large_blocks();
  ThreadLimit limit(a.threads);
  if (!a.max_memory.empty()) a.build.max_memory = parse_bytes(a.max_memory);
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
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& row : r.rows) rows.push_back(row_json(row));
    say(nlohmann::json{{"bank", a.build.bank.string()},
                       {"rows", rows},
                       {"added", r.added},
                       {"replaced", r.replaced},
                       {"skipped", r.skipped},
                       {"failed", r.failed},
                       {"jobs", r.jobs},
                       {"max_memory", r.max_memory},
                       {"most_at_once", r.most_at_once},
                       {"seconds", r.seconds}}
            .dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
    return r.failed;
  }
  std::ostringstream t;
  t << std::left << std::setw(6) << "line" << std::setw(24) << "id" << std::setw(10) << "status" << std::right
    << std::setw(12) << "vertices" << std::setw(12) << "fit RMS" << std::setw(9) << "s"
    << "  note\n";
  for (const auto& row : r.rows) {
    const bool has = row.result.has_value();
    t << std::left << std::setw(6) << row.line << std::setw(24) << (row.id.empty() ? "-" : row.id)
      << std::setw(10)
      << (row.status == pipeline::RowStatus::Failed ? "FAILED" : pipeline::row_status_name(row.status))
      << std::right << std::setw(12) << (has ? std::to_string(row.result->info.vertex_count) : "-")
      << std::setw(12) << (has ? format_number(row.result->info.fit_rms, 3) : "-") << std::setw(9)
      << (has ? format_number(row.seconds, 3) : "-") << "  "
      << (row.status == pipeline::RowStatus::Failed ? stream::printable_message(row.error) : "") << "\n";
  }
  t << r.rows.size() << " rows: " << r.added << " added, " << r.replaced << " replaced, " << r.skipped
    << " skipped, " << r.failed << " failed in " << format_number(r.seconds, 4) << " s (up to " << r.jobs
    << " adds at once within " << gib(r.max_memory) << ")";
  say(t.str());
  return r.failed;
}

}  // namespace

void register_build(CLI::App& app) {
  auto a = std::make_shared<BuildArgs>();
  pipeline::AddOptions* d = &a->build.defaults;
  CLI::App* cmd = app.add_subcommand(
      "build", "Add the scans of a CSV manifest to a bank (resumable; a failed row does not stop the rest)");
  cmd->add_option("bank", a->build.bank, "Bank file (created if missing)")->required();
  cmd->add_option("--manifest", a->build.manifest,
                  "CSV with a header: id,scan and any of landmarks, up, front, stages, unit, force, "
                  "domain_levels, simplified_triangles, simplified_levels (paths relative to the manifest)")
      ->required()
      ->check(input_file());
  cmd->add_flag("--replace", a->build.replace,
                "Replace a stored subject whose scan changed (default: that row fails)");
  cmd->add_option("--jobs", a->build.jobs, "Adds at once at most (default: the number of cores)")
      ->check(CLI::Range(1, 256));
  cmd->add_option("--max-memory", a->max_memory,
                  "Memory the adds running at once may need together, e.g. 8G (default: half the physical "
                  "memory); a scan needing more runs alone");
  add_template_options(*cmd, d->template_mesh, d->template_landmarks, "Template mesh for a new bank");
  cmd->add_option("--stages", d->stages, "Default of the stages column (1)")->check(CLI::IsMember({1, 2}));
  cmd->add_option("--domain-levels", d->domain_levels, "Default of the domain_levels column (2)")
      ->check(CLI::Range(0, 4));
  cmd->add_flag("--force", d->fit.force,
                "Default of the force column: keep fits that fail the quality check");
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  add_threads_option(*cmd, a->threads);
  cmd->callback([a] {
    std::size_t failed = 0;
    const int rc = run_command("build", [&] { failed = run_build(*a); });
    if (rc != 0 || failed != 0) throw CLI::RuntimeError(1);
  });
}

}  // namespace skinbank::cli
