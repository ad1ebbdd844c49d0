// Reconstitution: a skin on a base model (its own, exaggerated, or another subject's), streamed to a
// mesh writer (method.md steps 6-8). Vertices are written in the scan's order so indices match the
// original file. Unmapped vertices are placed by detail correction (compute/detail_correction.h):
// holes by RBF networks on their mapped neighbours, the parts outside the template by one smooth field
// driven by the base model's change (--outside follow) or left out (--outside crop, with the faces
// renumbered through a rank over the kept vertices). A subject stored without correction data (older
// banks) reconstitutes with its unmapped vertices at their stored position and the faces touching them
// left out. The skin subject's attributes go with its vertices and faces (recomputed normals when the
// geometry is not the subject's own).
#include "pipeline/reconstitute.h"

#include <tbb/parallel_pipeline.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "compute/detail_correction.h"
#include "compute/domain.h"
#include "compute/reconstitution.h"
#include "compute/vertex_normals.h"
#include "compute/vertex_rank.h"
#include "core/error_context.h"
#include "pipeline/bank_contents.h"
#include "pipeline/operation_options.h"
#include "pipeline/subject_frames.h"
#include "pipeline/two_stage.h"
#include "store/bank.h"
#include "stream/file_hash.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {
namespace {

struct ReconstituteChunk {
  std::uint64_t first = 0;
  std::vector<SkinTuple> tuples;
  std::vector<Vec3f> out;
  std::vector<Vec3f> kept;              // out without the cropped vertices (crop only)
  std::vector<std::uint32_t> outside;   // rows of out moved by the outside field (follow only)
  stream::VertexAttributes attributes;  // of out (then of kept), when the output carries them
};

//! The rows of `in` (vertices first .. first + n) whose vertex `keep` says is kept, appended to out.
template <class Keep>
void keep_attribute_rows(const stream::VertexAttributes& in, std::size_t n, int channels, const Keep& keep,
                         stream::VertexAttributes& out) {
  const std::size_t c = std::size_t(channels);
  for (std::size_t i = 0; i < n; ++i) {
    if (!keep(i)) continue;
    if (!in.colour_u8.empty())
      out.colour_u8.insert(out.colour_u8.end(), in.colour_u8.begin() + std::ptrdiff_t(i * c),
                           in.colour_u8.begin() + std::ptrdiff_t((i + 1) * c));
    if (!in.colour_f32.empty())
      out.colour_f32.insert(out.colour_f32.end(), in.colour_f32.begin() + std::ptrdiff_t(i * c),
                            in.colour_f32.begin() + std::ptrdiff_t((i + 1) * c));
    if (!in.normals.empty()) out.normals.push_back(in.normals[i]);
    if (!in.texcoords.empty()) out.texcoords.push_back(in.texcoords[i]);
  }
}

//! Collects the face in memory.
class MemoryWriter final : public stream::MeshWriter {
 public:
  MemoryWriter(Mesh& out, std::uint64_t vertices, std::uint64_t triangles) : out_(out) {
    out_.vertices.clear();
    out_.faces.clear();
    out_.vertices.reserve(vertices + 1);
    out_.faces.reserve(triangles);
  }
  void write_vertices(std::span<const Vec3f> v) override {
    out_.vertices.insert(out_.vertices.end(), v.begin(), v.end());
  }
  void write_triangles(std::span<const Tri> t) override {
    out_.faces.insert(out_.faces.end(), t.begin(), t.end());
  }
  void finish() override {}

 private:
  Mesh& out_;
};

}  // namespace

Outside parse_outside(const std::string& text) {
  if (text == "follow") return Outside::Follow;
  if (text == "crop") return Outside::Crop;
  throw OptionError("outside", "must be follow or crop, not '" + text + "'");
}

CorrectionKernel parse_kernel(const std::string& text) {
  if (text == "multiquadric") return CorrectionKernel::Multiquadric;
  if (text == "thin-plate") return CorrectionKernel::Thin_plate;
  throw OptionError("kernel", "must be multiquadric or thin-plate, not '" + text + "'");
}

void validate(const ReconstituteOptions& o) {
  if (o.skin.empty()) throw OptionError("skin", "no skin subject given");
  if (o.base) {  // `shape` then names the given base in messages, not a subject of the bank
    ReconstituteOptions without_shape = o;
    without_shape.shape.clear();
    reconstitute_options().validate(without_shape);
  } else {
    reconstitute_options().validate(o);
  }
}

namespace {
//! reconstitution_provenance on the bank already open.
std::vector<std::string> provenance_of(const ReconstituteOptions& o, const store::Bank& bank);
//! reconstitute on the bank already open (o validated).
ReconstituteSummary reconstitute_in(const ReconstituteOptions& o, const store::Bank& bank,
                                    const MeshSink& sink, Progress& progress);
}  // namespace

std::vector<std::string> reconstitution_provenance(const ReconstituteOptions& o) {
  return provenance_of(o, store::Bank::open(o.bank, store::OpenMode::ReadOnly));
}

namespace {
std::vector<std::string> provenance_of(const ReconstituteOptions& o, const store::Bank& bank) {
  const store::SubjectInfo skin = bank.info(o.skin);
  std::vector<std::string> lines = {std::string("made by skinbank ") + SKINBANK_VERSION + " reconstitute",
                                    "bank " + o.bank.filename().string(),
                                    "skin " + o.skin + " (scan " + skin.source_file + ")"};
  if (o.base)
    lines.push_back(o.base_description.empty() ? "shape: a base model given by the caller"
                                               : o.base_description);
  else
    lines.push_back("shape " + (o.shape.empty() ? o.skin : o.shape));
  if (const std::string e = describe_exaggeration(o.exaggeration, bank); !e.empty()) lines.push_back(e);
  lines.push_back(std::string("outside ") + (o.outside == Outside::Crop ? "crop" : "follow") + ", kernel " +
                  (o.kernel == CorrectionKernel::Thin_plate ? "thin-plate" : "multiquadric"));
  return lines;
}
}  // namespace

namespace {

//! The texture image an output names, and (when the skin's scan had it) where it comes from and goes.
struct OutputTexture {
  std::string name;                      //!< as the output names it ("" for none)
  std::filesystem::path source, target;  //!< empty when the image is not carried
};

//! What o.output carries of the skin subject's texture image: the image itself when its scan had it
//! (checked to be the same bytes), under its file name beside the output; only its name, with a
//! warning, when the scan's file named an image that was not there; nothing with TextureOutput::None.
OutputTexture output_texture(const ReconstituteOptions& o, const store::SubjectInfo& skin,
                             const stream::InputFiles& inputs, Progress& progress) {
  if (skin.texture_file.empty() || o.texture == stream::TextureOutput::None) return {};
  if (stream::format_from_extension(o.output) == stream::MeshFormat::Stl) return {};
  const std::string subject = o.bank.string() + ": subject '" + o.skin + "'";
  if (skin.texture_source.empty()) {
    progress.warn(subject + ": its texture image " + skin.texture_file +
                  " was not found when its scan was added: the output names it without carrying it");
    return {skin.texture_file, {}, {}};
  }
  OutputTexture t{{}, skin.texture_source, stream::texture_beside(o.output, skin.texture_file)};
  stream::check_texture_file(t.source);
  if (stream::hash_file(t.source) != skin.texture_hash)
    throw InvalidInput(t.source.string() + ": the texture image of " + subject +
                       " has changed since its scan was added");
  // Another image of that name beside the output (another scan's "texture.png", for an output written
  // before) is left alone: this one takes the output's name before its own, so that no output's
  // material names an image that is not its own.
  std::error_code ec;
  if (std::filesystem::exists(t.target, ec) && !std::filesystem::equivalent(t.source, t.target, ec)) {
    bool same = false;
    try {
      same = std::filesystem::is_regular_file(t.target) && stream::hash_file(t.target) == skin.texture_hash;
    } catch (const FormatError&) {
    }
    if (!same)
      t.target = t.target.parent_path() / (o.output.stem().string() + "_" + t.target.filename().string());
  }
  t.name = t.target.filename().string();
  // The image already beside the output (written next to its scan) is the source itself: kept.
  if (!std::filesystem::equivalent(t.source, t.target, ec))
    inputs.check_output(t.target, "the texture image");
  return t;
}

}  // namespace

ReconstituteSummary reconstitute_to_file(const ReconstituteOptions& given, Progress& progress) {
  validate(given);
  ReconstituteOptions o = given;
  // Read from the bank only when the format keeps some (STL keeps none).
  o.attributes = stream::format_from_extension(o.output) != stream::MeshFormat::Stl;
  stream::InputFiles inputs;
  add_read_files(inputs, o.bank, "bank");
  if (o.exaggeration.regions) inputs.add(*o.exaggeration.regions, "regions file");
  inputs.check_output(o.output, "-o");
  return with_file_context(o.bank.string(), [&] {
    // Opened once: the provenance, the skin's texture and the reconstitution read the same bank.
    const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
    const std::vector<std::string> provenance = provenance_of(o, bank);
    const OutputTexture texture = output_texture(o, bank.info(o.skin), inputs, progress);
    ReconstituteSummary r = reconstitute_in(
        o, bank,
        [&](std::uint64_t vertices, std::uint64_t triangles, const stream::AttributeLayout& attributes) {
          stream::AttributeLayout written = attributes;
          written.texture = texture.name;
          return stream::MeshWriter::open(o.output, vertices, triangles, provenance, written);
        },
        progress);
    if (!texture.source.empty()) {
      try {
        stream::place_texture(texture.source, texture.target, o.texture);
      } catch (...) {
        // An output whose material names an image that is not there is what this prevents.
        std::error_code ec;
        std::filesystem::remove(o.output, ec);
        if (stream::format_from_extension(o.output) == stream::MeshFormat::Obj)
          std::filesystem::remove(stream::material_library_path(o.output), ec);
        throw;
      }
    }
    r.provenance = provenance;
    return r;
  });
}

ReconstituteSummary reconstitute_to_mesh(const ReconstituteOptions& o, Mesh& out, Progress& progress) {
  return reconstitute(
      o,
      [&](std::uint64_t vertices, std::uint64_t triangles, const stream::AttributeLayout&) {
        return std::make_unique<MemoryWriter>(out, vertices, triangles);
      },
      progress);
}

ReconstituteSummary reconstitute(const ReconstituteOptions& o, const MeshSink& sink, Progress& progress) {
  validate(o);
  return reconstitute_in(o, store::Bank::open(o.bank, store::OpenMode::ReadOnly), sink, progress);
}

namespace {
ReconstituteSummary reconstitute_in(const ReconstituteOptions& o, const store::Bank& bank,
                                    const MeshSink& sink, Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  ReconstituteSummary r;
  const std::string shape_id = o.shape.empty() ? o.skin : o.shape;
  store::SubjectReader skin = bank.open_subject(o.skin);
  const store::SubjectInfo& info = skin.info();
  if (!o.base && bank.info(shape_id).base_loop_levels != info.base_loop_levels)
    throw InvalidInput("subjects '" + o.skin + "' and '" + shape_id +
                       "' have base models of different levels");
  const store::TemplateRecord tmpl = bank.read_template();
  const SubdivisionHierarchy hierarchy(tmpl.mesh, int(info.base_loop_levels), int(info.domain_levels));

  FramedBase shape = o.base ? *o.base : framed_base(bank, shape_id);
  if (shape.base.size() != hierarchy.base_vertex_count())
    throw InvalidInput("the shape has " + std::to_string(shape.base.size()) + " base vertices, skin '" +
                       o.skin + "' needs " + std::to_string(hierarchy.base_vertex_count()));
  if (o.exaggeration.factor != 0) {
    const Exaggerator exaggerator(bank, tmpl, hierarchy, o.exaggeration);
    r.exaggeration = exaggerator.apply(shape, "reconstitute", progress);
  }

  // The skin's offsets and unmapped positions are in the skin's scan frame; the output is in the shape's.
  double offset_scale = 1;
  SimilarityTransform unmapped_map;
  if (shape_id != o.skin) {
    const SimilarityTransform skin_to_scan = to_transform(info.to_scan);
    offset_scale = shape.to_scan.scale / skin_to_scan.scale;
    unmapped_map = shape.to_scan.compose(skin_to_scan.inverse());
  }
  const Reconstitutor base_rec(hierarchy.domain(shape.base), offset_scale, unmapped_map);
  const bool as_stored = o.unmapped == Unmapped::AsStored;
  const bool crop = o.outside == Outside::Crop && !as_stored;
  CorrectionOptions correction_options;
  correction_options.kernel = o.kernel;
  // The base model's change, in the output frame: drives the outside parts and the simplified model's
  // unmapped points.
  std::vector<Vec3f> base_from = skin.base_vertices();
  for (Vec3f& p : base_from) p = base_rec.place_unmapped(p);
  if (base_from.size() != shape.base.size())
    throw InvalidInput("subjects '" + o.skin + "' and '" + shape_id +
                       "' have base models of different sizes");
  // The domain the skin's tuples are on: the base model's, or (two-stage subjects) the reconstituted
  // simplified model's, chosen by what the subject stores.
  const std::optional<store::TwoStageRecord> two = skin.read_two_stage();
  const Reconstitutor rec = skin_reconstitutor(two, base_rec, base_from, shape.base, offset_scale,
                                               unmapped_map, correction_options);

  // Which vertices are mapped decides which faces are written; the PLY header needs the count first.
  const std::uint64_t nv = info.vertex_count, nf = info.triangle_count;
  const std::uint64_t nu = skin.unmapped_count();
  // The per-unmapped rows (5 bytes per unmapped vertex, most of a head) are read chunk by chunk.
  const std::optional<store::CorrectionRecord> correction =
      as_stored ? std::nullopt : skin.read_correction(store::CorrectionRows::Deferred);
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
        if (!outside_face.empty() && buf[i].mapped() &&
            outside_face[ancestor_face(buf[i].triangle, int(two->levels))])
          rank.drop(first + i);
      }
    }
  }

  // Detail correction. The holes (few: the unmapped vertices inside the base's coverage) are placed up
  // front by their clusters' networks; the parts outside the template (most of the unmapped vertices
  // of a head) are moved chunk by chunk below by one smooth field, so no list of them is held.
  std::vector<Vec3f> hole_placed;  // in unmapped-list order
  std::unique_ptr<OutsideField> outside_field;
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
    progress.set_label("correcting unmapped vertices");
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
  // correction data, except the cropped ones; without correction data, the unmapped ones. As stored,
  // every vertex has its place.
  const auto face_kept = [&](const Tri& t) {
    if (ranked) return rank.kept(t[0]) && rank.kept(t[1]) && rank.kept(t[2]);
    if (correction || as_stored) return true;
    return bool(mapped[t[0]] && mapped[t[1]] && mapped[t[2]]);
  };
  std::uint64_t kept = 0;
  std::vector<Tri> faces;
  for (std::uint64_t first = 0; first < nf; first += o.chunk) {
    faces.resize(std::min<std::uint64_t>(o.chunk, nf - first));
    skin.read_faces(first, faces);
    for (const Tri& t : faces) {
      for (std::uint32_t i : t)
        if (i >= nv)
          throw StoreError(o.bank.string() + ": subject '" + o.skin + "' has a face index out of range");
      kept += face_kept(t);
    }
  }

  // The output's attributes: the skin subject's, with normals recomputed from the result unless it is
  // the subject's own geometry.
  const stream::AttributeLayout layout = o.attributes ? skin.attributes() : stream::AttributeLayout{};
  const bool own_geometry = !o.base && shape_id == o.skin && o.exaggeration.factor == 0;
  const bool recompute_normals = layout.normals && !own_geometry;
  const bool vertex_attributes = layout.colour != stream::ColourType::None || layout.normals ||
                                 layout.texcoords == stream::TexCoordKind::PerVertex;
  const bool corner_texcoords = layout.texcoords == stream::TexCoordKind::PerCorner;
  // Rows [first, first + n) of the stored attributes that go with the kept vertices, into out.
  const auto kept_attributes = [&](std::uint64_t first_row, std::size_t n, stream::VertexAttributes& out) {
    stream::VertexAttributes rows;
    skin.read_attributes(first_row, n, rows);
    if (r.vertices_dropped == 0) {
      out = std::move(rows);
      return;
    }
    out.clear();
    keep_attribute_rows(
        rows, n, layout.colour_channels, [&](std::size_t i) { return rank.kept(first_row + i); }, out);
  };
  const std::unique_ptr<stream::MeshWriter> writer = sink(nv - r.vertices_dropped, kept, layout);
  // With recomputed normals the vertices are held until the faces have been summed over.
  std::vector<Vec3f> held;
  if (recompute_normals) held.reserve(nv - r.vertices_dropped);
  progress.set_label("reconstituting", nv);
  std::uint64_t next_unmapped = 0, next_hole = 0;
  std::vector<std::uint32_t> um_index;
  std::vector<Vec3f> um_pos;
  std::uint64_t first = 0;
  const std::size_t tokens = 2 * std::max<std::size_t>(1, std::thread::hardware_concurrency());
  tbb::parallel_pipeline(
      tokens, tbb::make_filter<void, std::shared_ptr<ReconstituteChunk>>(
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
                    if (next_unmapped + here > nu)
                      throw StoreError(o.bank.string() + ": unmapped vertex list is short");
                    um_index.resize(here);
                    um_pos.resize(here);
                    if (here) skin.read_unmapped(next_unmapped, um_index, um_pos);
                    if (here && correction) read_rows(next_unmapped, here);
                    for (std::size_t k = 0; k < here; ++k) {
                      const std::uint64_t v = um_index[k];
                      if (v < first || v >= first + c->tuples.size() || c->tuples[v - first].mapped())
                        throw StoreError(o.bank.string() + ": unmapped vertex list does not match the skin");
                      if (correction && row_covered[k]) {
                        if (next_hole >= hole_placed.size())
                          throw StoreError(o.bank.string() + ": correction data do not match the skin");
                        c->out[v - first] = hole_placed[next_hole++];
                      } else {
                        c->out[v - first] = rec.place_unmapped(um_pos[k]);
                        if (outside_field) c->outside.push_back(std::uint32_t(v - first));
                      }
                    }
                    next_unmapped += here;
                    if (vertex_attributes && !recompute_normals)
                      kept_attributes(first, c->tuples.size(), c->attributes);
                    first += c->tuples.size();
                    return c;
                  }) &
                  tbb::make_filter<std::shared_ptr<ReconstituteChunk>, std::shared_ptr<ReconstituteChunk>>(
                      tbb::filter_mode::parallel,
                      [&](std::shared_ptr<ReconstituteChunk> c) {
                        rec.evaluate(c->tuples, c->out);
                        for (std::uint32_t i : c->outside) c->out[i] = outside_field->move(c->out[i]);
                        if (r.vertices_dropped > 0)
                          for (std::size_t i = 0; i < c->out.size(); ++i)
                            if (rank.kept(c->first + i)) c->kept.push_back(c->out[i]);
                        return c;
                      }) &
                  tbb::make_filter<std::shared_ptr<ReconstituteChunk>, void>(
                      tbb::filter_mode::serial_in_order, [&](std::shared_ptr<ReconstituteChunk> c) {
                        const std::vector<Vec3f>& v = r.vertices_dropped > 0 ? c->kept : c->out;
                        if (recompute_normals)
                          held.insert(held.end(), v.begin(), v.end());
                        else if (vertex_attributes)
                          writer->write_attributed_vertices(v, c->attributes);
                        else
                          writer->write_vertices(v);
                        progress.advance(c->out.size());
                      }));
  std::vector<Tri> keep;
  std::vector<CornerTexCoords> corners, keep_corners;
  //! Calls use(kept faces, renumbered; their corner texture coordinates) for every block of faces.
  const auto each_kept_face_block = [&](bool with_corners, const auto& use) {
    for (std::uint64_t f = 0; f < nf; f += o.chunk) {
      faces.resize(std::min<std::uint64_t>(o.chunk, nf - f));
      skin.read_faces(f, faces);
      if (with_corners) {
        corners.resize(faces.size());
        skin.read_corner_texcoords(f, corners);
      }
      keep.clear();
      keep_corners.clear();
      for (std::size_t k = 0; k < faces.size(); ++k) {
        const Tri& t = faces[k];
        if (!face_kept(t)) continue;
        if (r.vertices_dropped > 0)
          keep.push_back({std::uint32_t(rank.rank(t[0])), std::uint32_t(rank.rank(t[1])),
                          std::uint32_t(rank.rank(t[2]))});
        else
          keep.push_back(t);
        if (with_corners) keep_corners.push_back(corners[k]);
      }
      use(keep, keep_corners);
    }
  };
  if (recompute_normals) {
    // Area-weighted normals of the result, then the vertices with them and the other attributes.
    std::vector<Vec3f> normals;
    {
      NormalAccumulator sum(held);
      each_kept_face_block(
          false, [&](const std::vector<Tri>& block, const std::vector<CornerTexCoords>&) { sum.add(block); });
      normals = std::move(sum).normals();
    }
    stream::VertexAttributes rows;
    std::size_t written = 0;
    for (std::uint64_t f = 0; f < nv; f += o.chunk) {
      const std::size_t n = std::size_t(std::min<std::uint64_t>(o.chunk, nv - f));
      kept_attributes(f, n, rows);
      const std::size_t here = rows.normals.size();
      std::copy_n(normals.begin() + std::ptrdiff_t(written), here, rows.normals.begin());
      writer->write_attributed_vertices(std::span<const Vec3f>(held).subspan(written, here), rows);
      written += here;
    }
  }
  each_kept_face_block(corner_texcoords,
                       [&](const std::vector<Tri>& block, const std::vector<CornerTexCoords>& uv) {
                         if (corner_texcoords)
                           writer->write_textured_triangles(block, uv);
                         else
                           writer->write_triangles(block);
                       });
  writer->finish();

  r.vertices = nv - r.vertices_dropped;
  r.stages = two ? 2 : 1;
  r.unmapped = nu;
  r.triangles = kept;
  r.triangles_dropped = nf - kept;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}
}  // namespace

}  // namespace skinbank::pipeline
