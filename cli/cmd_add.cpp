// skinbank add: fit a scan, capture its 3D skin, store both in the bank (method.md steps 1-5).
// Vertices move through a TBB parallel_pipeline in chunks: serial read, parallel map, serial write.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_pipeline.h>

#include <chrono>
#include <ctime>
#include <future>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "cli/commands.h"
#include "cli/common.h"
#include "cli/correction_capture.h"
#include "cli/fit_job.h"
#include "cli/read_ahead.h"
#include "cli/two_stage.h"
#include "compute/point_to_surface.h"
#include "store/bank.h"
#include "stream/file_hash.h"
#include "stream/mesh_reader.h"

namespace skinbank::cli {
namespace {

struct AddOptions {
  std::filesystem::path bank, scan;
  std::string id;
  bool replace = false;
  int threads = 0;
  int domain_levels = 2;
  std::size_t chunk = 1 << 13;
  std::filesystem::path template_mesh, template_landmarks;
  FitJobOptions fit;
  MappingOptions mapping;
  CorrectionCaptureOptions correction;
  int stages = 1;
  TwoStageOptions two_stage;
  bool json = false;
};

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::ostringstream s;
  s << std::put_time(&tm, "%Y-%m-%dT%H:%M:%SZ");
  return s.str();
}

struct AddChunk {
  std::vector<Vec3f> points;
  std::vector<SkinTuple> tuples;
  std::vector<Vec3f> unmapped;
  std::vector<std::uint8_t> unmapped_covered;
  std::size_t mapped = 0, covered = 0;
};

void run_add(AddOptions o) {
  map_large_blocks();
  ThreadLimit limit(o.threads);
  const auto start = std::chrono::steady_clock::now();
  Progress progress("opening bank", 0);
  o.fit.scan = o.scan;
  o.fit.keep_proxy = o.stages == 2;
  if (o.id.empty()) o.id = o.scan.stem().string();

  // The bank's template wins when the bank exists; a new bank takes the given (or default) template.
  // The bank is only read until the fit has passed its check: a refused scan leaves it as it was,
  // byte for byte.
  store::TemplateRecord tmpl;
  std::optional<store::Bank> bank;
  std::optional<store::WriteLock> lock(store::WriteLock::acquire(o.bank));  // a second writer fails now
  const bool existed = std::filesystem::exists(o.bank);
  auto check_id = [&](const store::Bank& b) {
    if (b.contains(o.id) && !o.replace)
      throw StoreError("subject '" + o.id + "' already exists in " + o.bank.string() + " (use --replace)");
  };
  if (existed) {
    const store::Bank reading = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
    tmpl = reading.read_template();
    check_id(reading);
  } else {
    tmpl = load_template(o.template_mesh, o.template_landmarks);
  }
  std::optional<SubdivisionHierarchy> hierarchy(std::in_place, tmpl.mesh, o.fit.base_levels, o.domain_levels);

  // The content hash reads the file while the fit's first passes parse it (the page cache serves both).
  std::future<std::string> hashing = std::async(std::launch::async, [&] { return stream::hash_file(o.scan); });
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
  // Only the base faces are needed from here on: the template's subdivision steps (2.8 MiB for the
  // default template) do not stay for the mapping.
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
  store::SubjectHeader header;
  store::SubjectInfo& info = header.info;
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
  params["domain_levels"] = o.domain_levels;
  params["candidate_tolerance"] = o.mapping.candidate_tolerance;
  params["alpha"] = o.mapping.alpha;
  params["beta"] = o.mapping.beta;
  params["max_offset"] = o.mapping.max_offset;
  params["max_error"] = o.mapping.max_error;
  params["newton_steps"] = o.mapping.tuple.max_newton_steps;
  params["correction_neighbours"] = o.correction.neighbours;
  params["correction_radius"] = o.correction.radius;
  params["stages"] = o.stages;
  if (o.stages == 2) {
    params["simplified_triangles"] = o.two_stage.triangles;
    params["simplified_levels"] = o.two_stage.levels;
  }
  params["lengths_relative_to"] = "domain bounding-box diagonal";
  info.parameters_json = params.dump();
  record_fit_check(fit, info);
  header.landmarks = fit.landmarks;
  header.base_vertices = fit.fit.base;
  header.base_faces = std::move(base_faces);
  store::SubjectWriter writer = bank->begin_subject(header, o.replace);

  auto reader = stream::MeshReader::open(o.scan);
  if (reader->info().vertex_count != fit.scan_vertices)
    throw FormatError(o.scan.string(), "the file changed while it was being read");
  Progress mapping_progress("mapping vertices", fit.scan_vertices);
  std::size_t mapped = 0, covered = 0, read = 0, written = 0;
  CorrectionCapture correction(fit.scan_vertices);
  tbb::enumerable_thread_specific<std::vector<std::uint32_t>> scratch;
  const std::size_t tokens = 2 * std::max<std::size_t>(1, std::thread::hardware_concurrency());
  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void, std::shared_ptr<AddChunk>>(
          tbb::filter_mode::serial_in_order,
          [&](tbb::flow_control& fc) -> std::shared_ptr<AddChunk> {
            auto c = std::make_shared<AddChunk>();
            c->points.resize(o.chunk);
            const std::size_t n = reader->read_vertices(c->points);
            if (n == 0) {
              if (read != fit.scan_vertices) throw FormatError(o.scan.string(), "fewer vertices than the header declares");
              fc.stop();
              return nullptr;
            }
            read += n;
            c->points.resize(n);
            return c;
          }) &
          tbb::make_filter<std::shared_ptr<AddChunk>, std::shared_ptr<AddChunk>>(
              tbb::filter_mode::parallel,
              [&](std::shared_ptr<AddChunk> c) {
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
              }) &
          tbb::make_filter<std::shared_ptr<AddChunk>, void>(tbb::filter_mode::serial_in_order,
                                                         [&](std::shared_ptr<AddChunk> c) {
                                                           writer.append_skin(c->tuples, c->unmapped);
                                                           for (std::size_t i = 0, k = 0; i < c->tuples.size(); ++i)
                                                             if (!c->tuples[i].mapped()) {
                                                               correction.add_unmapped(std::uint32_t(written + i),
                                                                                       c->unmapped_covered[k] != 0);
                                                               ++k;
                                                             }
                                                           written += c->tuples.size();
                                                           mapped += c->mapped;
                                                           covered += c->covered;
                                                           mapping_progress.advance(c->points.size());
                                                         }));

  // Faces: parsing overlaps storing; each batch of several chunks is compressed in parallel. The
  // mapper is not needed while they stream: only its domain is kept (the BVH and the per-triangle
  // tables, 5 MiB for the default template, are built again for detail correction).
  NormalMesh domain = std::move(*scan_mapper).take_domain();
  scan_mapper.reset();
  trim_heap();  // the mapping pipeline's chunks and the mapper
  progress.set_label("storing faces");
  std::uint64_t triangles = 0;
  // Two bank chunks (16,384 faces each) per core and batch, two batches in flight.
  const std::size_t face_batch = std::max<std::size_t>(2, std::thread::hardware_concurrency()) << 15;
  read_ahead<std::vector<Tri>>(
      [&](std::vector<Tri>& faces) {
        faces.reserve(face_batch);
        return reader->read_triangles(faces, face_batch) > 0;
      },
      [&](const std::vector<Tri>& faces) {
        writer.append_faces(faces);
        correction.add_faces(faces);
        triangles += faces.size();
      });
  // Detail correction data (issue 4): the unmapped vertices' mapped neighbours, as RBF centers.
  trim_heap();  // the face batches
  scan_mapper.emplace(std::move(domain), o.mapping);
  ReaderVertices scan_vertices(*reader);
  const store::CorrectionRecord record = correction.finish(scan_vertices, o.scan.string(), *scan_mapper, o.correction,
                                                          &progress, store::CorrectionRows::Deferred);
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

  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double n = double(info.vertex_count);
  if (o.json) {
    nlohmann::json j = {{"id", info.id},
                        {"vertices", info.vertex_count},
                        {"triangles", info.triangle_count},
                        {"mapped", mapped},
                        {"covered", covered},
                        {"mapped_fraction", mapped / n},
                        {"mapped_fraction_of_covered", covered ? double(mapped) / double(covered) : 0.0},
                        {"fit_rms", info.fit_rms},
                        {"stages", o.stages},
                        {"simplified_vertices", two ? two->simplified.vertices.size() : 0},
                        {"simplified_triangles", two ? two->simplified.faces.size() : 0},
                        {"simplified_mapped", simplified_mapped},
                        {"holes", correction.holes()},
                        {"outside", correction.outside()},
                        {"fit_max", info.fit_max},
                        {"landmarks", fit.automatic ? "automatic" : "given"},
                        {"seconds", seconds}};
    j.update(fit_check_json(fit));
    say(j.dump(2));
  } else {
    say("added '" + info.id + "' to " + o.bank.string() + ": " + std::to_string(info.vertex_count) + " vertices, " +
        std::to_string(info.triangle_count) + " triangles");
    say("  " + describe_fit(fit));
    say("  fit RMS " + format_number(info.fit_rms) + " / max " + format_number(info.fit_max) +
        " of the scan diagonal; base vertices refined " + std::to_string(fit.fit.projected) + " of " +
        std::to_string(fit.fit.base.size()));
    say("  mapped " + std::to_string(mapped) + " (" + format_number(100.0 * mapped / n) + "% of all, " +
        format_number(covered ? 100.0 * double(mapped) / double(covered) : 0.0) + "% of the " + std::to_string(covered) +
        " inside the " + (two ? "simplified model's" : "base's") + " coverage) in " + format_number(seconds, 3) + " s");
    if (two)
      say("  two-stage: simplified model of " + std::to_string(two->simplified.faces.size()) + " triangles, " +
          std::to_string(simplified_mapped) + " of its " + std::to_string(two->simplified.vertices.size()) +
          " vertices mapped onto the base (the rest by detail correction)");
  }
}

}  // namespace

void register_add(CLI::App& app) {
  auto o = std::make_shared<AddOptions>();
  CLI::App* cmd = app.add_subcommand("add", "Fit a scan, capture its 3D skin and store it in a bank");
  cmd->add_option("bank", o->bank, "Bank file (created if missing)")->required();
  cmd->add_option("scan", o->scan, "Scan mesh (.ply, .obj, .stl)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--id", o->id, "Subject id (default: the scan's file stem)");
  cmd->add_flag("--replace", o->replace, "Replace a subject with the same id");
  o->template_mesh = default_data_dir() / "canonical_face_model.obj";
  o->template_landmarks = default_data_dir() / "canonical_face_landmarks.csv";
  cmd->add_option("--template", o->template_mesh, "Template mesh for a new bank")->check(CLI::ExistingFile);
  cmd->add_option("--template-landmarks", o->template_landmarks, "Template feature points (name,vertex)")
      ->check(CLI::ExistingFile);
  add_fit_options(*cmd, o->fit);
  cmd->add_option("--domain-levels", o->domain_levels, "Loop steps from base model to domain (2)")->check(CLI::Range(0, 4));
  cmd->add_option("--tolerance", o->mapping.candidate_tolerance,
                  "Candidate box growth e, relative to the domain diagonal (0.02)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--max-offset", o->mapping.max_offset, "Largest |d|, relative to the domain diagonal (0.02)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--alpha", o->mapping.alpha, "Lower bound of u, v, u+v (-0.01)");
  cmd->add_option("--beta", o->mapping.beta, "Upper bound of u, v, u+v (1.01)");
  cmd->add_option("--max-error", o->mapping.max_error, "Largest reconstruction error, relative to the diagonal (1e-6)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--neighbours", o->correction.neighbours,
                  "Mapped neighbours per unmapped vertex, the centers of detail correction (12)")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--neighbour-radius", o->correction.radius,
                  "Farthest neighbour, relative to the domain diagonal (0.05)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--stages", o->stages,
                  "1: the scan maps onto the base model's domain; 2: onto a simplified model of the scan, which "
                  "maps onto the base (paper 000's two-stage parameterization) (1)")
      ->check(CLI::IsMember({1, 2}));
  cmd->add_option("--simplified-triangles", o->two_stage.triangles, "Size of the two-stage simplified model (2000)")
      ->check(CLI::Range(100, 1000000));
  cmd->add_option("--simplified-levels", o->two_stage.levels,
                  "Loop steps from the simplified model to the domain the scan maps onto (1)")
      ->check(CLI::Range(0, 3));
  cmd->add_option("--chunk", o->chunk, "Vertices per pipeline chunk (8192)")->check(CLI::Range(1, 1 << 24));
  cmd->add_flag("--json", o->json, "Print the summary as JSON");
  add_threads_option(*cmd, o->threads);
  cmd->callback([o] {
    const int rc = run_command("add", [&] { run_add(*o); });
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace skinbank::cli
