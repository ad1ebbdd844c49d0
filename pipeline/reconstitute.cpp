// Reconstitution: a skin on a base model (its own, exaggerated, or another subject's), streamed to a
// mesh writer (method.md steps 6-8). Vertices are written in the scan's order so indices match the
// original file. Unmapped vertices are placed by detail correction (compute/detail_correction.h):
// holes by RBF networks on their mapped neighbours, the parts outside the template by one smooth field
// driven by the base model's change (`outside` follow) or left out (`outside` crop, with the faces
// renumbered through a rank over the kept vertices). A subject stored without correction data (older
// banks) reconstitutes with its unmapped vertices at their stored position and the faces touching them
// left out. The skin subject's attributes go with its vertices and faces (recomputed normals when the
// geometry is not the subject's own).
#include "pipeline/reconstitute.h"

#include <tbb/parallel_pipeline.h>

#include <array>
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
#include "pipeline/detail/subject_frames.h"
#include "pipeline/detail/two_stage.h"
#include "pipeline/operation_options.h"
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
  std::vector<std::uint32_t> outside;   // rows of out holding stored positions, to place (and move)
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
ReconstituteResult reconstitute_in(const ReconstituteOptions& o, const store::Bank& bank,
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

ReconstituteResult reconstitute_to_file(const ReconstituteOptions& given, Progress& progress) {
  validate(given);
  ReconstituteOptions o = given;
  // Read from the bank only when the format keeps some (STL keeps none).
  o.attributes = stream::format_from_extension(o.output) != stream::MeshFormat::Stl;
  stream::InputFiles inputs;
  add_read_files(inputs, o.bank, "bank");
  if (o.exaggeration.regions) inputs.add(*o.exaggeration.regions, "regions file");
  inputs.check_output(o.output, "`output`");
  return with_file_context(o.bank.string(), [&] {
    // Opened once: the provenance, the skin's texture and the reconstitution read the same bank.
    const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
    const std::vector<std::string> provenance = provenance_of(o, bank);
    const OutputTexture texture = output_texture(o, bank.info(o.skin), inputs, progress);
    ReconstituteResult r = reconstitute_in(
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

ReconstituteResult reconstitute_to_mesh(const ReconstituteOptions& o, Mesh& out, Progress& progress) {
  return reconstitute(
      o,
      [&](std::uint64_t vertices, std::uint64_t triangles, const stream::AttributeLayout&) {
        return std::make_unique<MemoryWriter>(out, vertices, triangles);
      },
      progress);
}

ReconstituteResult reconstitute(const ReconstituteOptions& o, const MeshSink& sink, Progress& progress) {
  validate(o);
  return reconstitute_in(o, store::Bank::open(o.bank, store::OpenMode::ReadOnly), sink, progress);
}

namespace {

//! One reconstitution's state, shared by its stages: the skin subject open, the shape it goes on, the
//! reconstitutors that place its vertices, which vertices and faces are kept, and the counts reported.
class Reconstitution {
 public:
  Reconstitution(const ReconstituteOptions& o, const store::Bank& bank, Progress& progress)
      : o_(o),
        bank_(bank),
        progress_(progress),
        shape_id_(o.shape.empty() ? o.skin : o.shape),
        skin_(bank.open_subject(o.skin)),
        info_(skin_.info()),
        nv_(info_.vertex_count),
        nf_(info_.triangle_count),
        as_stored_(o.unmapped == Unmapped::AsStored),
        crop_(o.outside == Outside::Crop && !as_stored_) {
    correction_options_.kernel = o.kernel;
  }

  //! The shape (given, or the shape subject's base model, exaggerated) and the reconstitutors that
  //! place the skin's tuples and unmapped vertices on it, in the shape's frame.
  void place_on_shape();
  //! Reads the correction data, marks the mapped vertices and (crop) the vertices left out.
  void mark_vertices();
  //! Places the holes by their networks and prepares the outside field (follow) or drops the outside
  //! vertices (crop).
  void correct_unmapped_vertices();
  //! Counts the faces that will be written (every vertex of a kept face has its place).
  void count_kept_faces();
  //! The writer the sink makes for the counts and attributes now known.
  std::unique_ptr<stream::MeshWriter> open_writer(const MeshSink& sink);
  //! Streams the vertices through the reconstitutors (read, evaluate in parallel, write in order).
  void write_vertices(stream::MeshWriter& writer);
  //! Recomputed normals only: the held vertices with the result's area-weighted normals.
  void write_held_vertices(stream::MeshWriter& writer);
  void write_faces(stream::MeshWriter& writer);
  ReconstituteResult summary(std::chrono::steady_clock::time_point start);

  bool recompute_normals() const { return recompute_normals_; }

 private:
  std::string bank_error(const std::string& problem) const { return o_.bank.string() + ": " + problem; }
  void read_correction_rows(std::uint64_t first, std::size_t n);
  bool face_kept(const Tri& t) const;
  //! Whether a face is kept depends on its vertices being mapped: without correction data, unless as
  //! stored (where every vertex has its place).
  bool faces_need_mapped() const { return !correction_ && !as_stored_; }
  //! Every stored face is written as it is: no vertex ranking drops any and none waits on a mapping.
  bool every_face_kept() const { return !ranked_ && !faces_need_mapped(); }
  //! Rows [first, first + n) of the stored attributes that go with the kept vertices, into out.
  void kept_attributes(std::uint64_t first_row, std::size_t n, stream::VertexAttributes& out);
  std::shared_ptr<ReconstituteChunk> read_chunk(tbb::flow_control& fc);
  void write_chunk(const ReconstituteChunk& c, stream::MeshWriter& writer);
  //! Calls use(kept faces, renumbered; their corner texture coordinates) for every block of faces.
  template <class Use>
  void each_kept_face_block(bool with_corners, const Use& use);

  const ReconstituteOptions& o_;
  const store::Bank& bank_;
  Progress& progress_;
  ReconstituteResult r_;
  const std::string shape_id_;
  store::SubjectReader skin_;
  const store::SubjectInfo& info_;
  const std::uint64_t nv_, nf_;
  std::uint64_t nu_ = 0;
  const bool as_stored_, crop_;
  CorrectionOptions correction_options_;

  FramedBase shape_;
  std::vector<Vec3f> base_from_;  // the skin's base model, in the output frame
  std::optional<Reconstitutor> rec_;
  std::optional<store::TwoStageRecord> two_;

  std::optional<store::CorrectionRecord> correction_;
  std::uint64_t clusters_ = 0;
  std::vector<std::uint8_t> row_covered_;
  std::vector<std::uint32_t> row_cluster_;
  bool ranked_ = false;
  VertexRank rank_{0};
  std::vector<bool> mapped_;
  std::vector<Vec3f> hole_placed_;        // in unmapped-list order
  std::vector<std::uint64_t> hole_rows_;  // their rows of the unmapped list, increasing
  std::unique_ptr<OutsideField> outside_field_;
  std::uint64_t kept_faces_ = 0;
  std::vector<Tri> faces_;

  stream::AttributeLayout layout_;
  bool recompute_normals_ = false, vertex_attributes_ = false, corner_texcoords_ = false;
  std::vector<Vec3f> held_;  // with recomputed normals, the vertices until the faces are summed over
  std::uint64_t next_vertex_ = 0, next_unmapped_ = 0, next_hole_ = 0;
  std::vector<std::uint32_t> um_index_;
  std::vector<Vec3f> um_pos_;
};

void Reconstitution::place_on_shape() {
  if (!o_.base && bank_.info(shape_id_).base_loop_levels != info_.base_loop_levels)
    throw InvalidInput("subjects '" + o_.skin + "' and '" + shape_id_ +
                       "' have base models of different levels");
  const store::TemplateRecord tmpl = bank_.read_template();
  const SubdivisionHierarchy hierarchy(tmpl.mesh, int(info_.base_loop_levels), int(info_.domain_levels));

  shape_ = o_.base ? *o_.base : framed_base(bank_, shape_id_);
  if (shape_.base.size() != hierarchy.base_vertex_count())
    throw InvalidInput("the shape has " + std::to_string(shape_.base.size()) + " base vertices, skin '" +
                       o_.skin + "' needs " + std::to_string(hierarchy.base_vertex_count()));
  if (o_.exaggeration.factor != 0) {
    const Exaggerator exaggerator(bank_, tmpl, hierarchy, o_.exaggeration);
    r_.exaggeration = exaggerator.apply(shape_, "reconstitute", progress_);
  }

  // The skin's offsets and unmapped positions are in the skin's scan frame; the output is in the shape's.
  double offset_scale = 1;
  SimilarityTransform unmapped_map;
  if (shape_id_ != o_.skin) {
    const SimilarityTransform skin_to_scan = to_transform(info_.to_scan);
    offset_scale = shape_.to_scan.scale / skin_to_scan.scale;
    unmapped_map = shape_.to_scan.compose(skin_to_scan.inverse());
  }
  const Reconstitutor base_rec(hierarchy.domain(shape_.base), offset_scale, unmapped_map);
  // The base model's change, in the output frame: drives the outside parts and the simplified model's
  // unmapped points.
  base_from_ = skin_.base_vertices();
  for (Vec3f& p : base_from_) p = base_rec.place_unmapped(p);
  if (base_from_.size() != shape_.base.size())
    throw InvalidInput("subjects '" + o_.skin + "' and '" + shape_id_ +
                       "' have base models of different sizes");
  // The domain the skin's tuples are on: the base model's, or (two-stage subjects) the reconstituted
  // simplified model's, chosen by what the subject stores.
  two_ = skin_.read_two_stage();
  rec_.emplace(skin_reconstitutor(two_, base_rec, base_from_, shape_.base, offset_scale, unmapped_map,
                                  correction_options_));
}

void Reconstitution::read_correction_rows(std::uint64_t first, std::size_t n) {
  row_covered_.resize(n);
  row_cluster_.resize(n);
  skin_.read_correction_rows(first, row_covered_, row_cluster_, clusters_);
}

void Reconstitution::mark_vertices() {
  // Which vertices are mapped decides which faces are written; the PLY header needs the count first.
  nu_ = skin_.unmapped_count();
  // The per-unmapped rows (5 bytes per unmapped vertex, most of a head) are read chunk by chunk.
  if (!as_stored_) correction_ = skin_.read_correction(store::CorrectionRows::Deferred);
  clusters_ = correction_ ? correction_->cluster_start.size() - 1 : 0;
  // Cropping drops vertices (and renumbers faces): the scan's outside vertices, and for a two-stage
  // subject also the vertices on simplified-model faces that touch an outside simplified vertex
  // (at the scan level the simplified model covers everything).
  ranked_ = crop_ && (correction_ || two_);
  rank_ = VertexRank(ranked_ ? nv_ : 0);
  std::vector<bool> outside_face;
  if (two_ && crop_) {
    std::vector<bool> outside_vertex(two_->simplified.vertices.size(), false);
    for (std::size_t i = 0, k = 0; i < two_->tuples.size(); ++i)
      if (!two_->tuples[i].mapped()) outside_vertex[i] = !two_->correction.unmapped_covered[k++];
    outside_face.resize(two_->simplified.faces.size());
    for (std::size_t f = 0; f < outside_face.size(); ++f)
      for (std::uint32_t v : two_->simplified.faces[f])
        outside_face[f] = outside_face[f] || outside_vertex[v];
  }
  // The skin is read here only for what is decided before the vertices stream: which faces are
  // written without correction data, and (two-stage crop) which vertices are dropped; otherwise the
  // one pass that writes the vertices reads it.
  if (!faces_need_mapped() && outside_face.empty()) return;
  mapped_.assign(nv_, false);
  std::vector<SkinTuple> buf;
  for (std::uint64_t first = 0; first < nv_; first += o_.chunk) {
    buf.resize(std::min<std::uint64_t>(o_.chunk, nv_ - first));
    skin_.read_skin(first, buf);
    for (std::size_t i = 0; i < buf.size(); ++i) {
      mapped_[first + i] = buf[i].mapped();
      if (!outside_face.empty() && buf[i].mapped() &&
          outside_face[ancestor_face(buf[i].triangle, int(two_->levels))])
        rank_.drop(first + i);
    }
  }
}

void Reconstitution::correct_unmapped_vertices() {
  // Detail correction. The holes (few: the unmapped vertices inside the base's coverage) are placed up
  // front by their clusters' networks; the parts outside the template (most of the unmapped vertices
  // of a head) are moved chunk by chunk while the vertices stream by one smooth field, so no list of
  // them is held.
  if (!correction_) return;
  const CorrectionCenters centers = correction_centers(*rec_, *correction_);
  std::vector<Vec3f> holes;
  std::vector<std::uint32_t> hole_cluster;
  std::vector<std::uint32_t> index;
  std::vector<Vec3f> original;
  for (std::uint64_t first = 0; first < nu_; first += o_.chunk) {
    const std::size_t here = std::min<std::uint64_t>(o_.chunk, nu_ - first);
    read_correction_rows(first, here);
    bool any = false;
    for (std::size_t k = 0; k < here && !any; ++k) any = row_covered_[k] != 0;
    if (!any) continue;
    index.resize(here);
    original.resize(here);
    skin_.read_unmapped(first, index, original);
    for (std::size_t k = 0; k < here; ++k) {
      const std::uint32_t c = row_cluster_[k];
      if (c == CorrectionProblem::kOutside) continue;
      holes.push_back(rec_->place_unmapped(original[k]));
      hole_cluster.push_back(c);
      hole_rows_.push_back(first + k);
    }
  }
  const CorrectionProblem problem =
      correction_problem(*correction_, holes, hole_cluster, centers, base_from_, shape_.base);
  progress_.set_label("correcting unmapped vertices");
  CorrectionResult result = correct_unmapped(problem, false, correction_options_);
  hole_placed_ = std::move(result.positions);
  r_.corrected = true;
  r_.clusters = result.clusters;
  r_.fallbacks = result.fallbacks;
  r_.holes = holes.size();
  r_.outside = nu_ - holes.size();
  if (!crop_ && r_.outside > 0)
    outside_field_ = std::make_unique<OutsideField>(problem, correction_options_,
                                                    r_.outside >= correction_options_.lattice_min_points);
  if (crop_)
    for (std::uint64_t first = 0; first < nu_; first += o_.chunk) {
      const std::size_t here = std::min<std::uint64_t>(o_.chunk, nu_ - first);
      index.resize(here);
      original.resize(here);
      skin_.read_unmapped(first, index, original);
      read_correction_rows(first, here);
      for (std::size_t k = 0; k < here; ++k)
        if (!row_covered_[k]) rank_.drop(index[k]);
    }
}

// A face is written unless it touches a vertex without a place: every vertex has one with correction
// data, except the cropped ones; without correction data, the unmapped ones. As stored, every vertex
// has its place.
bool Reconstitution::face_kept(const Tri& t) const {
  if (ranked_) return rank_.kept(t[0]) && rank_.kept(t[1]) && rank_.kept(t[2]);
  if (!faces_need_mapped()) return true;
  return bool(mapped_[t[0]] && mapped_[t[1]] && mapped_[t[2]]);
}

void Reconstitution::count_kept_faces() {
  if (ranked_) {
    rank_.finalize();
    r_.vertices_dropped = nv_ - rank_.kept_count();
  }
  // Every face is kept when every vertex has its place: the faces are then read once, as they are
  // written (read_faces checks their indices).
  if (every_face_kept()) {
    kept_faces_ = nf_;
    return;
  }
  for (std::uint64_t first = 0; first < nf_; first += o_.chunk) {
    faces_.resize(std::min<std::uint64_t>(o_.chunk, nf_ - first));
    skin_.read_faces(first, faces_);
    for (const Tri& t : faces_) kept_faces_ += face_kept(t);
  }
}

std::unique_ptr<stream::MeshWriter> Reconstitution::open_writer(const MeshSink& sink) {
  // The output's attributes: the skin subject's, with normals recomputed from the result unless it is
  // the subject's own geometry.
  layout_ = o_.attributes ? skin_.attributes() : stream::AttributeLayout{};
  const bool own_geometry = !o_.base && shape_id_ == o_.skin && o_.exaggeration.factor == 0;
  recompute_normals_ = layout_.normals && !own_geometry;
  vertex_attributes_ = layout_.colour != stream::ColourType::None || layout_.normals ||
                       layout_.texcoords == stream::TexCoordKind::PerVertex;
  corner_texcoords_ = layout_.texcoords == stream::TexCoordKind::PerCorner;
  if (recompute_normals_) held_.reserve(nv_ - r_.vertices_dropped);
  return sink(nv_ - r_.vertices_dropped, kept_faces_, layout_);
}

void Reconstitution::kept_attributes(std::uint64_t first_row, std::size_t n, stream::VertexAttributes& out) {
  stream::VertexAttributes rows;
  skin_.read_attributes(first_row, n, rows);
  if (r_.vertices_dropped == 0) {
    out = std::move(rows);
    return;
  }
  out.clear();
  keep_attribute_rows(
      rows, n, layout_.colour_channels, [&](std::size_t i) { return rank_.kept(first_row + i); }, out);
}

std::shared_ptr<ReconstituteChunk> Reconstitution::read_chunk(tbb::flow_control& fc) {
  const std::uint64_t first = next_vertex_;
  if (first >= nv_) {
    fc.stop();
    return nullptr;
  }
  auto c = std::make_shared<ReconstituteChunk>();
  c->first = first;
  c->tuples.resize(std::min<std::uint64_t>(o_.chunk, nv_ - first));
  skin_.read_skin(first, c->tuples);
  c->out.resize(c->tuples.size());
  // Unmapped vertices of this chunk, from the stored original positions (in scan order).
  std::size_t here = 0;
  for (const SkinTuple& t : c->tuples) here += !t.mapped();
  if (next_unmapped_ + here > nu_) throw StoreError(bank_error("unmapped vertex list is short"));
  um_index_.resize(here);
  um_pos_.resize(here);
  if (here) skin_.read_unmapped(next_unmapped_, um_index_, um_pos_);
  for (std::size_t k = 0; k < here; ++k) {
    const std::uint64_t v = um_index_[k];
    if (v < first || v >= first + c->tuples.size() || c->tuples[v - first].mapped())
      throw StoreError(bank_error("unmapped vertex list does not match the skin"));
    // The holes' rows were found when they were placed; every other unmapped vertex is outside.
    if (next_hole_ < hole_rows_.size() && hole_rows_[next_hole_] == next_unmapped_ + k) {
      c->out[v - first] = hole_placed_[next_hole_++];
    } else {
      c->out[v - first] = um_pos_[k];  // placed with the evaluation, in parallel
      c->outside.push_back(std::uint32_t(v - first));
    }
  }
  next_unmapped_ += here;
  if (vertex_attributes_ && !recompute_normals_) kept_attributes(first, c->tuples.size(), c->attributes);
  next_vertex_ += c->tuples.size();
  return c;
}

void Reconstitution::write_chunk(const ReconstituteChunk& c, stream::MeshWriter& writer) {
  const std::vector<Vec3f>& v = r_.vertices_dropped > 0 ? c.kept : c.out;
  if (recompute_normals_)
    held_.insert(held_.end(), v.begin(), v.end());
  else if (vertex_attributes_)
    writer.write_attributed_vertices(v, c.attributes);
  else
    writer.write_vertices(v);
  progress_.advance(c.out.size());
}

void Reconstitution::write_vertices(stream::MeshWriter& writer) {
  progress_.set_label("reconstituting", nv_);
  using Chunk = std::shared_ptr<ReconstituteChunk>;
  const std::size_t tokens = 2 * std::max<std::size_t>(1, std::thread::hardware_concurrency());
  tbb::parallel_pipeline(
      tokens, tbb::make_filter<void, Chunk>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) {
                return read_chunk(fc);
              }) & tbb::make_filter<Chunk, Chunk>(tbb::filter_mode::parallel, [&](Chunk c) {
                rec_->evaluate(c->tuples, c->out);
                for (std::uint32_t i : c->outside) c->out[i] = rec_->place_unmapped(c->out[i]);
                if (outside_field_)
                  for (std::uint32_t i : c->outside) c->out[i] = outside_field_->move(c->out[i]);
                if (r_.vertices_dropped > 0)
                  for (std::size_t i = 0; i < c->out.size(); ++i)
                    if (rank_.kept(c->first + i)) c->kept.push_back(c->out[i]);
                return c;
              }) & tbb::make_filter<Chunk, void>(tbb::filter_mode::serial_in_order, [&](Chunk c) {
                write_chunk(*c, writer);
              }));
}

template <class Use>
void Reconstitution::each_kept_face_block(bool with_corners, const Use& use) {
  // Reading (and decoding) the next block goes on while this one is used: two stages in order, so
  // the bank is read by one thread at a time.
  struct FaceBlock {
    std::vector<Tri> faces, kept;
    std::vector<CornerTexCoords> corners, kept_corners;
  };
  using Block = FaceBlock*;
  // As many blocks as tokens, taken in turn: with both stages in order, block k is taken again only
  // once the block `tokens` before it has been used.
  constexpr std::size_t tokens = 2;
  std::array<FaceBlock, tokens> blocks;
  std::uint64_t next = 0, taken = 0;
  tbb::parallel_pipeline(
      tokens, tbb::make_filter<void, Block>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) {
                if (next >= nf_) {
                  fc.stop();
                  return Block();
                }
                Block b = &blocks[taken++ % tokens];
                b->kept.clear();
                b->kept_corners.clear();
                b->faces.resize(std::min<std::uint64_t>(o_.chunk, nf_ - next));
                skin_.read_faces(next, b->faces);
                if (with_corners) {
                  b->corners.resize(b->faces.size());
                  skin_.read_corner_texcoords(next, b->corners);
                }
                next += b->faces.size();
                return b;
              }) & tbb::make_filter<Block, void>(tbb::filter_mode::serial_in_order, [&](Block b) {
                const bool all = every_face_kept();
                if (!all) {
                  for (std::size_t k = 0; k < b->faces.size(); ++k) {
                    const Tri& t = b->faces[k];
                    if (!face_kept(t)) continue;
                    if (r_.vertices_dropped > 0)
                      b->kept.push_back({std::uint32_t(rank_.rank(t[0])), std::uint32_t(rank_.rank(t[1])),
                                         std::uint32_t(rank_.rank(t[2]))});
                    else
                      b->kept.push_back(t);
                    if (with_corners) b->kept_corners.push_back(b->corners[k]);
                  }
                }
                use(all ? b->faces : b->kept, all ? b->corners : b->kept_corners);
              }));
}

void Reconstitution::write_held_vertices(stream::MeshWriter& writer) {
  // Area-weighted normals of the result, then the vertices with them and the other attributes.
  std::vector<Vec3f> normals;
  {
    NormalAccumulator sum(held_);
    each_kept_face_block(
        false, [&](const std::vector<Tri>& block, const std::vector<CornerTexCoords>&) { sum.add(block); });
    normals = std::move(sum).normals();
  }
  stream::VertexAttributes rows;
  std::size_t written = 0;
  for (std::uint64_t f = 0; f < nv_; f += o_.chunk) {
    const std::size_t n = std::size_t(std::min<std::uint64_t>(o_.chunk, nv_ - f));
    kept_attributes(f, n, rows);
    const std::size_t here = rows.normals.size();
    std::copy_n(normals.begin() + std::ptrdiff_t(written), here, rows.normals.begin());
    writer.write_attributed_vertices(std::span<const Vec3f>(held_).subspan(written, here), rows);
    written += here;
  }
}

void Reconstitution::write_faces(stream::MeshWriter& writer) {
  progress_.set_label("writing the faces");
  each_kept_face_block(corner_texcoords_,
                       [&](const std::vector<Tri>& block, const std::vector<CornerTexCoords>& uv) {
                         if (corner_texcoords_)
                           writer.write_textured_triangles(block, uv);
                         else
                           writer.write_triangles(block);
                       });
}

ReconstituteResult Reconstitution::summary(std::chrono::steady_clock::time_point start) {
  r_.vertices = nv_ - r_.vertices_dropped;
  r_.stages = two_ ? 2 : 1;
  r_.unmapped = nu_;
  r_.triangles = kept_faces_;
  r_.triangles_dropped = nf_ - kept_faces_;
  r_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r_;
}

ReconstituteResult reconstitute_in(const ReconstituteOptions& o, const store::Bank& bank,
                                   const MeshSink& sink, Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  Reconstitution run(o, bank, progress);
  run.place_on_shape();
  run.mark_vertices();
  run.correct_unmapped_vertices();
  run.count_kept_faces();
  const std::unique_ptr<stream::MeshWriter> writer = run.open_writer(sink);
  run.write_vertices(*writer);
  if (run.recompute_normals()) run.write_held_vertices(*writer);
  run.write_faces(*writer);
  writer->finish();
  return run.summary(start);
}

}  // namespace

}  // namespace skinbank::pipeline
