// The add operation: fit a scan, capture its 3D skin, store both in the bank (method.md steps 1-5).
// Vertices move through a TBB parallel_pipeline in chunks: serial read, parallel map, serial write.
// The scan's attributes (colours, normals, texture coordinates) travel with the vertices and faces
// they belong to and are stored beside the skin.
#include "pipeline/add.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_pipeline.h>

#include <atomic>
#include <chrono>
#include <ctime>
#include <future>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "compute/point_to_surface.h"
#include "pipeline/bank_contents.h"
#include "pipeline/detail/correction_capture.h"
#include "pipeline/detail/process.h"
#include "pipeline/detail/read_ahead.h"
#include "pipeline/detail/two_stage.h"
#include "pipeline/operation_options.h"
#include "store/bank.h"
#include "stream/file_hash.h"
#include "stream/mesh_reader.h"
#include "stream/output_guard.h"
#include "stream/partial_files.h"
#include "stream/texture_file.h"

namespace skinbank::pipeline {
namespace {

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::ostringstream s;
  s << std::put_time(&tm, "%Y-%m-%dT%H:%M:%SZ");
  return s.str();
}

//! A batch of scan faces and, for a scan with per-corner texture coordinates, theirs.
struct FaceBatch {
  std::vector<Tri> faces;
  std::vector<CornerTexCoords> texcoords;
};

struct AddChunk {
  std::vector<Vec3f> points;
  stream::VertexAttributes attributes;  //!< of the points, when the scan has per-vertex attributes
  std::vector<SkinTuple> tuples;
  std::vector<Vec3f> unmapped;
  std::vector<std::uint8_t> unmapped_covered;
  std::size_t mapped = 0, covered = 0;
};

}  // namespace

LengthUnit parse_length_unit(const std::string& text) {
  if (text == "mm") return LengthUnit::Millimetre;
  if (text == "cm") return LengthUnit::Centimetre;
  if (text == "m") return LengthUnit::Metre;
  throw OptionError("unit", "must be mm, cm or m, not '" + text + "'");
}

const char* length_unit_name(LengthUnit u) {
  switch (u) {
    case LengthUnit::Millimetre:
      return "mm";
    case LengthUnit::Centimetre:
      return "cm";
    case LengthUnit::Metre:
      return "m";
    case LengthUnit::Unknown:
      break;
  }
  return "";
}

void validate(const AddOptions& o) {
  FitJobOptions fit = o.fit;
  fit.scan = o.scan;
  add_options().validate(o);
  validate(fit);
}

namespace {

//! Where the scan's texture image is and the hash of its bytes, so that outputs can carry it. An image
//! that is not there (or not a regular file of a texture's size) leaves both empty, with a warning:
//! the scan is still stored with its texture coordinates.
void record_texture(const std::filesystem::path& scan, store::SubjectInfo& info, Progress& progress) {
  if (info.texture_file.empty()) return;
  const std::filesystem::path image = stream::texture_path(scan, info.texture_file);
  try {
    stream::check_texture_file(image);
    info.texture_hash = stream::hash_file(image);
    info.texture_source = image.string();
  } catch (const FormatError& e) {
    progress.warn(std::string(e.what()) + ": outputs of this subject will have its texture coordinates but " +
                  "not its texture image");
  }
}

//! One add's state, shared by its stages. The members are declared in the order the run makes them,
//! so that they are undone in the reverse order when a stage throws: the subject's writer before the
//! bank this run created is removed, the interrupt registrations before the bank releases the lock.
class Addition {
 public:
  Addition(const AddOptions& o, Progress& progress)
      : o_(o),
        progress_(progress),
        lock_(store::WriteLock::acquire(o.bank)),  // a second writer fails now
        lock_file_(store::WriteLock::lock_file(o.bank)),
        existed_(!store::Bank::is_new(o.bank)) {}  // a 0-byte file (mktemp) becomes a new bank

  //! The bank's template when the bank exists (and the id is free there); a new bank's otherwise.
  void read_template();
  //! Fits the template to the scan while its content hash is computed; then opens an existing bank
  //! for writing.
  void fit_scan();
  //! The domain the scan maps onto: the base model's, or (two stages) the simplified model's.
  void build_domain();
  //! Creates the bank when it is new (removed again if the run fails) and begins the subject.
  void begin_subject();
  void map_vertices();
  void store_faces();
  //! Detail correction data (the unmapped vertices' mapped neighbours, as RBF centers), the two-stage
  //! record, then the commit.
  void capture_correction_and_commit();
  AddResult result(std::chrono::steady_clock::time_point start) const;

 private:
  void check_id(const store::Bank& b) const {
    if (b.contains(o_.id) && !o_.replace)
      throw StoreError("subject '" + o_.id + "' already exists in " + o_.bank.string() + " (use `replace`)");
  }
  store::SubjectInfo subject_info() const;
  AddChunk* read_chunk(tbb::flow_control& fc);
  void map_chunk(AddChunk& c);
  void store_chunk(AddChunk& c);

  const AddOptions& o_;
  Progress& progress_;
  // The bank is only read until the fit has passed its check: a refused scan leaves it as it was, byte
  // for byte.
  store::TemplateRecord tmpl_;
  std::optional<store::Bank> bank_;
  std::optional<store::WriteLock> lock_;
  // An interrupt (SIGINT, SIGTERM) removes the files this run made: the lock file (unlinked while still
  // held, as a writer releasing it does), and a bank this run created until its first subject is
  // committed. Declared after `bank_`, so they are unregistered before the bank releases the lock.
  const stream::PartialFile lock_file_;
  std::optional<stream::PartialFile> new_bank_file_;
  const bool existed_;
  std::optional<SubdivisionHierarchy> hierarchy_;
  FitJobResult fit_;
  std::string hash_;
  std::optional<PointMapper> scan_mapper_;
  std::vector<Tri> base_faces_;
  std::optional<store::TwoStageRecord> two_;
  // A bank created by this run is removed again if the run fails: a failed first add leaves nothing.
  bool created_ = false;
  struct RemoveOnFailure {
    std::optional<store::Bank>& bank;
    const std::filesystem::path& path;
    bool& armed;
    ~RemoveOnFailure() {
      if (!armed) return;
      bank.reset();
      std::error_code ec;
      std::filesystem::remove(path, ec);
    }
  } cleanup_{bank_, o_.bank, created_};
  std::unique_ptr<stream::MeshReader> reader_;
  bool vertex_attributes_ = false;
  store::SubjectInfo info_;
  std::optional<store::SubjectWriter> writer_;
  std::optional<CorrectionCapture> correction_;
  tbb::enumerable_thread_specific<std::vector<std::uint32_t>> scratch_;
  // The chunks live in a ring of slots owned here, not in the pipeline: a pipeline ended by an
  // exception (a full disk in append_skin) does not destroy the items it still holds. At most one
  // chunk per slot is in flight and they leave the last, in-order stage in order, so a slot is free
  // again when the first stage comes round to it.
  std::vector<AddChunk> slots_;
  std::size_t next_slot_ = 0;
  std::size_t mapped_ = 0, covered_ = 0, read_ = 0, written_ = 0;
  std::uint64_t triangles_ = 0;
  std::size_t simplified_mapped_ = 0;
};

void Addition::read_template() {
  if (existed_) {
    const store::Bank reading = store::Bank::open(o_.bank, store::OpenMode::ReadOnly);
    tmpl_ = reading.read_template();
    check_id(reading);
  } else {
    const TemplateFiles files = find_template(o_.template_mesh, o_.template_landmarks);
    // The template found (not only one given) is read too: a new bank must not be written over it.
    stream::InputFiles({{files.mesh, "template"}, {files.landmarks, "template landmark file"}})
        .check_output(o_.bank, "the bank");
    tmpl_ = load_template(files);
  }
  hierarchy_.emplace(tmpl_.mesh, o_.fit.base_levels, o_.domain_levels);
}

void Addition::fit_scan() {
  // The content hash reads the file while the fit's first passes parse it (the page cache serves both).
  std::atomic<bool> stop_hashing{false};
  std::future<std::string> hashing =
      std::async(std::launch::async, [&] { return stream::hash_file(o_.scan, &stop_hashing); });
  const struct StopHashing {  // a failed fit does not wait for the rest of the file
    std::atomic<bool>& stop;
    ~StopHashing() { stop = true; }
  } stop_on_exit{stop_hashing};
  fit_ = run_fit(tmpl_, *hierarchy_, o_.fit, &progress_);
  hash_ = hashing.get();
  if (existed_) {
    bank_.emplace(store::Bank::open(o_.bank, std::move(*lock_)));
    check_id(*bank_);
  }
}

void Addition::build_domain() {
  // The domain of the base model exactly as it is stored (floats), so reconstitution rebuilds the same
  // domain bit for bit.
  trim_heap();  // the proxy and its BVH
  progress_.set_label("building domain");
  scan_mapper_.emplace(hierarchy_->domain(fit_.fit.base), o_.mapping);
  // Only the base faces are needed from here on: the template's subdivision steps do not stay for
  // the mapping.
  base_faces_ = hierarchy_->base_faces();
  hierarchy_.reset();
  trim_heap();
  // Two-stage (paper 000 section 4): the scan maps onto the subdivided simplified model, which maps
  // onto the base model's domain; the base model's mapper is then only needed to capture the
  // simplified model.
  if (o_.stages == 2) {
    progress_.set_label("simplified model (two-stage)");
    two_ = capture_simplified(fit_.proxy, *scan_mapper_, o_.two_stage, o_.correction);
    fit_.proxy = {};
    const SimplifiedDomain domain(two_->simplified.faces, std::uint32_t(two_->simplified.vertices.size()),
                                  o_.two_stage.levels);
    scan_mapper_.emplace(domain.domain(two_->simplified.vertices), o_.mapping);  // destroys the base's first
  }
}

store::SubjectInfo Addition::subject_info() const {
  store::SubjectInfo info;
  info.texture_file = reader_->info().attributes.texture;
  record_texture(o_.scan, info, progress_);
  info.id = o_.id;
  info.source_file = o_.scan.filename().string();
  info.source_hash = hash_;
  info.vertex_count = fit_.scan_vertices;
  info.triangle_count = fit_.scan_triangles;
  info.base_loop_levels = std::uint32_t(o_.fit.base_levels);
  info.domain_levels = std::uint32_t(o_.domain_levels);
  info.fit_rms = fit_.distances.rms / fit_.scan_diagonal;
  info.fit_max = fit_.distances.max / fit_.scan_diagonal;
  info.tool_version = SKINBANK_VERSION;
  info.created_utc = utc_now();
  const SimilarityTransform& t = fit_.fit.to_scan;
  info.to_scan.scale = t.scale;
  info.to_scan.rotation = t.rotation;
  info.to_scan.translation = {t.translation.x, t.translation.y, t.translation.z};
  nlohmann::json params = fit_.parameters;
  add_options().store(o_, params);
  if (o_.unit != LengthUnit::Unknown) params["scan_diagonal"] = fit_.scan_diagonal;  // errors as lengths
  params["newton_steps"] = o_.mapping.tuple.max_newton_steps;
  if (o_.stages != 2)
    for (const char* two_stage_only : {"simplified_triangles", "simplified_levels"})
      params.erase(two_stage_only);
  params["lengths_relative_to"] = "domain bounding-box diagonal";
  info.parameters_json = params.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  record_fit_check(fit_, info);
  return info;
}

void Addition::begin_subject() {
  if (!bank_) {
    new_bank_file_.emplace(o_.bank);
    const stream::PartialFile creating(store::Bank::creating_path(o_.bank));
    bank_.emplace(store::Bank::create(o_.bank, tmpl_, std::move(*lock_)));
    created_ = true;
  }
  reader_ = stream::MeshReader::open(o_.scan);
  if (reader_->info().vertex_count != fit_.scan_vertices)
    throw FormatError(o_.scan.string(), "the file changed while it was being read");
  const stream::AttributeLayout& layout = reader_->info().attributes;
  vertex_attributes_ = layout.colour != stream::ColourType::None || layout.normals ||
                       layout.texcoords == stream::TexCoordKind::PerVertex;
  store::SubjectHeader header;
  header.attributes = layout;
  header.info = subject_info();
  header.landmarks = fit_.landmarks;
  header.base_vertices = fit_.fit.base;
  header.base_faces = std::move(base_faces_);
  writer_.emplace(bank_->begin_subject(header, o_.replace));
  info_ = header.info;
}

AddChunk* Addition::read_chunk(tbb::flow_control& fc) {
  AddChunk* c = &slots_[next_slot_++ % slots_.size()];
  *c = AddChunk{};
  c->points.resize(o_.chunk);
  const std::size_t n = vertex_attributes_ ? reader_->read_vertices_and_attributes(c->points, c->attributes)
                                           : reader_->read_vertices(c->points);
  if (n == 0) {
    if (read_ != fit_.scan_vertices)
      throw FormatError(o_.scan.string(), "fewer vertices than the header declares");
    fc.stop();
    return nullptr;
  }
  read_ += n;
  c->points.resize(n);
  return c;
}

void Addition::map_chunk(AddChunk& c) {
  auto& local = scratch_.local();
  c.tuples.resize(c.points.size());
  // Consecutive scan vertices are mostly neighbours: each coverage test is bounded by the triangle the
  // last one found (the answers do not depend on it).
  std::uint32_t coverage_hint = PointMapper::kNoHint;
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    SkinTupleD tuple;
    if (scan_mapper_->map(c.points[i], tuple, local)) {
      c.tuples[i] = {tuple.triangle, float(tuple.u), float(tuple.v), float(tuple.d)};
      ++c.mapped;
      ++c.covered;
    } else {
      c.unmapped.push_back(c.points[i]);
      // Two-stage: what lies outside the template is decided on the simplified model (its outside
      // points follow the base model's change); at the scan level every unmapped vertex is a hole of
      // the simplified model's domain, placed from its own mapped neighbours so that it stays
      // attached to them.
      const bool inside = two_ || scan_mapper_->covered(c.points[i], &coverage_hint);
      c.unmapped_covered.push_back(inside ? 1 : 0);
      if (inside) ++c.covered;
    }
  }
}

void Addition::store_chunk(AddChunk& c) {
  writer_->append_skin(c.tuples, c.unmapped);
  if (vertex_attributes_) writer_->append_attributes(c.attributes);
  for (std::size_t i = 0, k = 0; i < c.tuples.size(); ++i)
    if (!c.tuples[i].mapped()) {
      correction_->add_unmapped(std::uint32_t(written_ + i), c.unmapped_covered[k] != 0);
      ++k;
    }
  written_ += c.tuples.size();
  mapped_ += c.mapped;
  covered_ += c.covered;
  progress_.advance(c.points.size());
  c = AddChunk{};  // its buffers freed now
}

void Addition::map_vertices() {
  progress_.set_label("mapping vertices", fit_.scan_vertices);
  correction_.emplace(fit_.scan_vertices);
  const std::size_t tokens = 2 * std::max<std::size_t>(1, std::thread::hardware_concurrency());
  slots_.resize(tokens);
  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void, AddChunk*>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) {
        return read_chunk(fc);
      }) & tbb::make_filter<AddChunk*, AddChunk*>(tbb::filter_mode::parallel, [&](AddChunk* c) {
        map_chunk(*c);
        return c;
      }) & tbb::make_filter<AddChunk*, void>(tbb::filter_mode::serial_in_order, [&](AddChunk* c) {
        store_chunk(*c);
      }));
  std::vector<AddChunk>().swap(slots_);
}

void Addition::store_faces() {
  // Parsing overlaps storing; each batch of several chunks is compressed in parallel. The mapper is not
  // needed while they stream: only its domain is kept (the BVH and the per-triangle tables are built
  // again for detail correction).
  NormalMesh domain = std::move(*scan_mapper_).take_domain();
  scan_mapper_.reset();
  trim_heap();  // the mapping pipeline's chunks and the mapper
  progress_.set_label("storing faces");
  // Two bank chunks (16,384 faces each) per core and batch, two batches in flight.
  const std::size_t face_batch = std::max<std::size_t>(2, std::thread::hardware_concurrency()) << 15;
  const bool corner_texcoords = reader_->info().attributes.texcoords == stream::TexCoordKind::PerCorner;
  read_ahead<FaceBatch>(
      [&](FaceBatch& batch) {
        batch.faces.reserve(face_batch);
        if (!corner_texcoords) return reader_->read_triangles(batch.faces, face_batch) > 0;
        return reader_->read_triangles_and_texcoords(batch.faces, batch.texcoords, face_batch) > 0;
      },
      [&](const FaceBatch& batch) {
        writer_->append_faces(batch.faces, batch.texcoords);
        correction_->add_faces(batch.faces);
        triangles_ += batch.faces.size();
      });
  trim_heap();  // the face batches
  scan_mapper_.emplace(std::move(domain), o_.mapping);
}

void Addition::capture_correction_and_commit() {
  ReaderVertices scan_vertices(*reader_);
  const store::CorrectionRecord record =
      correction_->finish(scan_vertices, o_.scan.string(), *scan_mapper_, o_.correction, &progress_,
                          store::CorrectionRows::Deferred);
  scan_mapper_.reset();  // not needed for writing and committing
  trim_heap();
  writer_->write_correction(record);
  if (two_) {
    for (const SkinTuple& s : two_->tuples) simplified_mapped_ += s.mapped();
    writer_->write_two_stage(*two_);
  }
  info_.triangle_count = triangles_;
  info_.mapped_count = mapped_;
  info_.covered_count = covered_;
  writer_->commit(info_);
  created_ = false;  // committed: keep the bank
  new_bank_file_.reset();
}

AddResult Addition::result(std::chrono::steady_clock::time_point start) const {
  AddResult result;
  result.info = info_;
  result.automatic_landmarks = fit_.automatic;
  result.scan_diagonal = fit_.scan_diagonal;
  result.fit_summary = describe_fit(fit_);
  result.fit_check = fit_.check;
  result.refined = fit_.fit.projected;
  result.base_vertices = fit_.fit.base.size();
  result.holes = correction_->holes();
  result.outside = correction_->outside();
  if (two_) {
    result.simplified_vertices = two_->simplified.vertices.size();
    result.simplified_triangles = two_->simplified.faces.size();
    result.simplified_mapped = simplified_mapped_;
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

//! The options as the stages use them: the fit's scan, proxy and attributes, the id. \throw
//! InvalidInput for an id the bank cannot store, before the fit takes its seconds.
void complete_options(AddOptions& o) {
  o.fit.scan = o.scan;
  o.fit.keep_proxy = o.stages == 2;
  o.fit.attributes = stream::AttributeUse::Kept;
  o.fit.millimetres_per_unit = o.unit == LengthUnit::Millimetre   ? 1.0
                               : o.unit == LengthUnit::Centimetre ? 10.0
                               : o.unit == LengthUnit::Metre      ? 1000.0
                                                                  : NAN;
  if (o.id.empty()) o.id = o.scan.stem().string();
  if (!store::valid_subject_id(o.id))
    throw InvalidInput("invalid subject id '" + o.id +
                       "': use 1 to 128 characters from A-Z a-z 0-9 _ . - (not . or ..)");
}

//! No output may replace an input: the bank and the landmarks written are checked against the scan,
//! the landmark file and the template files given.
void check_outputs(const AddOptions& o) {
  stream::InputFiles inputs;
  inputs.add(o.scan, "scan");
  if (o.fit.landmarks) inputs.add(*o.fit.landmarks, "landmark file");
  if (o.template_mesh) inputs.add(*o.template_mesh, "template");
  if (o.template_landmarks) inputs.add(*o.template_landmarks, "template landmark file");
  inputs.check_output(o.bank, "the bank");
  add_read_files(inputs, o.bank, "bank");
  if (o.fit.landmarks_out) inputs.check_output(*o.fit.landmarks_out, "`landmarks_out`");
}

}  // namespace

AddResult add(const AddOptions& options, Progress& progress) {
  validate(options);
  AddOptions o = options;
  const auto start = std::chrono::steady_clock::now();
  progress.set_label("opening bank");
  complete_options(o);
  check_outputs(o);
  Addition run(o, progress);
  run.read_template();
  run.fit_scan();
  run.build_domain();
  run.begin_subject();
  run.map_vertices();
  run.store_faces();
  run.capture_correction_and_commit();
  return run.result(start);
}

}  // namespace skinbank::pipeline
