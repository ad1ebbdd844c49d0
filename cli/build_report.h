#pragma once
// The summary of a build (skinbank build, skinbank-mpi build): a table of its rows or JSON.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

#include "pipeline/build.h"

namespace skinbank::cli {

//! {"bank", "rows": [one object per row], "added", "replaced", "skipped", "failed", "seconds"}.
nlohmann::json build_json(const pipeline::BuildResult& result, const std::filesystem::path& bank);

//! One line per row (line, id, status, vertices, fit RMS, seconds, why it failed), then
//! "<n> rows: <a> added, <r> replaced, <s> skipped, <f> failed in <t> s".
std::string build_table(const pipeline::BuildResult& result);

}  // namespace skinbank::cli
