// The summaries of the operations' results (pipeline/summary.h).
#include "pipeline/summary.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "stream/message_text.h"

namespace skinbank::pipeline {
namespace {

nlohmann::json row_json(const BuildRowResult& r) {
  nlohmann::json j = {{"line", r.line},
                      {"id", r.id},
                      {"scan", r.scan.string()},
                      {"status", row_status_name(r.status)},
                      {"estimated_bytes", r.estimated_bytes},
                      {"seconds", r.seconds}};
  if (r.status == RowStatus::Failed) j["error"] = r.error;
  if (r.result) {
    j["vertex_count"] = r.result->info.vertex_count;
    j["triangle_count"] = r.result->info.triangle_count;
    j["mapped_count"] = r.result->info.mapped_count;
    j["fit_rms"] = r.result->info.fit_rms;
    j["fit_quality"] = r.result->info.fit_quality;
  }
  return j;
}

nlohmann::json number_or_null(double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); }

// The fit-quality figure as list shows it: the number, "forced" when stored past a failed check, "-"
// for subjects stored before it existed.
std::string quality_text(const store::SubjectInfo& i) {
  if (std::isnan(i.fit_quality)) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << i.fit_quality << (i.forced ? " forced" : "");
  return s.str();
}

double fraction(std::uint64_t part, std::uint64_t whole) {
  return whole ? double(part) / double(whole) : 0.0;
}

// The scan's length unit as add recorded it ("" when none was given).
std::string unit_of(const store::SubjectInfo& i) {
  // Without the word or an escape that could spell it, no key is "units": the parse is skipped.
  const std::string& text = i.parameters_json;
  if (text.find("units") == std::string::npos && text.find("\\u") == std::string::npos) return "";
  const nlohmann::json p = nlohmann::json::parse(i.parameters_json, nullptr, false);
  return p.is_object() && p.contains("units") && p["units"].is_string() ? p["units"].get<std::string>() : "";
}

}  // namespace

nlohmann::json add_json(const AddOptions& o, const AddResult& r) {
  const store::SubjectInfo& info = r.info;
  const std::uint64_t mapped = info.mapped_count, covered = info.covered_count;
  const double n = double(info.vertex_count);
  nlohmann::json j = {{"id", info.id},
                      {"vertex_count", info.vertex_count},
                      {"triangle_count", info.triangle_count},
                      {"mapped_count", mapped},
                      {"covered_count", covered},
                      {"mapped_fraction", double(mapped) / n},
                      {"mapped_fraction_of_covered", covered ? double(mapped) / double(covered) : 0.0},
                      {"fit_rms", info.fit_rms},
                      {"stages", o.stages},
                      {"simplified_vertices", r.simplified_vertices},
                      {"simplified_triangles", r.simplified_triangles},
                      {"simplified_mapped", r.simplified_mapped},
                      {"holes", r.holes},
                      {"outside", r.outside},
                      {"fit_max", info.fit_max},
                      {"landmarks", r.automatic_landmarks ? "automatic" : "given"},
                      {"seconds", r.seconds}};
  if (o.unit != LengthUnit::Unknown) {
    j["units"] = length_unit_name(o.unit);
    j["fit_rms_length"] = info.fit_rms * r.scan_diagonal;
    j["fit_max_length"] = info.fit_max * r.scan_diagonal;
  }
  j.update(fit_check_json(r.fit_check, info.landmark_method, info.forced));
  return j;
}

std::vector<std::string> add_lines(const AddOptions& o, const AddResult& r) {
  const store::SubjectInfo& info = r.info;
  const std::uint64_t mapped = info.mapped_count, covered = info.covered_count;
  const bool two = o.stages == 2;
  const double n = double(info.vertex_count);
  std::vector<std::string> lines;
  lines.push_back("added '" + info.id + "' to " + o.bank.string() + ": " + std::to_string(info.vertex_count) +
                  " vertices, " + std::to_string(info.triangle_count) + " triangles");
  lines.push_back("  " + r.fit_summary);
  const std::string unit = length_unit_name(o.unit);
  const std::string lengths =
      unit.empty() ? std::string()
                   : " (" + format_number(info.fit_rms * r.scan_diagonal, 3) + " " + unit + " / " +
                         format_number(info.fit_max * r.scan_diagonal, 3) + " " + unit + ")";
  lines.push_back("  fit RMS " + format_number(info.fit_rms) + " / max " + format_number(info.fit_max) +
                  " of the scan diagonal" + lengths + "; base vertices refined " + std::to_string(r.refined) +
                  " of " + std::to_string(r.base_vertices));
  lines.push_back("  mapped " + std::to_string(mapped) + " (" + format_number(100.0 * double(mapped) / n) +
                  "% of all, " + format_number(covered ? 100.0 * double(mapped) / double(covered) : 0.0) +
                  "% of the " + std::to_string(covered) + " inside the " +
                  (two ? "simplified model's" : "base's") + " coverage) in " + format_number(r.seconds, 3) +
                  " s");
  if (two)
    lines.push_back("  two-stage: simplified model of " + std::to_string(r.simplified_triangles) +
                    " triangles, " + std::to_string(r.simplified_mapped) + " of its " +
                    std::to_string(r.simplified_vertices) +
                    " vertices mapped onto the base (the rest by detail correction)");
  return lines;
}

nlohmann::json reconstitute_json(const ReconstituteOptions& o, const ReconstituteResult& r) {
  const ExaggerationReport& exaggeration = r.exaggeration;
  return nlohmann::json{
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
       exaggeration.checked ? nlohmann::json(exaggeration.safe.largest_safe) : nlohmann::json()}};
}

std::string reconstitute_text(const ReconstituteOptions& o, const ReconstituteResult& r) {
  std::ostringstream s;
  s << std::setprecision(3);
  if (r.corrected) {
    s << "wrote " << o.output.string() << ": " << r.vertices << " vertices, " << r.triangles << " of "
      << (r.triangles + r.triangles_dropped) << " triangles in " << r.seconds << " s\n  " << r.holes
      << " unmapped vertices placed by detail correction (" << r.clusters << " clusters, " << r.fallbacks
      << " by mean displacement only); ";
    if (o.outside == Outside::Crop)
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
  return s.str();
}

nlohmann::json augment_json(const AugmentJob& job, const AugmentResult& r) {
  std::vector<std::string> outputs;
  for (const auto& p : r.outputs) outputs.push_back(p.string());
  return {{"input", job.input.string()},
          {"skins", job.skins},
          {"exaggeration", job.exaggeration},
          {"outputs", outputs},
          {"provenance", r.provenance},
          {"scan_triangles", r.scan_triangles},
          {"triangle_count", r.triangles},
          {"fit_rms", r.fit_rms},
          {"refined_vertices", r.refined},
          {"kept_rbf_vertices", r.kept},
          {"fit", r.fit_line},
          {"exaggeration_note", r.exaggeration_note},
          {"seconds", r.seconds}};
}

std::vector<std::string> augment_lines(const AugmentJob& job, const AugmentResult& r) {
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < r.outputs.size(); ++i)
    lines.push_back("wrote " + r.outputs[i].string() + " (skin " + job.skins[i] + ")");
  lines.push_back("augmented " + job.input.filename().string() + " (" + std::to_string(r.scan_triangles) +
                  " triangles): " + std::to_string(r.triangles) + " triangles written; base fit RMS " +
                  format_number(r.fit_rms) + " of the scan diagonal, base vertices refined " +
                  std::to_string(r.refined) + ", kept at the RBF position " + std::to_string(r.kept) +
                  (r.exaggeration_note.empty() ? "" : "; " + r.exaggeration_note) + " in " +
                  format_number(r.seconds, 3) + " s");
  lines.push_back("  " + r.fit_line);
  return lines;
}

nlohmann::json augment_manifest_json(const AugmentManifestResult& r) {
  nlohmann::json j = nlohmann::json::array();
  for (const AugmentRowResult& row : r.rows) {
    const bool ok = row.error.empty();
    nlohmann::json o = row.job && ok ? augment_json(*row.job, row.result) : nlohmann::json::object();
    o["line"] = row.line;
    o["ok"] = ok;
    if (!ok) o["error"] = row.error;
    j.push_back(o);
  }
  return {{"rows", j}, {"done", r.rows.size() - r.failed}, {"failed", r.failed}};
}

std::string augment_manifest_table(const AugmentManifestResult& r) {
  std::ostringstream t;
  t << std::left << std::setw(6) << "line" << std::setw(28) << "input" << std::setw(20) << "skins"
    << std::setw(8) << "status" << std::right << std::setw(12) << "triangles" << std::setw(12) << "fit RMS"
    << std::setw(9) << "s"
    << "  note\n";
  for (const AugmentRowResult& row : r.rows) {
    const bool ok = row.error.empty();
    const std::string input = row.job ? row.job->input.filename().string() : "-";
    std::string skins;
    if (row.job)
      for (const std::string& s : row.job->skins) skins += (skins.empty() ? "" : ",") + s;
    t << std::left << std::setw(6) << row.line << std::setw(28) << input << std::setw(20) << skins
      << std::setw(8) << (ok ? "ok" : "FAILED") << std::right << std::setw(12)
      << (ok ? std::to_string(row.result.triangles) : "-") << std::setw(12)
      << (ok ? format_number(row.result.fit_rms, 3) : "-") << std::setw(9)
      << (ok ? format_number(row.result.seconds, 3) : "-") << "  "
      << (ok ? row.result.exaggeration_note : row.error) << "\n";
  }
  t << r.rows.size() - r.failed << " of " << r.rows.size() << " rows done, " << r.failed << " failed";
  return t.str();
}

nlohmann::json build_json(const BuildResult& r, const std::filesystem::path& bank) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : r.rows) rows.push_back(row_json(row));
  return {{"bank", bank.string()}, {"rows", rows},       {"added", r.added},    {"replaced", r.replaced},
          {"skipped", r.skipped},  {"failed", r.failed}, {"seconds", r.seconds}};
}

nlohmann::json build_json(const BuildOptions& o, const BuildResult& r) {
  nlohmann::json j = build_json(r, o.bank);
  j["jobs"] = r.jobs;
  j["max_memory"] = r.max_memory;
  j["most_at_once"] = r.most_at_once;
  if (o.shard.count > 1) j["shard"] = std::to_string(o.shard.index) + "/" + std::to_string(o.shard.count);
  return j;
}

std::string build_table(const BuildResult& r) {
  std::ostringstream t;
  t << std::left << std::setw(6) << "line" << std::setw(24) << "id" << std::setw(10) << "status" << std::right
    << std::setw(12) << "vertices" << std::setw(12) << "fit RMS" << std::setw(9) << "s"
    << "  note\n";
  for (const auto& row : r.rows) {
    const bool has = row.result.has_value();
    t << std::left << std::setw(6) << row.line << std::setw(24) << (row.id.empty() ? "-" : row.id)
      << std::setw(10) << (row.status == RowStatus::Failed ? "FAILED" : row_status_name(row.status))
      << std::right << std::setw(12) << (has ? std::to_string(row.result->info.vertex_count) : "-")
      << std::setw(12) << (has ? format_number(row.result->info.fit_rms, 3) : "-") << std::setw(9)
      << (has ? format_number(row.seconds, 3) : "-") << "  "
      << (row.status == RowStatus::Failed ? stream::printable_message(row.error) : "") << "\n";
  }
  t << r.rows.size() << " rows: " << r.added << " added, " << r.replaced << " replaced, " << r.skipped
    << " skipped, " << r.failed << " failed in " << format_number(r.seconds, 4) << " s";
  return t.str();
}

nlohmann::json list_json(const std::filesystem::path& bank, const std::vector<ListedSubject>& listed) {
  nlohmann::json subjects = nlohmann::json::array();
  for (const auto& [id, i, problem] : listed) {
    if (!problem.empty()) {
      subjects.push_back({{"id", id}, {"error", problem}});
      continue;
    }
    subjects.push_back({{"id", id},
                        {"vertex_count", i.vertex_count},
                        {"triangle_count", i.triangle_count},
                        {"mapped_count", i.mapped_count},
                        {"covered_count", i.covered_count},
                        {"mapped_fraction", fraction(i.mapped_count, i.vertex_count)},
                        {"mapped_fraction_of_covered", fraction(i.mapped_count, i.covered_count)},
                        {"unit", unit_of(i).empty() ? nlohmann::json() : nlohmann::json(unit_of(i))},
                        {"fit_quality", number_or_null(i.fit_quality)},
                        {"forced", i.forced},
                        {"landmark_method", i.landmark_method},
                        {"source_file", i.source_file}});
  }
  return {{"bank", bank.string()}, {"subjects", subjects}};
}

std::vector<std::string> list_lines(const std::vector<ListedSubject>& listed) {
  std::ostringstream s;
  s << std::left << std::setw(24) << "id" << std::right << std::setw(12) << "vertices" << std::setw(12)
    << "triangles" << std::setw(27) << "mapped: of covered (all)" << std::setw(6) << "unit" << std::setw(16)
    << "fit quality"
    << "  source";
  std::vector<std::string> lines = {s.str()};
  for (const auto& [id, i, problem] : listed) {
    std::ostringstream r;
    if (!problem.empty()) {
      r << std::left << std::setw(24) << id << "  unreadable: " << stream::printable_message(problem);
      lines.push_back(r.str());
      continue;
    }
    r << std::left << std::setw(24) << id << std::right << std::setw(12) << i.vertex_count << std::setw(12)
      << i.triangle_count << std::setw(16) << std::fixed << std::setprecision(2)
      << 100.0 * fraction(i.mapped_count, i.covered_count) << "% (" << std::setw(6)
      << 100.0 * fraction(i.mapped_count, i.vertex_count) << "%)" << std::setw(6)
      << (unit_of(i).empty() ? "-" : unit_of(i)) << std::setw(16) << quality_text(i) << "  " << i.source_file;
    lines.push_back(r.str());
  }
  return lines;
}

nlohmann::json verify_json(const std::filesystem::path& bank, const VerifyResult& result) {
  const store::VerifyReport& report = result.report;
  nlohmann::json problems = nlohmann::json::array();
  for (const auto& p : report.problems)
    problems.push_back({{"subject", p.subject}, {"dataset", p.dataset}, {"problem", p.message}});
  return {{"bank", bank.string()},
          {"ok", report.ok()},
          {"subjects", report.subjects},
          {"subjects_reconstituted", result.reconstituted},
          {"datasets_read", report.datasets},
          {"bytes_read", report.bytes},
          {"problems", problems},
          {"notes", report.notes},
          {"forced", result.forced}};
}

std::vector<std::string> verify_lines(const std::filesystem::path& bank, const VerifyResult& result) {
  const store::VerifyReport& report = result.report;
  std::vector<std::string> lines;
  for (const auto& p : report.problems) lines.push_back(bank.string() + ": " + store::format_problem(p));
  for (const auto& n : report.notes) lines.push_back(bank.string() + ": note: " + n);
  if (report.ok())
    lines.push_back(bank.string() + ": ok: " + std::to_string(report.subjects) + " subjects (" +
                    std::to_string(result.reconstituted) + " reconstituted to their vertex counts), " +
                    std::to_string(report.datasets) + " datasets, " + std::to_string(report.bytes) +
                    " bytes read, every checksum and range check passed");
  return lines;
}

nlohmann::json merge_json(const std::filesystem::path& bank, const MergeResult& r) {
  nlohmann::json subjects = nlohmann::json::array();
  for (const auto& s : r.subjects) subjects.push_back({{"id", s.id}, {"from", s.from.string()}});
  return {{"bank", bank.string()},
          {"mode", r.copied ? "copy" : "link"},
          {"created", r.created},
          {"subjects", subjects},
          {"already_linked", r.already}};
}

std::vector<std::string> merge_lines(const std::filesystem::path& bank, const MergeResult& r) {
  const char* how = r.copied ? "copied" : "linked";
  std::vector<std::string> lines;
  for (const auto& s : r.subjects)
    lines.push_back(std::string(how) + " '" + s.id + "' from " + s.from.string());
  lines.push_back(
      std::to_string(r.subjects.size()) + " subjects " + how + " into " + (r.created ? "new bank " : "") +
      bank.string() +
      (r.already ? " (" + std::to_string(r.already) + " already linked from the same banks)" : ""));
  return lines;
}

nlohmann::json compact_json(const std::filesystem::path& bank, const store::CompactResult& r) {
  return {{"bank", bank.string()},
          {"subjects", r.subjects},
          {"linked", r.linked},
          {"bytes_before", r.bytes_before},
          {"bytes_after", r.bytes_after}};
}

std::string compact_line(const std::filesystem::path& bank, const store::CompactResult& r) {
  return "compacted " + bank.string() + ": " + std::to_string(r.subjects) + " subjects (" +
         std::to_string(r.linked) + " linked), " + std::to_string(r.bytes_before) + " -> " +
         std::to_string(r.bytes_after) + " bytes";
}

nlohmann::json center_json(const CenterOptions& o, const CenterResult& r) {
  return {{"output", o.output.string()},
          {"subjects", r.subjects},
          {"vertex_count", r.vertices},
          {"triangle_count", r.triangles},
          {"frame", o.frame.empty() ? "template" : o.frame},
          {"provenance", r.provenance}};
}

std::string center_line(const CenterOptions& o, const CenterResult& r) {
  std::string names;
  for (const std::string& id : r.subjects) names += (names.empty() ? "" : ",") + id;
  return "wrote " + o.output.string() + ": center face of " + std::to_string(r.subjects.size()) +
         " subjects (" + names + "), " + std::to_string(r.vertices) + " vertices, " +
         std::to_string(r.triangles) + " triangles, " +
         (o.frame.empty() ? std::string("template frame") : "frame of '" + o.frame + "'");
}

nlohmann::json regions_json(const std::filesystem::path& output, const RegionsResult& result) {
  const FaceRegions& regions = result.regions;
  nlohmann::json members = nlohmann::json::object();
  for (std::size_t r = 0; r < regions.names.size(); ++r)
    members[regions.names[r]] = regions.members[r].size();
  return {{"output", output.string()},
          {"template_vertices", regions.template_vertices},
          {"regions", members},
          {"falloff", regions.falloff}};
}

std::string regions_line(const std::filesystem::path& output, const RegionsResult& result) {
  const FaceRegions& regions = result.regions;
  std::ostringstream s;
  s << "wrote " << output.string() << ":";
  std::size_t assigned = 0;
  for (std::size_t r = 0; r < regions.names.size(); ++r) {
    s << " " << regions.names[r] << " " << regions.members[r].size() << ",";
    assigned += regions.members[r].size();
  }
  s << " default " << (regions.template_vertices - assigned) << " template vertices; falloff "
    << std::setprecision(4) << regions.falloff << " template units";
  return s.str();
}

}  // namespace skinbank::pipeline
