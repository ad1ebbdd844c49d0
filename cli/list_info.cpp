// skinbank list / info: what a bank holds.
#include <nlohmann/json.hpp>

#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/bank_contents.h"
#include "store/bank.h"

namespace skinbank::cli {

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
          j.push_back({{"id", id}, {"vertex_count", i.vertex_count}, {"triangle_count", i.triangle_count},
                       {"mapped_fraction", i.vertex_count ? double(i.mapped_count) / double(i.vertex_count) : 0.0},
                       {"source_file", i.source_file}});
        }
        say(j.dump(2));
        return;
      }
      std::ostringstream s;
      s << std::left << std::setw(24) << "id" << std::right << std::setw(12) << "vertices" << std::setw(12)
        << "triangles" << std::setw(9) << "mapped" << "  source";
      say(s.str());
      for (const auto& id : ids) {
        const auto i = bank.info(id);
        std::ostringstream r;
        r << std::left << std::setw(24) << id << std::right << std::setw(12) << i.vertex_count << std::setw(12)
          << i.triangle_count << std::setw(8) << std::fixed << std::setprecision(2)
          << (i.vertex_count ? 100.0 * double(i.mapped_count) / double(i.vertex_count) : 0.0) << "%  "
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
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(CLI::ExistingFile);
  cmd->add_option("id", o->id, "Subject id")->required();
  cmd->add_flag("--json", o->json, "Print JSON");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("info", [&] {
      ThreadLimit limit(o->threads);
      const store::Bank bank = store::Bank::open(o->bank, store::OpenMode::ReadOnly);
      const nlohmann::json j = pipeline::subject_json(bank.info(o->id));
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
