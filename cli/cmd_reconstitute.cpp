// skinbank reconstitute: a skin on a base model (its own, exaggerated, or another subject's), streamed
// to a mesh file (method.md steps 6-8). Vertices are written in the scan's order so indices match the
// original file. Unmapped vertices are placed by detail correction (compute/detail_correction.h):
// holes by RBF networks on their mapped neighbours, the parts outside the template by one smooth field
// driven by the base model's change (--outside follow) or left out (--outside crop, with the faces
// renumbered through a rank over the kept vertices). A subject stored without correction data (older
// banks) reconstitutes as before: unmapped vertices at their stored position, faces touching them left out.
#include <nlohmann/json.hpp>
#include <tbb/parallel_pipeline.h>

#include <chrono>
#include <iomanip>
#include <memory>
#include <sstream>
#include <thread>

#include "cli/commands.h"
#include "cli/reconstitute_job.h"
#include "cli/common.h"
#include "cli/exaggeration_job.h"
#include "cli/subject_frames.h"
#include "cli/two_stage.h"
#include "compute/core/error_context.h"
#include "compute/detail_correction.h"
#include "compute/domain.h"
#include "compute/reconstitution.h"
#include "compute/vertex_rank.h"
#include "store/bank.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::cli {
namespace {

struct ReconstituteChunk {
  std::uint64_t first = 0;
  std::vector<SkinTuple> tuples;
  std::vector<Vec3f> out;
  std::vector<Vec3f> kept;  // out without the cropped vertices (crop only)
  std::vector<std::uint32_t> outside;  // rows of out moved by the outside field (follow only)
};

}  // namespace

ReconstituteSummary reconstitute_to_file(const ReconstituteOptions& o) {
  return with_file_context(o.bank.string(), [&] {
    return reconstitute(o, [&](std::uint64_t vertices, std::uint64_t triangles) {
      return stream::MeshWriter::open(o.output, vertices, triangles);
    });
  });
}

ReconstituteSummary reconstitute(const ReconstituteOptions& o, const MeshSink& sink) {
  const auto start = std::chrono::steady_clock::now();
  const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
  const std::string shape_id = o.shape.empty() ? o.skin : o.shape;
  store::SubjectReader skin = bank.open_subject(o.skin);
  const store::SubjectInfo& info = skin.info();
  if (!o.base && bank.info(shape_id).base_loop_levels != info.base_loop_levels)
    throw InvalidInput("subjects '" + o.skin + "' and '" + shape_id + "' have base models of different levels");
  const store::TemplateRecord tmpl = bank.read_template();
  const SubdivisionHierarchy hierarchy(tmpl.mesh, int(info.base_loop_levels), int(info.domain_levels));

  FramedBase shape = o.base ? *o.base : framed_base(bank, shape_id);
  if (shape.base.size() != hierarchy.base_vertex_count())
    throw InvalidInput("the shape has " + std::to_string(shape.base.size()) + " base vertices, skin '" + o.skin +
                       "' needs " + std::to_string(hierarchy.base_vertex_count()));
  if (o.exaggerate != 0) shape.base = exaggerate(shape, bank_center_face(bank, split_list(o.center)), o.exaggerate);

  // The skin's offsets and unmapped positions are in the skin's scan frame; the output is in the shape's.
  double offset_scale = 1;
  SimilarityTransform unmapped_map;
  if (shape_id != o.skin) {
    const SimilarityTransform skin_to_scan = to_transform(info.to_scan);
    offset_scale = shape.to_scan.scale / skin_to_scan.scale;
    unmapped_map = shape.to_scan.compose(skin_to_scan.inverse());
  }
  const Reconstitutor base_rec(hierarchy.domain(shape.base), offset_scale, unmapped_map);
  if (o.outside != "follow" && o.outside != "crop")
    throw InvalidInput("--outside must be follow or crop, not '" + o.outside + "'");
  if (o.kernel != "multiquadric" && o.kernel != "thin-plate")
    throw InvalidInput("--kernel must be multiquadric or thin-plate, not '" + o.kernel + "'");
  const bool crop = o.outside == "crop";
  CorrectionOptions correction_options;
  correction_options.kernel = o.kernel == "thin-plate" ? CorrectionKernel::Thin_plate : CorrectionKernel::Multiquadric;
  // The base model's change, in the output frame: drives the outside parts and the simplified model's
  // unmapped points.
  std::vector<Vec3f> base_from = skin.base_vertices();
  for (Vec3f& p : base_from) p = base_rec.place_unmapped(p);
  if (base_from.size() != shape.base.size())
    throw InvalidInput("subjects '" + o.skin + "' and '" + shape_id + "' have base models of different sizes");
  // The domain the skin's tuples are on: the base model's, or (two-stage subjects) the reconstituted
  // simplified model's, chosen by what the subject stores.
  const std::optional<store::TwoStageRecord> two = skin.read_two_stage();
  const Reconstitutor rec =
      skin_reconstitutor(two, base_rec, base_from, shape.base, offset_scale, unmapped_map, correction_options);

  // Which vertices are mapped decides which faces are written; the PLY header needs the count first.
  const std::uint64_t nv = info.vertex_count, nf = info.triangle_count;
  const std::uint64_t nu = skin.unmapped_count();
  // The per-unmapped rows (5 bytes per unmapped vertex, most of a head) are read chunk by chunk.
  const std::optional<store::CorrectionRecord> correction = skin.read_correction(store::CorrectionRows::Deferred);
  const std::uint64_t clusters = correction ? correction->cluster_start.size() - 1 : 0;
  std::vector<std::uint8_t> row_covered;
  std::vector<std::uint32_t> row_cluster;
  const auto read_rows = [&](std::uint64_t first, std::size_t n) {
    row_covered.resize(n);
    row_cluster.resize(n);
    skin.read_correction_rows(first, row_covered, row_cluster, clusters);
  };
  // Cropping drops vertices (and renumbers faces): the scan's outside vertices, and for a two-stage
  // subject also the vertices on simplified-model faces that touch an outside simplified vertex
  // (at the scan level the simplified model covers everything).
  const bool ranked = crop && (correction || two);
  VertexRank rank(ranked ? nv : 0);
  std::vector<bool> outside_face;
  if (two && crop) {
    std::vector<bool> outside_vertex(two->simplified.vertices.size(), false);
    for (std::size_t i = 0, k = 0; i < two->tuples.size(); ++i)
      if (!two->tuples[i].mapped()) outside_vertex[i] = !two->correction.unmapped_covered[k++];
    outside_face.resize(two->simplified.faces.size());
    for (std::size_t f = 0; f < outside_face.size(); ++f)
      for (std::uint32_t v : two->simplified.faces[f]) outside_face[f] = outside_face[f] || outside_vertex[v];
  }
  std::vector<bool> mapped(nv);
  {
    std::vector<SkinTuple> buf;
    for (std::uint64_t first = 0; first < nv; first += o.chunk) {
      buf.resize(std::min<std::uint64_t>(o.chunk, nv - first));
      skin.read_skin(first, buf);
      for (std::size_t i = 0; i < buf.size(); ++i) {
        mapped[first + i] = buf[i].mapped();
        if (!outside_face.empty() && buf[i].mapped() && outside_face[ancestor_face(buf[i].triangle, int(two->levels))])
          rank.drop(first + i);
      }
    }
  }

  // Detail correction. The holes (few: the unmapped vertices inside the base's coverage) are placed up
  // front by their clusters' networks; the parts outside the template (most of the unmapped vertices
  // of a head) are moved chunk by chunk below by one smooth field, so no list of them is held.
  std::vector<Vec3f> hole_placed;  // in unmapped-list order
  std::unique_ptr<OutsideField> outside_field;
  ReconstituteSummary r;
  if (correction) {
    const CorrectionCenters centers = correction_centers(rec, *correction);
    std::vector<Vec3f> holes;
    std::vector<std::uint32_t> hole_cluster;
    std::vector<std::uint32_t> index;
    std::vector<Vec3f> original;
    for (std::uint64_t first = 0; first < nu; first += o.chunk) {
      const std::size_t here = std::min<std::uint64_t>(o.chunk, nu - first);
      read_rows(first, here);
      bool any = false;
      for (std::size_t k = 0; k < here && !any; ++k) any = row_covered[k] != 0;
      if (!any) continue;
      index.resize(here);
      original.resize(here);
      skin.read_unmapped(first, index, original);
      for (std::size_t k = 0; k < here; ++k) {
        const std::uint32_t c = row_cluster[k];
        if (c == CorrectionProblem::kOutside) continue;
        holes.push_back(rec.place_unmapped(original[k]));
        hole_cluster.push_back(c);
      }
    }
    const CorrectionProblem problem =
        correction_problem(*correction, holes, hole_cluster, centers, base_from, shape.base);
    Progress correcting("correcting unmapped vertices", 0);
    CorrectionResult result = correct_unmapped(problem, false, correction_options);
    hole_placed = std::move(result.positions);
    r.corrected = true;
    r.clusters = result.clusters;
    r.fallbacks = result.fallbacks;
    r.holes = holes.size();
    r.outside = nu - holes.size();
    if (!crop && r.outside > 0)
      outside_field = std::make_unique<OutsideField>(problem, correction_options,
                                                     r.outside >= correction_options.lattice_min_points);
    if (crop)
      for (std::uint64_t first = 0; first < nu; first += o.chunk) {
        const std::size_t here = std::min<std::uint64_t>(o.chunk, nu - first);
        index.resize(here);
        original.resize(here);
        skin.read_unmapped(first, index, original);
        read_rows(first, here);
        for (std::size_t k = 0; k < here; ++k)
          if (!row_covered[k]) rank.drop(index[k]);
      }
  }
  if (ranked) {
    rank.finalize();
    r.vertices_dropped = nv - rank.kept_count();
  }
  // A face is written unless it touches a vertex without a place: every vertex has one with
  // correction data, except the cropped ones; without correction data, the unmapped ones.
  const auto face_kept = [&](const Tri& t) {
    if (ranked) return rank.kept(t[0]) && rank.kept(t[1]) && rank.kept(t[2]);
    if (correction) return true;
    return bool(mapped[t[0]] && mapped[t[1]] && mapped[t[2]]);
  };
  std::uint64_t kept = 0;
  std::vector<Tri> faces;
  for (std::uint64_t first = 0; first < nf; first += o.chunk) {
    faces.resize(std::min<std::uint64_t>(o.chunk, nf - first));
    skin.read_faces(first, faces);
    for (const Tri& t : faces) {
      for (std::uint32_t i : t)
        if (i >= nv) throw StoreError(o.bank.string() + ": subject '" + o.skin + "' has a face index out of range");
      kept += face_kept(t);
    }
  }

  const std::unique_ptr<stream::MeshWriter> writer = sink(nv - r.vertices_dropped, kept);
  Progress progress("reconstituting", nv);
  std::uint64_t next_unmapped = 0, next_hole = 0;
  std::vector<std::uint32_t> um_index;
  std::vector<Vec3f> um_pos;
  std::uint64_t first = 0;
  const std::size_t tokens = 2 * std::max<std::size_t>(1, std::thread::hardware_concurrency());
  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void, std::shared_ptr<ReconstituteChunk>>(
          tbb::filter_mode::serial_in_order,
          [&](tbb::flow_control& fc) -> std::shared_ptr<ReconstituteChunk> {
            if (first >= nv) {
              fc.stop();
              return nullptr;
            }
            auto c = std::make_shared<ReconstituteChunk>();
            c->first = first;
            c->tuples.resize(std::min<std::uint64_t>(o.chunk, nv - first));
            skin.read_skin(first, c->tuples);
            c->out.resize(c->tuples.size());
            // Unmapped vertices of this chunk, from the stored original positions (in scan order).
            std::size_t here = 0;
            for (const SkinTuple& t : c->tuples) here += !t.mapped();
            if (next_unmapped + here > nu) throw StoreError(o.bank.string() + ": unmapped vertex list is short");
            um_index.resize(here);
            um_pos.resize(here);
            if (here) skin.read_unmapped(next_unmapped, um_index, um_pos);
            if (here && correction) read_rows(next_unmapped, here);
            for (std::size_t k = 0; k < here; ++k) {
              const std::uint64_t v = um_index[k];
              if (v < first || v >= first + c->tuples.size() || c->tuples[v - first].mapped())
                throw StoreError(o.bank.string() + ": unmapped vertex list does not match the skin");
              if (correction && row_covered[k]) {
                if (next_hole >= hole_placed.size()) throw StoreError(o.bank.string() + ": correction data do not match the skin");
                c->out[v - first] = hole_placed[next_hole++];
              } else {
                c->out[v - first] = rec.place_unmapped(um_pos[k]);
                if (outside_field) c->outside.push_back(std::uint32_t(v - first));
              }
            }
            next_unmapped += here;
            first += c->tuples.size();
            return c;
          }) &
          tbb::make_filter<std::shared_ptr<ReconstituteChunk>, std::shared_ptr<ReconstituteChunk>>(tbb::filter_mode::parallel,
                                                                           [&](std::shared_ptr<ReconstituteChunk> c) {
                                                                             rec.evaluate(c->tuples, c->out);
                                                                             for (std::uint32_t i : c->outside) c->out[i] = outside_field->move(c->out[i]);
                                                                             if (r.vertices_dropped > 0)
                                                                               for (std::size_t i = 0; i < c->out.size(); ++i)
                                                                                 if (rank.kept(c->first + i)) c->kept.push_back(c->out[i]);
                                                                             return c;
                                                                           }) &
          tbb::make_filter<std::shared_ptr<ReconstituteChunk>, void>(tbb::filter_mode::serial_in_order,
                                                         [&](std::shared_ptr<ReconstituteChunk> c) {
                                                           writer->write_vertices(r.vertices_dropped > 0 ? c->kept : c->out);
                                                           progress.advance(c->out.size());
                                                         }));
  std::vector<Tri> keep;
  for (std::uint64_t f = 0; f < nf; f += o.chunk) {
    faces.resize(std::min<std::uint64_t>(o.chunk, nf - f));
    skin.read_faces(f, faces);
    keep.clear();
    for (const Tri& t : faces) {
      if (!face_kept(t)) continue;
      if (r.vertices_dropped > 0)
        keep.push_back({std::uint32_t(rank.rank(t[0])), std::uint32_t(rank.rank(t[1])), std::uint32_t(rank.rank(t[2]))});
      else
        keep.push_back(t);
    }
    writer->write_triangles(keep);
  }
  writer->finish();

  r.vertices = nv - r.vertices_dropped;
  r.stages = two ? 2 : 1;
  r.unmapped = nu;
  r.triangles = kept;
  r.triangles_dropped = nf - kept;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

namespace {

void run_reconstitute(ReconstituteOptions o, const ExaggerationOptions& ex, bool json) {
  ThreadLimit limit(o.threads);
  stream::InputFiles inputs{{o.bank, "bank"}};
  if (ex.regions) inputs.add(*ex.regions, "regions file");
  inputs.check_output(o.output, "-o");
  // Exaggeration goes through the Exaggerator (region weights, self-intersection check); the
  // exaggerated base is handed to reconstitute_to_file as the shape.
  ExaggerationReport exaggeration;
  if (ex.factor != 0) {
    const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
    const store::SubjectInfo info = bank.info(o.skin);
    const store::TemplateRecord tmpl = bank.read_template();
    const SubdivisionHierarchy hierarchy(tmpl.mesh, int(info.base_loop_levels), 0);
    const Exaggerator exaggerator(bank, tmpl, hierarchy, ex);
    const std::string shape_id = o.shape.empty() ? o.skin : o.shape;
    if (bank.info(shape_id).base_loop_levels != info.base_loop_levels)
      throw InvalidInput("subjects '" + o.skin + "' and '" + shape_id + "' have base models of different levels");
    FramedBase shape = framed_base(bank, shape_id);
    exaggeration = exaggerator.apply(shape, "reconstitute");
    o.base = std::move(shape);
  }
  o.exaggerate = 0;
  const ReconstituteSummary r = reconstitute_to_file(o);
  if (json) {
    say(nlohmann::json{{"output", o.output.string()},
                       {"vertices", r.vertices},
                       {"unmapped_vertices", r.unmapped},
                       {"triangles", r.triangles},
                       {"triangles_dropped", r.triangles_dropped},
                       {"corrected", r.corrected},
                       {"stages", r.stages},
                       {"holes", r.holes},
                       {"outside", r.outside},
                       {"vertices_dropped", r.vertices_dropped},
                       {"clusters", r.clusters},
                       {"fallbacks", r.fallbacks},
                       {"seconds", r.seconds},
                       {"self_intersecting_pairs", exaggeration.checked ? exaggeration.safe.pairs : 0},
                       {"largest_safe_exaggeration",
                        exaggeration.checked ? nlohmann::json(exaggeration.safe.largest_safe) : nlohmann::json()}}
            .dump(2));
  } else {
    std::ostringstream s;
    s << std::setprecision(3);
    if (r.corrected) {
      s << "wrote " << o.output.string() << ": " << r.vertices << " vertices, " << r.triangles << " of "
        << (r.triangles + r.triangles_dropped) << " triangles in " << r.seconds << " s\n  " << r.holes
        << " unmapped vertices placed by detail correction (" << r.clusters << " clusters, " << r.fallbacks
        << " by mean displacement only); ";
      if (o.outside == "crop")
        s << "outside the template cropped: " << r.vertices_dropped << " vertices, " << r.triangles_dropped
          << " triangles left out";
      else
        s << r.outside << " outside the template moved with the base model";
    } else {
      s << "wrote " << o.output.string() << ": " << r.vertices << " vertices (" << r.unmapped
        << " unmapped, at their stored position), " << r.triangles << " of " << (r.triangles + r.triangles_dropped)
        << " triangles (" << r.triangles_dropped << " touching unmapped vertices left out; the subject has no"
        << " correction data) in " << r.seconds << " s";
    }
    say(s.str());
  }
}

}  // namespace

void register_reconstitute(CLI::App& app) {
  auto o = std::make_shared<ReconstituteOptions>();
  auto ex = std::make_shared<ExaggerationOptions>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("reconstitute", "Rebuild a face from a bank skin on a base model");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(input_file());
  cmd->add_option("--skin", o->skin, "Subject whose skin is used")->required();
  cmd->add_option("--shape", o->shape, "Subject whose base model (shape) is used (default: the skin's)");
  add_exaggeration_options(*cmd, *ex);
  cmd->add_option("-o,--output", o->output, "Output mesh (.ply, .obj, .stl)")->required();
  cmd->add_option("--outside", o->outside,
                  "Scan parts outside the template: follow (move with the base model) or crop (drop them) (follow)")
      ->check(CLI::IsMember({"follow", "crop"}));
  cmd->add_option("--kernel", o->kernel, "Detail correction kernel: multiquadric or thin-plate (multiquadric)")
      ->check(CLI::IsMember({"multiquadric", "thin-plate"}));
  cmd->add_option("--chunk", o->chunk, "Vertices per pipeline chunk (65536)")->check(CLI::Range(1, 1 << 24));
  add_threads_option(*cmd, o->threads);
  cmd->add_flag("--json", *json, "Print the summary as JSON");
  cmd->callback([cmd, o, ex, json] {
    check_exaggeration_usage(*cmd);
    const int rc = run_command("reconstitute", [&] { run_reconstitute(*o, *ex, *json); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
