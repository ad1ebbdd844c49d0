#pragma once
// The summaries of the operations' results, beside the results: their JSON and their report lines,
// made the same way for every front end (the command line prints them; a program or the Python module
// can take the JSON). A message names an option as `name` (a front end shows its own spelling).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/add.h"
#include "pipeline/augment.h"
#include "pipeline/bank_contents.h"
#include "pipeline/bank_edit.h"
#include "pipeline/build.h"
#include "pipeline/center.h"
#include "pipeline/reconstitute.h"
#include "pipeline/verify.h"

namespace skinbank::pipeline {

//! v with `precision` significant digits (iostream's default notation), for report lines. In
//! skinbank_pipeline_core (option_table.cpp), so that the print and export lines can use it too.
std::string format_number(double v, int precision = 4);

//! The subject added: counts, mapped fractions, fit figures (as lengths too when the unit is known).
nlohmann::json add_json(const AddOptions& o, const AddResult& r);
//! "added 'id' to bank: ...", then the fit, the errors and the mapping, a line each.
std::vector<std::string> add_lines(const AddOptions& o, const AddResult& r);

//! The face written: counts, what detail correction did, its provenance, the exaggeration's check.
nlohmann::json reconstitute_json(const ReconstituteOptions& o, const ReconstituteResult& r);
//! "wrote output: ..." and what became of the unmapped vertices.
std::string reconstitute_text(const ReconstituteOptions& o, const ReconstituteResult& r);

//! One augment job: its input, skins, outputs and their provenance, the fit's figures.
nlohmann::json augment_json(const AugmentJob& job, const AugmentResult& r);
//! "wrote <output> (skin <id>)" per output, then what was augmented and how the fit went.
std::vector<std::string> augment_lines(const AugmentJob& job, const AugmentResult& r);
//! {"rows": [augment_json with line and ok, or line, ok and error], "done", "failed"}.
nlohmann::json augment_manifest_json(const AugmentManifestResult& r);
//! A row per manifest row (line, input, skins, status, triangles, fit RMS, seconds, note), then
//! "<d> of <n> rows done, <f> failed".
std::string augment_manifest_table(const AugmentManifestResult& r);

//! {"bank", "rows": [one object per row], "added", "replaced", "skipped", "failed", "seconds"}.
nlohmann::json build_json(const BuildResult& result, const std::filesystem::path& bank);
//! build_json with how the build ran: "jobs", "max_memory", "most_at_once" and, for one shard of
//! several, "shard" ("K/N").
nlohmann::json build_json(const BuildOptions& o, const BuildResult& result);
//! One line per row (line, id, status, vertices, fit RMS, seconds, why it failed), then
//! "<n> rows: <a> added, <r> replaced, <s> skipped, <f> failed in <t> s".
std::string build_table(const BuildResult& result);

//! {"bank", "subjects": [counts, mapped fractions, unit, fit quality, ... or {"id", "error"}]}.
nlohmann::json list_json(const std::filesystem::path& bank, const std::vector<ListedSubject>& subjects);
//! A header line, then a line per subject (mapped: of the scan vertices the template covers, then of
//! all of them); an unreadable subject is listed all the same, marked.
std::vector<std::string> list_lines(const std::vector<ListedSubject>& subjects);

//! {"bank", "ok", "subjects", "subjects_reconstituted", "datasets_read", "bytes_read", "problems",
//! "notes", "forced"}.
nlohmann::json verify_json(const std::filesystem::path& bank, const VerifyResult& result);
//! A line per problem and per note, and the line of a bank that passed.
std::vector<std::string> verify_lines(const std::filesystem::path& bank, const VerifyResult& result);

//! {"bank", "mode", "created", "subjects": [{"id", "from"}], "already_linked"}.
nlohmann::json merge_json(const std::filesystem::path& bank, const MergeResult& r);
//! A line per subject brought in, then how many and where.
std::vector<std::string> merge_lines(const std::filesystem::path& bank, const MergeResult& r);
//! {"bank", "subjects", "linked", "bytes_before", "bytes_after"}.
nlohmann::json compact_json(const std::filesystem::path& bank, const store::CompactResult& r);
std::string compact_line(const std::filesystem::path& bank, const store::CompactResult& r);

//! The center face written: its subjects, counts, frame and provenance.
nlohmann::json center_json(const CenterOptions& o, const CenterResult& r);
std::string center_line(const CenterOptions& o, const CenterResult& r);
//! The regions file written: template vertices per region and the falloff.
nlohmann::json regions_json(const std::filesystem::path& output, const RegionsResult& r);
std::string regions_line(const std::filesystem::path& output, const RegionsResult& r);

}  // namespace skinbank::pipeline
