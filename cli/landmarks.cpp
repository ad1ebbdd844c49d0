// skinbank landmarks: the template's feature-point names, which --landmarks files use.
#include <nlohmann/json.hpp>

#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/bank_contents.h"
#include "pipeline/fit.h"

namespace skinbank::cli {

void register_landmarks(CLI::App& app) {
  struct Options {
    std::optional<std::filesystem::path> bank;
    std::optional<std::filesystem::path> template_mesh, template_landmarks;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "landmarks",
      "List the template's feature-point names (the names --landmarks files use), in a bank or the default");
  cmd->add_option("bank", o->bank, "Bank file whose template to list (default: the default template)")
      ->check(input_file());
  add_template_options(*cmd, o->template_mesh, o->template_landmarks);
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o] {
    const int rc = run_command("landmarks", [&] {
      const store::TemplateRecord t =
          o->bank ? pipeline::read_template(*o->bank)
                  : pipeline::load_template(pipeline::find_template(o->template_mesh, o->template_landmarks));
      if (o->json) {
        nlohmann::json j = nlohmann::json::array();
        for (std::size_t i = 0; i < t.landmark_names.size(); ++i)
          j.push_back({{"name", t.landmark_names[i]}, {"vertex", t.landmark_vertices[i]}});
        say(j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace));
        return;
      }
      for (const std::string& name : t.landmark_names) say(name);
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
