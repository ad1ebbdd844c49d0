// The center face of a bank's subjects, and the template's regions file.
#include "pipeline/center.h"

#include "compute/domain.h"
#include "pipeline/bank_contents.h"
#include "pipeline/detail/subject_frames.h"
#include "pipeline/exaggeration.h"
#include "pipeline/operation_options.h"
#include "store/bank.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {

CenterResult center(const CenterOptions& o, Progress& progress) {
  center_options().validate(o);
  stream::format_from_extension(o.output);  // a bad output name fails before the work
  stream::InputFiles inputs;
  add_read_files(inputs, o.bank, "bank");
  inputs.check_output(o.output, "`output`");
  const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
  std::vector<std::string> ids = o.subjects;
  if (ids.empty()) ids = bank.list();
  if (ids.empty()) throw InvalidInput(o.bank.string() + ": the bank holds no subjects");
  for (const std::string& id : ids)
    if (!bank.contains(id)) throw InvalidInput(o.bank.string() + ": no subject '" + id + "'");
  const std::uint32_t levels = bank.info(ids.front()).base_loop_levels;
  for (const std::string& id : ids)
    if (bank.info(id).base_loop_levels != levels)
      throw InvalidInput("subjects '" + ids.front() + "' and '" + id +
                         "' have base models of different levels");
  progress.set_label("averaging " + std::to_string(ids.size()) + " base models");
  const std::vector<Vec3d> center = bank_center_face(bank, ids);
  const store::TemplateRecord tmpl = bank.read_template();
  const SubdivisionHierarchy hierarchy(tmpl.mesh, int(levels), 0);
  SimilarityTransform to_out;  // identity: the normalized frame
  if (!o.frame.empty()) to_out = framed_base(bank, o.frame).to_scan;
  Mesh mesh{std::vector<Vec3f>(center.size()), hierarchy.base_faces()};
  for (std::size_t i = 0; i < center.size(); ++i) mesh.vertices[i] = Vec3f(to_out.apply(center[i]));
  std::string subjects;
  for (const std::string& id : ids) subjects += (subjects.empty() ? "" : ",") + id;
  std::vector<std::string> provenance = {
      std::string("made by skinbank ") + SKINBANK_VERSION + " center", "bank " + o.bank.filename().string(),
      "mean base model of " + subjects,
      o.frame.empty() ? "frame: the template's normalized frame" : "frame: the scan frame of " + o.frame};
  progress.set_label("writing " + o.output.filename().string());
  stream::write_mesh(o.output, mesh, provenance);
  return {ids, mesh.vertices.size(), mesh.faces.size(), std::move(provenance)};
}

RegionsResult write_regions(const std::filesystem::path& bank_path, const std::filesystem::path& output,
                            const RegionGrowthOptions& growth) {
  regions_options().validate(growth);
  stream::InputFiles inputs;
  add_read_files(inputs, bank_path, "bank");
  inputs.check_output(output, "`output`");
  const store::Bank bank = store::Bank::open(bank_path, store::OpenMode::ReadOnly);
  const store::TemplateRecord tmpl = bank.read_template();
  const std::vector<RegionSeed> seeds = default_region_seeds();
  RegionsResult r;
  r.regions = grow_face_regions(tmpl.mesh, tmpl.landmark_names, tmpl.landmark_vertices, seeds, growth);
  write_regions_file(output, r.regions, tmpl.source);
  return r;
}

}  // namespace skinbank::pipeline
