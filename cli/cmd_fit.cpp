// skinbank fit: the base model only (method.md steps 1-4), written as a mesh.
#include <iomanip>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/fit_job.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::cli {

void register_fit(CLI::App& app) {
  struct Options {
    std::filesystem::path output, template_mesh, template_landmarks;
    FitJobOptions fit;
    int threads = 0;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("fit", "Fit the template to a scan and write the base model");
  cmd->add_option("scan", o->fit.scan, "Scan mesh (.ply, .obj, .stl)")->required()->check(input_file());
  cmd->add_option("-o,--output", o->output, "Base model mesh (.ply, .obj, .stl)")->required();
  o->template_mesh = default_data_dir() / "canonical_face_model.obj";
  o->template_landmarks = default_data_dir() / "canonical_face_landmarks.csv";
  cmd->add_option("--template", o->template_mesh, "Template mesh")->check(input_file());
  cmd->add_option("--template-landmarks", o->template_landmarks, "Template feature points (name,vertex)")
      ->check(input_file());
  add_fit_options(*cmd, o->fit);
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("fit", [&] {
      ThreadLimit limit(o->threads);
      stream::InputFiles inputs{{o->fit.scan, "scan"}, {o->template_mesh, "template"},
                                {o->template_landmarks, "template landmark file"}};
      if (o->fit.landmarks) inputs.add(*o->fit.landmarks, "landmark file");
      inputs.check_output(o->output, "-o");
      if (o->fit.landmarks_out) inputs.check_output(*o->fit.landmarks_out, "--landmarks-out");
      const store::TemplateRecord tmpl = load_template(o->template_mesh, o->template_landmarks);
      const SubdivisionHierarchy hierarchy(tmpl.mesh, o->fit.base_levels, 0);
      Progress progress("fitting", 0);
      const FitJobResult r = run_fit(tmpl, hierarchy, o->fit, &progress);
      stream::write_mesh(o->output, Mesh{r.fit.base, hierarchy.base_faces()});
      std::ostringstream s;
      s << std::setprecision(4) << "wrote " << o->output.string() << ": base model " << r.fit.base.size()
        << " vertices, " << hierarchy.base_faces().size() << " triangles; landmarks "
        << (r.automatic ? "automatic" : "given") << "; fit RMS " << r.distances.rms / r.scan_diagonal << " / max "
        << r.distances.max / r.scan_diagonal << " of the scan diagonal; refined " << r.fit.projected << ", kept "
        << r.fit.kept;
      say(s.str());
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
