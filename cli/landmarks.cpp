// skinbank landmarks: the template's feature-point names (which --landmarks files use); a scan's
// landmarks found automatically and written as a file (pipeline/fit.h); a bank subject's stored
// landmarks exported (pipeline/landmark_export.h).
#include <nlohmann/json.hpp>

#include <iomanip>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/options.h"
#include "pipeline/bank_contents.h"
#include "pipeline/fit.h"
#include "pipeline/landmark_export.h"

namespace skinbank::cli {
namespace {

struct LandmarksArgs {
  std::optional<std::filesystem::path> input;
  std::optional<std::filesystem::path> output;
  std::optional<std::string> subject;
  std::string frame = "scan";
  std::optional<std::filesystem::path> template_mesh, template_landmarks;
  pipeline::FitJobOptions fit;
  int threads = 0;
  bool json = false;
};

bool is_mesh_file(const std::filesystem::path& p) {
  try {
    stream::format_from_extension(p);
    return true;
  } catch (const InvalidInput&) {
    return false;
  }
}

void print_points(const std::vector<stream::NamedPoint>& points, bool json) {
  if (json) {
    nlohmann::json j = nlohmann::json::object();
    for (const stream::NamedPoint& p : points) j[p.name] = {p.position.x, p.position.y, p.position.z};
    say(j.dump(2));
    return;
  }
  std::ostringstream s;
  s << std::setprecision(9) << "name,x,y,z";
  for (const stream::NamedPoint& p : points)
    s << '\n' << p.name << ',' << p.position.x << ',' << p.position.y << ',' << p.position.z;
  say(s.str());
}

//! A scan: its landmarks found as `fit` finds them (the fit's quality check included), written to -o.
void detect(LandmarksArgs& a) {
  ThreadLimit limit(a.threads);
  Progress progress("finding landmarks", 0);
  a.fit.scan = *a.input;
  a.fit.landmarks_out = *a.output;
  const pipeline::FitScanResult s = pipeline::fit_scan(
      {pipeline::find_template(a.template_mesh, a.template_landmarks), a.fit, std::nullopt}, progress);
  const pipeline::FitJobResult& r = s.fit;
  if (a.json) {
    say(nlohmann::json{{"output", a.output->string()},
                       {"landmarks", r.landmarks_used.size()},
                       {"fit_check", pipeline::fit_check_json(r)}}
            .dump(2));
    return;
  }
  say("wrote " + a.output->string() + ": " + std::to_string(r.landmarks_used.size()) + " landmarks");
  say("  " + pipeline::describe_fit(r));
}

}  // namespace

void register_landmarks(CLI::App& app) {
  auto a = std::make_shared<LandmarksArgs>();
  CLI::App* cmd = app.add_subcommand(
      "landmarks",
      "Find a scan's landmarks and write them (-o x.pp|x.csv), export a bank subject's (--subject), or list "
      "the template's feature-point names (the names --landmarks files use)");
  cmd->add_option("input", a->input,
                  "A scan (.ply, .obj, .stl): find its landmarks; a bank: its subject's (--subject) or its "
                  "template's names (default: the default template's names)")
      ->check(input_file());
  cmd->add_option("-o,--output", a->output,
                  "Landmark file: MeshLab PickedPoints (.pp) or CSV name,x,y,z (any other extension); for a "
                  "bank subject, default: printed");
  cmd->add_option("--subject", a->subject, "Bank subject whose stored landmarks to export");
  cmd->add_option("--frame", a->frame,
                  "Frame of a subject's exported landmarks: scan (its scan's) or normalized (the template's)")
      ->check(CLI::IsMember({"scan", "normalized"}));
  add_template_options(*cmd, a->template_mesh, a->template_landmarks);
  cmd->add_option("--up", a->fit.up,
                  "A scan's up axis (+x, -y, z or x,y,z), as a hint for finding its face; default: searched");
  cmd->add_option("--front", a->fit.front,
                  "The direction a scan's face looks to, as a hint; default: searched");
  add_threads_option(*cmd, a->threads);
  cmd->add_flag("--json", a->json, "Print JSON");
  cmd->callback([cmd, a] {
    const bool scan = a->input && is_mesh_file(*a->input);
    if (scan && !a->output) throw CLI::ValidationError("-o", "a scan's landmarks need -o x.pp or x.csv");
    if (scan && a->subject) throw CLI::ValidationError("--subject", "applies to a bank, not a scan");
    if (!scan && (cmd->count("--up") || cmd->count("--front")))
      throw CLI::ValidationError("--up/--front", "apply to a scan input");
    if (!a->subject && cmd->count("--frame")) throw CLI::ValidationError("--frame", "applies with --subject");
    if (!scan && !a->subject && a->output)
      throw CLI::ValidationError("-o", "applies to a scan or a bank subject (--subject)");
    const int rc = run_command("landmarks", [&] {
      if (scan) return detect(*a);
      if (a->subject) {
        if (!a->input) throw InvalidInput("--subject needs a bank");
        const pipeline::LandmarkFrame frame = pipeline::parse_landmark_frame(a->frame);
        if (!a->output) {
          const store::Bank bank = store::Bank::open(*a->input, store::OpenMode::ReadOnly);
          return print_points(pipeline::subject_landmarks(bank, *a->subject, frame), a->json);
        }
        const auto points = pipeline::export_landmarks({*a->input, *a->subject, *a->output, frame});
        say("wrote " + a->output->string() + ": " + std::to_string(points.size()) + " landmarks of " +
            *a->subject + " (" + a->frame + " frame)");
        return;
      }
      const store::TemplateRecord t =
          a->input
              ? pipeline::read_template(*a->input)
              : pipeline::load_template(pipeline::find_template(a->template_mesh, a->template_landmarks));
      if (a->json) {
        nlohmann::json j = nlohmann::json::array();
        for (std::size_t i = 0; i < t.landmark_names.size(); ++i)
          j.push_back({{"name", t.landmark_names[i]}, {"vertex", t.landmark_vertices[i]}});
        say_json(j);
        return;
      }
      for (const std::string& name : t.landmark_names) say(name);
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
