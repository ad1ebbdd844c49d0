// skinbank list / info: what a bank holds.
#include <nlohmann/json.hpp>

#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/bank_contents.h"
#include "stream/message_text.h"

namespace skinbank::cli {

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
  on_run(*cmd, "list", [o] {
    ThreadLimit limit(o->threads);
    const auto infos = pipeline::subject_infos(o->bank);
    // An unreadable subject is listed all the same, marked, and said on stderr: the others stay listable.
    for (const auto& listed : infos)
      if (!listed.problem.empty()) warn(listed.problem);
    if (o->json)
      say_json(pipeline::list_json(o->bank, infos));
    else
      for (const std::string& line : pipeline::list_lines(infos)) say(line);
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
  on_run(*cmd, "info", [o] {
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
}

}  // namespace skinbank::cli
