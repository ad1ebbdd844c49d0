// skinbank center: the bank's center face (paper 000 section 6: the vertex-wise mean of the subjects'
// base models in the template's normalized frame), written as a mesh; and skinbank regions: the
// template-side regions file that steers exaggeration (docs/regions.md).
#include <iomanip>
#include <memory>
#include <sstream>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/exaggeration_job.h"
#include "cli/subject_frames.h"
#include "compute/domain.h"
#include "store/bank.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::cli {

void register_center(CLI::App& app) {
  struct Options {
    std::filesystem::path bank, output;
    std::string subjects, frame;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("center", "Write the center face (mean base model) of all or chosen subjects");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_option("--subjects", o->subjects, "Subjects to average, comma-separated (default: all)");
  cmd->add_option("--frame", o->frame,
                  "Write in this subject's scan frame (default: the template's normalized frame)");
  cmd->add_option("-o,--output", o->output, "Output mesh (.ply, .obj, .stl)")->required();
  cmd->callback([o] {
    const int rc = run_command("center", [&] {
      stream::InputFiles({{o->bank, "bank"}}).check_output(o->output, "-o");
      const store::Bank bank = store::Bank::open(o->bank, store::OpenMode::ReadOnly);
      std::vector<std::string> ids = split_list(o->subjects);
      if (ids.empty()) ids = bank.list();
      if (ids.empty()) throw InvalidInput(o->bank.string() + ": the bank holds no subjects");
      for (const std::string& id : ids)
        if (!bank.contains(id)) throw InvalidInput(o->bank.string() + ": no subject '" + id + "'");
      const std::uint32_t levels = bank.info(ids.front()).base_loop_levels;
      for (const std::string& id : ids)
        if (bank.info(id).base_loop_levels != levels)
          throw InvalidInput("subjects '" + ids.front() + "' and '" + id + "' have base models of different levels");
      const std::vector<Vec3d> center = bank_center_face(bank, ids);
      const store::TemplateRecord tmpl = bank.read_template();
      const SubdivisionHierarchy hierarchy(tmpl.mesh, int(levels), 0);
      SimilarityTransform to_out;  // identity: the normalized frame
      if (!o->frame.empty()) to_out = framed_base(bank, o->frame).to_scan;
      Mesh mesh{std::vector<Vec3f>(center.size()), hierarchy.base_faces()};
      for (std::size_t i = 0; i < center.size(); ++i) mesh.vertices[i] = Vec3f(to_out.apply(center[i]));
      stream::write_mesh(o->output, mesh);
      std::string names;
      for (const std::string& id : ids) names += (names.empty() ? "" : ",") + id;
      say("wrote " + o->output.string() + ": center face of " + std::to_string(ids.size()) + " subjects (" + names +
          "), " + std::to_string(mesh.vertices.size()) + " vertices, " + std::to_string(mesh.faces.size()) +
          " triangles, " + (o->frame.empty() ? std::string("template frame") : "frame of '" + o->frame + "'"));
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

void register_regions(CLI::App& app) {
  struct Options {
    std::filesystem::path bank, output;
    RegionGrowthOptions growth;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "regions", "Write the template's face regions (nose, chin, brow, cheeks, mouth, eyes, jaw) as JSON");
  cmd->add_option("bank", o->bank, "Bank file (its template and feature points)")->required()->check(input_file());
  cmd->add_option("-o,--output", o->output, "Regions file (.json)")->required();
  cmd->add_option("--radius", o->growth.radius,
                  "Geodesic growth radius from the feature points, fraction of the template diagonal (0.12)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--falloff", o->growth.falloff,
                  "Border falloff kernel radius, fraction of the template diagonal (0.08; 0 = hard borders)")
      ->check(CLI::NonNegativeNumber);
  cmd->callback([o] {
    const int rc = run_command("regions", [&] {
      stream::InputFiles({{o->bank, "bank"}}).check_output(o->output, "-o");
      const store::Bank bank = store::Bank::open(o->bank, store::OpenMode::ReadOnly);
      const store::TemplateRecord tmpl = bank.read_template();
      const std::vector<RegionSeed> seeds = default_region_seeds();
      const FaceRegions regions =
          grow_face_regions(tmpl.mesh, tmpl.landmark_names, tmpl.landmark_vertices, seeds, o->growth);
      write_regions_file(o->output, regions, tmpl.source);
      std::ostringstream s;
      s << "wrote " << o->output.string() << ":";
      std::size_t assigned = 0;
      for (std::size_t r = 0; r < regions.names.size(); ++r) {
        s << " " << regions.names[r] << " " << regions.members[r].size() << ",";
        assigned += regions.members[r].size();
      }
      s << " default " << (regions.template_vertices - assigned) << " template vertices; falloff "
        << std::setprecision(4) << regions.falloff << " template units";
      say(s.str());
    });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
