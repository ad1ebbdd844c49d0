// skinbank remove / rename / merge / compact: subject management (pipeline/bank_edit.h).
#include <nlohmann/json.hpp>

#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "pipeline/bank_edit.h"

namespace skinbank::cli {

void register_remove(CLI::App& app) {
  struct Options {
    std::filesystem::path bank;
    std::vector<std::string> ids;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd =
      app.add_subcommand("remove", "Remove subjects from a bank (their space is given back by compact)");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_option("ids", o->ids, "Subject ids")->required();
  cmd->add_flag("--json", o->json, "Print the result as JSON");
  on_run(*cmd, "remove", [o] {
    pipeline::remove_subjects(o->bank, o->ids);
    if (o->json) {
      say_json(nlohmann::json{{"bank", o->bank.string()}, {"removed", o->ids}});
      return;
    }
    for (const std::string& id : o->ids) say("removed '" + id + "' from " + o->bank.string());
  });
}

void register_rename(CLI::App& app) {
  struct Options {
    std::filesystem::path bank;
    std::string from, to;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("rename", "Give a subject another id");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_option("old", o->from, "Subject id")->required();
  cmd->add_option("new", o->to, "New id")->required();
  cmd->add_flag("--json", o->json, "Print the result as JSON");
  on_run(*cmd, "rename", [o] {
    pipeline::rename_subject(o->bank, o->from, o->to);
    if (o->json) {
      say_json(nlohmann::json{{"bank", o->bank.string()}, {"old", o->from}, {"new", o->to}});
      return;
    }
    say("renamed '" + o->from + "' to '" + o->to + "' in " + o->bank.string());
  });
}

void register_merge(CLI::App& app) {
  struct Options {
    pipeline::MergeOptions merge;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "merge", "Bring the subjects of other banks (same template) into a bank, by link or --copy");
  cmd->add_option("bank", o->merge.bank,
                  "Bank file; created when missing (an index bank whose subjects are links into the others, "
                  "e.g. the shards of `build --shard K/N`)")
      ->required();
  cmd->add_option("others", o->merge.others, "Banks whose subjects come in")->required()->check(input_file());
  cmd->add_flag("--copy", o->merge.copy,
                "Copy the subjects' data (default: link them; the other banks must then stay, next to the "
                "bank or where they are)");
  cmd->add_flag("--json", o->json, "Print the result as JSON");
  on_run(*cmd, "merge", [o] {
    pipeline::MergeResult r;
    {
      Progress progress("merging", 0);
      r = pipeline::merge_banks(o->merge, progress);
    }
    if (o->json)
      say_json(pipeline::merge_json(o->merge.bank, r));
    else
      for (const std::string& line : pipeline::merge_lines(o->merge.bank, r)) say(line);
  });
}

void register_compact(CLI::App& app) {
  struct Options {
    std::filesystem::path bank;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "compact",
      "Rewrite a bank into a new file to give back the space of removed and replaced subjects; the old "
      "file is replaced only once the new one is verified");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_flag("--json", o->json, "Print the result as JSON");
  on_run(*cmd, "compact", [o] {
    store::CompactResult r;
    {
      Progress progress("compacting", 0);
      r = pipeline::compact_bank(o->bank, progress);
    }
    if (o->json)
      say_json(pipeline::compact_json(o->bank, r));
    else
      say(pipeline::compact_line(o->bank, r));
  });
}

}  // namespace skinbank::cli
