#pragma once
// What a print reports (pipeline/print.h): its lines before and after the long work, its JSON, the
// verdict of its printability check, and the printing of a bank's subjects one after the other.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/print.h"

namespace skinbank::pipeline {

//! What the job holds and estimates, before it runs: a line each.
std::vector<std::string> print_estimate_lines(const PrintJob& job);
//! What the run did (islands, small shells, holes, triangles, the file written) and, when checked, the
//! check's figures: a line each.
std::vector<std::string> print_result_lines(const PrintJobOptions& o, const PrintJobResult& out);
//! The job's figures and the run's (and the check's, when checked), for a summary.
nlohmann::json print_json(const PrintJobOptions& o, const PrintJob& job, const PrintJobResult& out);

//! The check's verdict: why the result is refused ("" when it passes); several separate parts pass only
//! with allow_parts.
std::string print_refusal(const PrintJobResult& out, bool allow_parts);
//! The line of a result that passed its check.
std::string print_passed_line(const PrintJobResult& out);

//! A bank's subjects printed one after the other into a folder.
struct PrintAllOptions {
  PrintJobOptions job;                //!< input: the bank; output: the folder (created)
  std::vector<std::string> subjects;  //!< empty: every subject of the bank
  std::string format = "stl";         //!< of each file: stl, ply, obj or 3mf
};

struct PrintAllResult {
  std::size_t subjects = 0, failed = 0;
};

//! Calls print_one with the options of each subject (its skin, its file <folder>/<id>.<format>), one at a
//! time, so that memory is that of one print; a subject whose print_one throws is told to `say` and the
//! others go on. \throw InvalidInput when the bank holds no subjects; Error naming how many failed when
//! any did.
PrintAllResult print_all(const PrintAllOptions& o,
                         const std::function<void(const PrintJobOptions&)>& print_one,
                         const std::function<void(const std::string&)>& say);

}  // namespace skinbank::pipeline
