#include "cli/options.h"

#include "cli/common.h"

#include "pipeline/subject_frames.h"

namespace skinbank::cli {

void add_threads_option(CLI::App& cmd, int& threads) {
  cmd.add_option("--threads", threads, "Worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
}

void add_template_options(CLI::App& cmd, std::optional<std::filesystem::path>& mesh,
                          std::optional<std::filesystem::path>& landmarks, const std::string& what) {
  cmd.add_option("--template", mesh,
                 what + " (default: SKINBANK_TEMPLATE, SKINBANK_DATA, the installation's, the source tree's)")
      ->check(input_file());
  cmd.add_option(
         "--template-landmarks", landmarks,
         "Template feature points (name,vertex) (default: canonical_face_landmarks.csv beside the template)")
      ->check(input_file());
}

void add_fit_options(CLI::App& cmd, pipeline::FitJobOptions& o) {
  cmd.add_option(
         "--landmarks", o.landmarks,
         "Scan feature points: CSV name,x,y,z or MeshLab .pp of the template's names, or an iBUG-68 file "
         "(68 rows numbered 0-67 as dlib numbers them: point,x,y,z, point,vertex or .pp) (default: "
         "automatic)")
      ->check(input_file());
  cmd.add_option("--landmarks-out", o.landmarks_out,
                 "Write the landmarks used, as MeshLab PickedPoints (.pp) or CSV (any other extension); "
                 "--landmarks reads either back");
  cmd.add_option("--up", o.up,
                 "Hint for automatic landmarks: the scan's up axis (+x, -y, z or x,y,z); default: searched");
  cmd.add_option("--front", o.front,
                 "Hint for automatic landmarks: the direction the face looks to; default: searched");
  cmd.add_flag("--force", o.force,
               "Keep a fit that fails the fit-quality check (stored marked as forced); without a face found, "
               "fit by ICP from --up/--front (+y, +z when not given)");
  cmd.add_option_function<std::string>(
         "--projection", [&o](const std::string& v) { o.projection = pipeline::parse_projection(v); },
         "Refinement: normal (along vertex normals) or cylindrical")
      ->check(CLI::IsMember({"normal", "cylindrical"}));
  cmd.add_option("--max-projection", o.fit.max_projection,
                 "Largest refinement move, relative to the fitted template's diagonal (0.04)")
      ->check(CLI::PositiveNumber);
  cmd.add_option(
         "--proxy-triangles", o.proxy_triangles,
         "Size of the scan proxy that refinement casts rays against (default: an eighth of the scan's "
         "triangles, between 100000 and 250000; a scan of at most this many is used as is)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--normal-agreement", o.fit.min_normal_agreement,
                 "Minimum |cos| between base normal and hit triangle normal (0.5)")
      ->check(CLI::Range(0.0, 1.0));
  cmd.add_option(
         "--footprint", o.fit.footprint,
         "Refinement footprint radius in base edge lengths: each base vertex moves to a robust local "
         "quadratic fit of the scan under it, so scan lines and spikes stay out of the base (2; 0 = the "
         "single ray, base vertices exactly on the scan)")
      ->check(CLI::NonNegativeNumber);
}

pipeline::ExaggerationOptions ExaggerationArgs::to_options() const {
  pipeline::ExaggerationOptions o = options;
  o.center = pipeline::split_list(center);
  o.weights = pipeline::parse_weights(weights);
  return o;
}

void check_exaggeration_usage(const CLI::App& cmd, bool factor_elsewhere) {
  if (factor_elsewhere || cmd.count("--exaggerate") > 0) return;
  for (const char* name : {"--center", "--weights", "--regions", "--no-intersection-check"})
    if (cmd.count(name) > 0) throw CLI::ValidationError(name, "applies only with --exaggerate");
}

void add_exaggeration_options(CLI::App& cmd, ExaggerationArgs& o) {
  cmd.add_option("--exaggerate", o.options.factor, "Exaggeration factor ef against the center face (0)");
  cmd.add_option("--center", o.center, "Subjects of the center face, comma-separated (default: all)");
  cmd.add_option(
      "--weights", o.weights,
      "Per-region exaggeration weights, e.g. nose=1.5,chin=0.5,default=1 (regions: nose, chin, brow, "
      "cheeks, mouth, eyes, jaw)");
  cmd.add_option("--regions", o.options.regions,
                 "Regions file (JSON, from `skinbank regions`; default: grown from the "
                 "bank's template)")
      ->check(input_file());
  cmd.add_flag("!--no-intersection-check", o.options.check,
               "Skip the self-intersection test of the exaggerated base");
}

void add_outside_option(CLI::App& cmd, pipeline::Outside& outside) {
  cmd.add_option_function<std::string>(
         "--outside", [&outside](const std::string& v) { outside = pipeline::parse_outside(v); },
         "Scan parts outside the template: follow (move with the base model) or crop (drop them) (follow)")
      ->check(CLI::IsMember({"follow", "crop"}));
}

void add_build_options(CLI::App& cmd, pipeline::BuildOptions& o) {
  pipeline::AddOptions* d = &o.defaults;
  cmd.add_option("bank", o.bank, "Bank file (created if missing)")->required();
  cmd.add_option("--manifest", o.manifest,
                 "CSV with a header: id,scan and any of landmarks, up, front, stages, unit, force, "
                 "domain_levels, simplified_triangles, simplified_levels (paths relative to the manifest)")
      ->required()
      ->check(input_file());
  add_template_options(cmd, d->template_mesh, d->template_landmarks, "Template mesh for a new bank");
  cmd.add_option("--stages", d->stages, "Default of the stages column (1)")->check(CLI::IsMember({1, 2}));
  cmd.add_option("--domain-levels", d->domain_levels, "Default of the domain_levels column (2)")
      ->check(CLI::Range(0, 4));
  cmd.add_flag("--force", d->fit.force, "Default of the force column: keep fits that fail the quality check");
}

}  // namespace skinbank::cli
