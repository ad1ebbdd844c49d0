// The summary of a build (cli/build_report.h).
#include "cli/build_report.h"

#include <iomanip>
#include <sstream>

#include "cli/common.h"
#include "stream/message_text.h"

namespace skinbank::cli {
namespace {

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

}  // namespace

nlohmann::json build_json(const pipeline::BuildResult& r, const std::filesystem::path& bank) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : r.rows) rows.push_back(row_json(row));
  return {{"bank", bank.string()}, {"rows", rows},       {"added", r.added},    {"replaced", r.replaced},
          {"skipped", r.skipped},  {"failed", r.failed}, {"seconds", r.seconds}};
}

std::string build_table(const pipeline::BuildResult& r) {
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
    << " skipped, " << r.failed << " failed in " << format_number(r.seconds, 4) << " s";
  return t.str();
}

}  // namespace skinbank::cli
