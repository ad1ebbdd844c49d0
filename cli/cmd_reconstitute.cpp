// skinbank reconstitute: a skin on a base model (its own, exaggerated, or another subject's), streamed
// to a mesh file (method.md steps 6-8). Vertices are written in the scan's order so indices match the
// original file; unmapped vertices keep their stored position and faces touching them are left out.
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
#include "compute/domain.h"
#include "compute/reconstitution.h"
#include "store/bank.h"
#include "stream/mesh_writer.h"

namespace skinbank::cli {
namespace {

struct Chunk {
  std::uint64_t first = 0;
  std::vector<SkinTuple> tuples;
  std::vector<Vec3f> out;
};

}  // namespace

ReconstituteSummary reconstitute_to_file(const ReconstituteOptions& o) {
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
  const Reconstitutor rec(hierarchy.domain(shape.base), offset_scale, unmapped_map);

  // Which vertices are mapped decides which faces are written; the PLY header needs the count first.
  const std::uint64_t nv = info.vertex_count, nf = info.triangle_count;
  std::vector<bool> mapped(nv);
  {
    std::vector<SkinTuple> buf;
    for (std::uint64_t first = 0; first < nv; first += o.chunk) {
      buf.resize(std::min<std::uint64_t>(o.chunk, nv - first));
      skin.read_skin(first, buf);
      for (std::size_t i = 0; i < buf.size(); ++i) mapped[first + i] = buf[i].mapped();
    }
  }
  std::uint64_t kept = 0;
  std::vector<Tri> faces;
  for (std::uint64_t first = 0; first < nf; first += o.chunk) {
    faces.resize(std::min<std::uint64_t>(o.chunk, nf - first));
    skin.read_faces(first, faces);
    for (const Tri& t : faces) {
      for (std::uint32_t i : t)
        if (i >= nv) throw StoreError(o.bank.string() + ": subject '" + o.skin + "' has a face index out of range");
      kept += mapped[t[0]] && mapped[t[1]] && mapped[t[2]];
    }
  }

  auto writer = stream::MeshWriter::open(o.output, nv, kept);
  Progress progress("reconstituting", nv);
  const std::uint64_t nu = skin.unmapped_count();
  std::uint64_t next_unmapped = 0;
  std::vector<std::uint32_t> um_index;
  std::vector<Vec3f> um_pos;
  std::uint64_t first = 0;
  const std::size_t tokens = 2 * std::max<std::size_t>(1, std::thread::hardware_concurrency());
  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void, std::shared_ptr<Chunk>>(
          tbb::filter_mode::serial_in_order,
          [&](tbb::flow_control& fc) -> std::shared_ptr<Chunk> {
            if (first >= nv) {
              fc.stop();
              return nullptr;
            }
            auto c = std::make_shared<Chunk>();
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
            for (std::size_t k = 0; k < here; ++k) {
              const std::uint64_t v = um_index[k];
              if (v < first || v >= first + c->tuples.size() || c->tuples[v - first].mapped())
                throw StoreError(o.bank.string() + ": unmapped vertex list does not match the skin");
              c->out[v - first] = rec.place_unmapped(um_pos[k]);
            }
            next_unmapped += here;
            first += c->tuples.size();
            return c;
          }) &
          tbb::make_filter<std::shared_ptr<Chunk>, std::shared_ptr<Chunk>>(tbb::filter_mode::parallel,
                                                                           [&](std::shared_ptr<Chunk> c) {
                                                                             rec.evaluate(c->tuples, c->out);
                                                                             return c;
                                                                           }) &
          tbb::make_filter<std::shared_ptr<Chunk>, void>(tbb::filter_mode::serial_in_order,
                                                         [&](std::shared_ptr<Chunk> c) {
                                                           writer->write_vertices(c->out);
                                                           progress.advance(c->out.size());
                                                         }));
  std::vector<Tri> keep;
  for (std::uint64_t f = 0; f < nf; f += o.chunk) {
    faces.resize(std::min<std::uint64_t>(o.chunk, nf - f));
    skin.read_faces(f, faces);
    keep.clear();
    for (const Tri& t : faces)
      if (mapped[t[0]] && mapped[t[1]] && mapped[t[2]]) keep.push_back(t);
    writer->write_triangles(keep);
  }
  writer->finish();

  ReconstituteSummary r;
  r.vertices = nv;
  r.unmapped = nu;
  r.triangles = kept;
  r.triangles_dropped = nf - kept;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

namespace {

void run_reconstitute(ReconstituteOptions o, const ExaggerationOptions& ex, bool json) {
  ThreadLimit limit(o.threads);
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
                       {"seconds", r.seconds},
                       {"self_intersecting_pairs", exaggeration.checked ? exaggeration.safe.pairs : 0},
                       {"largest_safe_exaggeration",
                        exaggeration.checked ? nlohmann::json(exaggeration.safe.largest_safe) : nlohmann::json()}}
            .dump(2));
  } else {
    std::ostringstream s;
    s << "wrote " << o.output.string() << ": " << r.vertices << " vertices (" << r.unmapped
      << " unmapped, at their stored position), " << r.triangles << " of " << (r.triangles + r.triangles_dropped)
      << " triangles (" << r.triangles_dropped << " touching unmapped vertices left out) in " << std::setprecision(3)
      << r.seconds << " s";
    say(s.str());
  }
}

}  // namespace

void register_reconstitute(CLI::App& app) {
  auto o = std::make_shared<ReconstituteOptions>();
  auto ex = std::make_shared<ExaggerationOptions>();
  auto json = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("reconstitute", "Rebuild a face from a bank skin on a base model");
  cmd->add_option("bank", o->bank, "Bank file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--skin", o->skin, "Subject whose skin is used")->required();
  cmd->add_option("--shape", o->shape, "Subject whose base model (shape) is used (default: the skin's)");
  add_exaggeration_options(*cmd, *ex);
  cmd->add_option("-o,--output", o->output, "Output mesh (.ply, .obj, .stl)")->required();
  cmd->add_option("--chunk", o->chunk, "Vertices per pipeline chunk (65536)")->check(CLI::Range(1, 1 << 24));
  add_threads_option(*cmd, o->threads);
  cmd->add_flag("--json", *json, "Print the summary as JSON");
  cmd->callback([o, ex, json] {
    const int rc = run_command("reconstitute", [&] { run_reconstitute(*o, *ex, *json); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
