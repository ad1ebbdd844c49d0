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
#include "pipeline/operation_options.h"
#include "pipeline/process.h"
#include "pipeline/read_ahead.h"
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

}  // namespace

AddResult add(AddOptions o, Progress& progress) {
  validate(o);
  const auto start = std::chrono::steady_clock::now();
  progress.set_label("opening bank");
  o.fit.scan = o.scan;
  o.fit.keep_proxy = o.stages == 2;
  o.fit.attributes = stream::AttributeUse::Kept;
  if (o.id.empty()) o.id = o.scan.stem().string();
  // Before any work: the fit takes seconds, and its result could not be stored under this id.
  if (!store::valid_subject_id(o.id))
    throw InvalidInput("invalid subject id '" + o.id +
                       "': use 1 to 128 characters from A-Z a-z 0-9 _ . - (not . or ..)");
  stream::InputFiles inputs;  // nothing written may replace them
  inputs.add(o.scan, "scan");
  if (o.fit.landmarks) inputs.add(*o.fit.landmarks, "landmark file");
  if (o.template_mesh) inputs.add(*o.template_mesh, "template");
  if (o.template_landmarks) inputs.add(*o.template_landmarks, "template landmark file");
  inputs.check_output(o.bank, "the bank");
  add_read_files(inputs, o.bank, "bank");
  if (o.fit.landmarks_out) inputs.check_output(*o.fit.landmarks_out, "`landmarks_out`");

  // The bank's template wins when the bank exists; a new bank takes the given (or default) template.
  // The bank is only read until the fit has passed its check: a refused scan leaves it as it was,
  // byte for byte.
  store::TemplateRecord tmpl;
  std::optional<store::Bank> bank;
  std::optional<store::WriteLock> lock(store::WriteLock::acquire(o.bank));  // a second writer fails now
  // An interrupt (SIGINT, SIGTERM) removes the files this run made: the lock file (unlinked while still
  // held, as a writer releasing it does), and a bank this run created until its first subject is
  // committed. Declared after `bank`, so they are unregistered before the bank releases the lock.
  const stream::PartialFile lock_file(store::WriteLock::lock_file(o.bank));
  std::optional<stream::PartialFile> new_bank_file;
  const bool existed = !store::Bank::is_new(o.bank);  // a 0-byte file (mktemp) becomes a new bank
  auto check_id = [&](const store::Bank& b) {
    if (b.contains(o.id) && !o.replace)
      throw StoreError("subject '" + o.id + "' already exists in " + o.bank.string() + " (use `replace`)");
  };
  if (existed) {
    const store::Bank reading = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
    tmpl = reading.read_template();
    check_id(reading);
  } else {
    const TemplateFiles files = find_template(o.template_mesh, o.template_landmarks);
    // The template found (not only one given) is read too: a new bank must not be written over it.
    stream::InputFiles({{files.mesh, "template"}, {files.landmarks, "template landmark file"}})
        .check_output(o.bank, "the bank");
    tmpl = load_template(files);
  }
  std::optional<SubdivisionHierarchy> hierarchy(std::in_place, tmpl.mesh, o.fit.base_levels, o.domain_levels);

  // The content hash reads the file while the fit's first passes parse it (the page cache serves both).
  std::atomic<bool> stop_hashing{false};
  std::future<std::string> hashing =
      std::async(std::launch::async, [&] { return stream::hash_file(o.scan, &stop_hashing); });
  const struct StopHashing {  // a failed fit does not wait for the rest of the file
    std::atomic<bool>& stop;
    ~StopHashing() { stop = true; }
  } stop_on_exit{stop_hashing};
  FitJobResult fit = run_fit(tmpl, *hierarchy, o.fit, &progress);
  const std::string hash = hashing.get();
  if (existed) {
    bank.emplace(store::Bank::open(o.bank, std::move(*lock)));
    check_id(*bank);
  }

  // Capture: the domain of the base model exactly as it is stored (floats), so reconstitution rebuilds
  // the same domain bit for bit.
  trim_heap();  // the proxy and its BVH
  progress.set_label("building domain");
  std::optional<PointMapper> scan_mapper(std::in_place, hierarchy->domain(fit.fit.base), o.mapping);
  // Only the base faces are needed from here on: the template's subdivision steps do not stay for
  // the mapping.
  std::vector<Tri> base_faces = hierarchy->base_faces();
  hierarchy.reset();
  trim_heap();
  // Two-stage (paper 000 section 4): the scan maps onto the subdivided simplified model, which maps
  // onto the base model's domain; the base model's mapper is then only needed to capture the
  // simplified model.
  std::optional<store::TwoStageRecord> two;
  if (o.stages == 2) {
    progress.set_label("simplified model (two-stage)");
    two = capture_simplified(fit.proxy, *scan_mapper, o.two_stage, o.correction);
    fit.proxy = {};
    const SimplifiedDomain domain(two->simplified.faces, std::uint32_t(two->simplified.vertices.size()),
                                  o.two_stage.levels);
    scan_mapper.emplace(domain.domain(two->simplified.vertices), o.mapping);  // destroys the base's first
  }

  // A bank created by this run is removed again if the run fails: a failed first add leaves nothing.
  bool created = false;
  if (!bank) {
    new_bank_file.emplace(o.bank);
    const stream::PartialFile creating(store::Bank::creating_path(o.bank));
    bank.emplace(store::Bank::create(o.bank, tmpl, std::move(*lock)));
    created = true;
  }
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
  } cleanup{bank, o.bank, created};
  auto reader = stream::MeshReader::open(o.scan);
  if (reader->info().vertex_count != fit.scan_vertices)
    throw FormatError(o.scan.string(), "the file changed while it was being read");
  const stream::AttributeLayout& layout = reader->info().attributes;
  const bool vertex_attributes = layout.colour != stream::ColourType::None || layout.normals ||
                                 layout.texcoords == stream::TexCoordKind::PerVertex;
  store::SubjectHeader header;
  header.attributes = layout;
  store::SubjectInfo& info = header.info;
  info.texture_file = layout.texture;
  record_texture(o.scan, info, progress);
  info.id = o.id;
  info.source_file = o.scan.filename().string();
  info.source_hash = hash;
  info.vertex_count = fit.scan_vertices;
  info.triangle_count = fit.scan_triangles;
  info.base_loop_levels = std::uint32_t(o.fit.base_levels);
  info.domain_levels = std::uint32_t(o.domain_levels);
  info.fit_rms = fit.distances.rms / fit.scan_diagonal;
  info.fit_max = fit.distances.max / fit.scan_diagonal;
  info.tool_version = SKINBANK_VERSION;
  info.created_utc = utc_now();
  const SimilarityTransform& t = fit.fit.to_scan;
  info.to_scan.scale = t.scale;
  info.to_scan.rotation = t.rotation;
  info.to_scan.translation = {t.translation.x, t.translation.y, t.translation.z};
  nlohmann::json params = fit.parameters;
  add_options().store(o, params);
  if (o.unit != LengthUnit::Unknown) params["scan_diagonal"] = fit.scan_diagonal;  // errors as lengths
  params["newton_steps"] = o.mapping.tuple.max_newton_steps;
  if (o.stages != 2)
    for (const char* two_stage_only : {"simplified_triangles", "simplified_levels"})
      params.erase(two_stage_only);
  params["lengths_relative_to"] = "domain bounding-box diagonal";
  info.parameters_json = params.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  record_fit_check(fit, info);
  header.landmarks = fit.landmarks;
  header.base_vertices = fit.fit.base;
  header.base_faces = std::move(base_faces);
  store::SubjectWriter writer = bank->begin_subject(header, o.replace);
  progress.set_label("mapping vertices", fit.scan_vertices);
  std::size_t mapped = 0, covered = 0, read = 0, written = 0;
  CorrectionCapture correction(fit.scan_vertices);
  tbb::enumerable_thread_specific<std::vector<std::uint32_t>> scratch;
  const std::size_t tokens = 2 * std::max<std::size_t>(1, std::thread::hardware_concurrency());
  // The chunks live in a ring of `tokens` slots owned here, not in the pipeline: a pipeline ended by
  // an exception (a full disk in append_skin) does not destroy the items it still holds. At most
  // `tokens` chunks are in flight and they leave the last, in-order stage in order, so a slot is
  // free again when the first stage comes round to it.
  std::vector<AddChunk> slots(tokens);
  std::size_t next_slot = 0;
  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void,
                       AddChunk*>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) -> AddChunk* {
        AddChunk* c = &slots[next_slot++ % tokens];
        *c = AddChunk{};
        c->points.resize(o.chunk);
        const std::size_t n = vertex_attributes
                                  ? reader->read_vertices_and_attributes(c->points, c->attributes)
                                  : reader->read_vertices(c->points);
        if (n == 0) {
          if (read != fit.scan_vertices)
            throw FormatError(o.scan.string(), "fewer vertices than the header declares");
          fc.stop();
          return nullptr;
        }
        read += n;
        c->points.resize(n);
        return c;
      }) & tbb::make_filter<AddChunk*, AddChunk*>(tbb::filter_mode::parallel, [&](AddChunk* c) {
        auto& local = scratch.local();
        c->tuples.resize(c->points.size());
        for (std::size_t i = 0; i < c->points.size(); ++i) {
          SkinTupleD tuple;
          if (scan_mapper->map(c->points[i], tuple, local)) {
            c->tuples[i] = {tuple.triangle, float(tuple.u), float(tuple.v), float(tuple.d)};
            ++c->mapped;
            ++c->covered;
          } else {
            c->unmapped.push_back(c->points[i]);
            // Two-stage: what lies outside the template is decided on the simplified model
            // (its outside points follow the base model's change); at the scan level every
            // unmapped vertex is a hole of the simplified model's domain, placed from its
            // own mapped neighbours so that it stays attached to them.
            const bool inside = two || scan_mapper->covered(c->points[i]);
            c->unmapped_covered.push_back(inside ? 1 : 0);
            if (inside) ++c->covered;
          }
        }
        return c;
      }) & tbb::make_filter<AddChunk*, void>(tbb::filter_mode::serial_in_order, [&](AddChunk* c) {
        writer.append_skin(c->tuples, c->unmapped);
        if (vertex_attributes) writer.append_attributes(c->attributes);
        for (std::size_t i = 0, k = 0; i < c->tuples.size(); ++i)
          if (!c->tuples[i].mapped()) {
            correction.add_unmapped(std::uint32_t(written + i), c->unmapped_covered[k] != 0);
            ++k;
          }
        written += c->tuples.size();
        mapped += c->mapped;
        covered += c->covered;
        progress.advance(c->points.size());
        *c = AddChunk{};  // its buffers freed now
      }));
  std::vector<AddChunk>().swap(slots);

  // Faces: parsing overlaps storing; each batch of several chunks is compressed in parallel. The
  // mapper is not needed while they stream: only its domain is kept (the BVH and the per-triangle
  // tables are built again for detail correction).
  NormalMesh domain = std::move(*scan_mapper).take_domain();
  scan_mapper.reset();
  trim_heap();  // the mapping pipeline's chunks and the mapper
  progress.set_label("storing faces");
  std::uint64_t triangles = 0;
  // Two bank chunks (16,384 faces each) per core and batch, two batches in flight.
  const std::size_t face_batch = std::max<std::size_t>(2, std::thread::hardware_concurrency()) << 15;
  const bool corner_texcoords = layout.texcoords == stream::TexCoordKind::PerCorner;
  read_ahead<FaceBatch>(
      [&](FaceBatch& batch) {
        batch.faces.reserve(face_batch);
        if (!corner_texcoords) return reader->read_triangles(batch.faces, face_batch) > 0;
        return reader->read_triangles_and_texcoords(batch.faces, batch.texcoords, face_batch) > 0;
      },
      [&](const FaceBatch& batch) {
        writer.append_faces(batch.faces, batch.texcoords);
        correction.add_faces(batch.faces);
        triangles += batch.faces.size();
      });
  // Detail correction data: the unmapped vertices' mapped neighbours, as RBF centers.
  trim_heap();  // the face batches
  scan_mapper.emplace(std::move(domain), o.mapping);
  ReaderVertices scan_vertices(*reader);
  const store::CorrectionRecord record = correction.finish(
      scan_vertices, o.scan.string(), *scan_mapper, o.correction, &progress, store::CorrectionRows::Deferred);
  scan_mapper.reset();  // not needed for writing and committing
  trim_heap();
  writer.write_correction(record);
  std::size_t simplified_mapped = 0;
  if (two) {
    for (const SkinTuple& s : two->tuples) simplified_mapped += s.mapped();
    writer.write_two_stage(*two);
  }
  info.triangle_count = triangles;
  info.mapped_count = mapped;
  info.covered_count = covered;
  writer.commit(info);
  created = false;  // committed: keep the bank
  new_bank_file.reset();

  AddResult result;
  result.info = info;
  result.automatic_landmarks = fit.automatic;
  result.scan_diagonal = fit.scan_diagonal;
  result.fit_summary = describe_fit(fit);
  result.fit_check = fit_check_json(fit);
  result.refined = fit.fit.projected;
  result.base_vertices = fit.fit.base.size();
  result.holes = correction.holes();
  result.outside = correction.outside();
  if (two) {
    result.simplified_vertices = two->simplified.vertices.size();
    result.simplified_triangles = two->simplified.faces.size();
    result.simplified_mapped = simplified_mapped;
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace skinbank::pipeline
