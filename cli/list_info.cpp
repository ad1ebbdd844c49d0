// skinbank list / info: what a bank holds.
#include <nlohmann/json.hpp>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/bank_contents.h"
#include "stream/message_text.h"

namespace skinbank::cli {
namespace {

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
  const nlohmann::json p = nlohmann::json::parse(i.parameters_json, nullptr, false);
  return p.is_object() && p.contains("units") && p["units"].is_string() ? p["units"].get<std::string>() : "";
}

}  // namespace

void register_list(CLI::App& app) {
  struct Options {
    std::filesystem::path bank;
    bool json = false;
    int threads = 0;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("list", "List the subjects of a bank");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_flag("--json", o->json, "Print JSON");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("list", [&] {
      ThreadLimit limit(o->threads);
      const auto infos = pipeline::subject_infos(o->bank);
      if (o->json) {
        nlohmann::json subjects = nlohmann::json::array();
        for (const auto& [id, i, problem] : infos) {
          if (!problem.empty()) {
            subjects.push_back({{"id", id}, {"error", problem}});
            warn(problem);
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
        say(nlohmann::json{{"bank", o->bank.string()}, {"subjects", subjects}}.dump(
            2, ' ', false, nlohmann::json::error_handler_t::replace));
        return;
      }
      // Mapped: of the scan vertices the template covers (the rest is outside the face it models,
      // reconstituted by detail correction), then of all of them.
      std::ostringstream s;
      s << std::left << std::setw(24) << "id" << std::right << std::setw(12) << "vertices" << std::setw(12)
        << "triangles" << std::setw(27) << "mapped: of covered (all)" << std::setw(6) << "unit"
        << std::setw(16) << "fit quality"
        << "  source";
      say(s.str());
      for (const auto& [id, i, problem] : infos) {
        std::ostringstream r;
        if (!problem.empty()) {
          // Listed all the same, marked, and said on stderr: the other subjects stay listable.
          r << std::left << std::setw(24) << id << "  unreadable: " << stream::printable_message(problem);
          say(r.str());
          warn(problem);
          continue;
        }
        r << std::left << std::setw(24) << id << std::right << std::setw(12) << i.vertex_count
          << std::setw(12) << i.triangle_count << std::setw(16) << std::fixed << std::setprecision(2)
          << 100.0 * fraction(i.mapped_count, i.covered_count) << "% (" << std::setw(6)
          << 100.0 * fraction(i.mapped_count, i.vertex_count) << "%)" << std::setw(6)
          << (unit_of(i).empty() ? "-" : unit_of(i)) << std::setw(16) << quality_text(i) << "  "
          << i.source_file;
        say(r.str());
      }
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

void register_info(CLI::App& app) {
  struct Options {
    std::filesystem::path bank;
    std::string id;
    bool json = false;
    int threads = 0;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("info", "Show one subject's counts, fit and parameters");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_option("id", o->id, "Subject id")->required();
  cmd->add_flag("--json", o->json, "Print JSON");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("info", [&] {
      ThreadLimit limit(o->threads);
      nlohmann::json j = pipeline::subject_json(o->bank, o->id);
      constexpr auto replace = nlohmann::json::error_handler_t::replace;  // invalid UTF-8 in an attribute
      if (o->json) {
        say(j.dump(2, ' ', false, replace));
        return;
      }
      for (const auto& [k, v] : j.items())
        say(k + ": " +
            stream::printable_message(v.is_string() ? v.get<std::string>() : v.dump(-1, ' ', false, replace),
                                      std::size_t(1) << 16));
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
