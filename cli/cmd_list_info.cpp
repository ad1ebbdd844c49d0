// skinbank list / info: what a bank holds.
#include <nlohmann/json.hpp>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "store/bank.h"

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

nlohmann::json landmarks_json(const store::LandmarkRecord& l) {
  nlohmann::json points = nlohmann::json::object();
  for (std::size_t k = 0; k < l.names.size(); ++k)
    points[l.names[k]] = {l.positions[k].x, l.positions[k].y, l.positions[k].z};
  return points;
}

nlohmann::json to_json(const store::SubjectInfo& i) {
  nlohmann::json params = nlohmann::json::parse(i.parameters_json.empty() ? "{}" : i.parameters_json, nullptr, false);
  return {{"id", i.id},
          {"source_file", i.source_file},
          {"source_hash", i.source_hash},
          {"vertices", i.vertex_count},
          {"triangles", i.triangle_count},
          {"mapped", i.mapped_count},
          {"covered", i.covered_count},
          {"mapped_fraction", i.vertex_count ? double(i.mapped_count) / double(i.vertex_count) : 0.0},
          {"mapped_fraction_of_covered", i.covered_count ? double(i.mapped_count) / double(i.covered_count) : 0.0},
          {"base_loop_levels", i.base_loop_levels},
          {"domain_levels", i.domain_levels},
          {"fit_rms", i.fit_rms},
          {"fit_max", i.fit_max},
          {"to_scan", {{"scale", i.to_scan.scale}, {"rotation", i.to_scan.rotation}, {"translation", i.to_scan.translation}}},
          {"parameters", params},
          {"tool_version", i.tool_version},
          {"created_utc", i.created_utc},
          {"landmark_method", i.landmark_method.empty() ? nlohmann::json() : nlohmann::json(i.landmark_method)},
          {"fit_quality", number_or_null(i.fit_quality)},
          {"fit_coverage", number_or_null(i.fit_coverage)},
          {"landmark_residual", number_or_null(i.landmark_residual)},
          {"detection_score", number_or_null(i.detection_score)},
          {"forced", i.forced}};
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
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(CLI::ExistingFile);
  cmd->add_flag("--json", o->json, "Print JSON");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("list", [&] {
      ThreadLimit limit(o->threads);
      const store::Bank bank = store::Bank::open(o->bank, store::OpenMode::ReadOnly);
      const auto ids = bank.list();
      if (o->json) {
        nlohmann::json j = nlohmann::json::array();
        for (const auto& id : ids) {
          const auto i = bank.info(id);
          j.push_back({{"id", id}, {"vertices", i.vertex_count}, {"triangles", i.triangle_count},
                       {"mapped_fraction", i.vertex_count ? double(i.mapped_count) / double(i.vertex_count) : 0.0},
                       {"fit_quality", number_or_null(i.fit_quality)}, {"forced", i.forced},
                       {"landmark_method", i.landmark_method}, {"source_file", i.source_file}});
        }
        say(j.dump(2));
        return;
      }
      std::ostringstream s;
      s << std::left << std::setw(24) << "id" << std::right << std::setw(12) << "vertices" << std::setw(12)
        << "triangles" << std::setw(9) << "mapped" << std::setw(16) << "fit quality" << "  source";
      say(s.str());
      for (const auto& id : ids) {
        const auto i = bank.info(id);
        std::ostringstream r;
        r << std::left << std::setw(24) << id << std::right << std::setw(12) << i.vertex_count << std::setw(12)
          << i.triangle_count << std::setw(8) << std::fixed << std::setprecision(2)
          << (i.vertex_count ? 100.0 * double(i.mapped_count) / double(i.vertex_count) : 0.0) << "%"
          << std::setw(16) << quality_text(i) << "  " << i.source_file;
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
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(CLI::ExistingFile);
  cmd->add_option("id", o->id, "Subject id")->required();
  cmd->add_flag("--json", o->json, "Print JSON");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("info", [&] {
      ThreadLimit limit(o->threads);
      const store::Bank bank = store::Bank::open(o->bank, store::OpenMode::ReadOnly);
      nlohmann::json j = to_json(bank.info(o->id));
      const store::LandmarkRecord landmarks = bank.landmarks(o->id);
      j["landmarks"] = landmarks.names.empty() ? nlohmann::json() : landmarks_json(landmarks);
      if (o->json) {
        say(j.dump(2));
        return;
      }
      for (const auto& [k, v] : j.items()) say(k + ": " + (v.is_string() ? v.get<std::string>() : v.dump()));
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
