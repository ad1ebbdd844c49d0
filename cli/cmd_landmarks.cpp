// skinbank landmarks: the template's feature-point names, which --landmarks files use.
#include <memory>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/fit_job.h"
#include "store/bank.h"

namespace skinbank::cli {

void register_landmarks(CLI::App& app) {
  struct Options {
    std::optional<std::filesystem::path> bank;
    std::filesystem::path template_mesh, template_landmarks;
    bool json = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "landmarks", "List the template's feature-point names (the names --landmarks files use), in a bank or the default");
  cmd->add_option("bank", o->bank, "Bank file whose template to list (default: the default template)")
      ->check(CLI::ExistingFile);
  o->template_mesh = default_data_dir() / "canonical_face_model.obj";
  o->template_landmarks = default_data_dir() / "canonical_face_landmarks.csv";
  cmd->add_option("--template", o->template_mesh, "Template mesh")->check(CLI::ExistingFile);
  cmd->add_option("--template-landmarks", o->template_landmarks, "Template feature points (name,vertex)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--json", o->json, "Print JSON");
  cmd->callback([o] {
    const int rc = run_command("landmarks", [&] {
      const store::TemplateRecord t = o->bank ? store::Bank::open(*o->bank, store::OpenMode::ReadOnly).read_template()
                                              : load_template(o->template_mesh, o->template_landmarks);
      if (o->json) {
        nlohmann::json j = nlohmann::json::array();
        for (std::size_t i = 0; i < t.landmark_names.size(); ++i)
          j.push_back({{"name", t.landmark_names[i]}, {"vertex", t.landmark_vertices[i]}});
        say(j.dump(2));
        return;
      }
      for (const std::string& name : t.landmark_names) say(name);
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
