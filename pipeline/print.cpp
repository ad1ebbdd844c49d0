// Print preparation of a mesh file or of a face reconstituted from a bank.
#include "pipeline/print.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "compute/core/errors.h"
#include "compute/print/print_units.h"
#include "pipeline/bank_contents.h"
#include "pipeline/reconstitute.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {
namespace {

namespace fs = std::filesystem;

// Removes a file when it goes out of scope (the bank route's temporary PLY).
struct RemoveOnExit {
  fs::path path;
  RemoveOnExit() = default;
  RemoveOnExit(const RemoveOnExit&) = delete;
  RemoveOnExit& operator=(const RemoveOnExit&) = delete;
  ~RemoveOnExit() {
    std::error_code ec;
    if (!path.empty()) fs::remove(path, ec);
  }
};

//! The surface to print: its vertices in memory, its triangles streamed from `reader`.
struct StreamedInput {
  std::unique_ptr<stream::MeshReader> reader;
  std::vector<Vec3f> vertices;
  std::size_t chunk = 1 << 17;

  print::SurfaceSource source() {
    return {vertices, [this](const print::FaceChunkVisitor& visit) {
              reader->rewind_triangles();
              std::vector<Tri> part;
              part.reserve(chunk);
              while (true) {
                part.clear();
                if (reader->read_triangles(part, chunk) == 0) break;
                visit(part);
              }
            }};
  }
};

StreamedInput open_streamed(const fs::path& path, std::size_t chunk, Progress& progress) {
  StreamedInput in;
  in.reader = stream::MeshReader::open(path);
  if (const std::string ignored = stream::ignored_attributes_message(in.reader->info()); !ignored.empty())
    progress.warn(ignored);
  in.chunk = chunk;
  const std::uint64_t n = in.reader->info().vertex_count;
  in.vertices.resize(n);
  std::size_t done = 0;
  while (done < n) {
    const std::size_t got = in.reader->read_vertices(std::span<Vec3f>(in.vertices).subspan(done));
    if (got == 0) throw FormatError(path.string(), "fewer vertices than the header declares");
    done += got;
  }
  return in;
}

//! The path of the surface to print, in its own units: the mesh file itself, or a face reconstituted
//! from a bank into a temporary PLY beside the output (removed by `temporary` at the end).
fs::path input_path(const PrintJobOptions& a, RemoveOnExit& temporary, Progress& progress) {
  const bool bank = a.input.extension() == ".h5" || a.input.extension() == ".hdf5";
  if (!bank) {
    if (!a.skin.empty()) throw InvalidInput("`skin` is for a bank input (bank.h5)");
    return a.input;
  }
  if (a.skin.empty()) throw InvalidInput(a.input.string() + ": a bank input needs `skin` <subject>");
  ReconstituteOptions r;
  r.bank = a.input;
  r.skin = a.skin;
  r.shape = a.shape;
  r.exaggeration = a.exaggeration;
  r.texture = stream::TextureOutput::None;  // a print keeps no texture
  r.output = a.output.parent_path() / (a.output.filename().string() + ".source.ply");
  temporary.path = r.output;
  reconstitute_to_file(r, progress);
  return r.output;
}

}  // namespace

struct PrintJob::Input {
  RemoveOnExit temporary;
  StreamedInput streamed;
};

PrintJob::PrintJob(const PrintJobOptions& a, Progress& progress)
    : o_(a), input_(std::make_unique<Input>()), start_(std::chrono::steady_clock::now()) {
  if (a.height_mm.has_value() == (a.scale > 0))
    throw InvalidInput("give exactly one of `height` and `scale`");
  // Fail on a bad output name before the expensive work.
  stream::format_from_extension(a.output);
  stream::InputFiles inputs;
  add_read_files(inputs, a.input, "input");
  inputs.check_output(a.output, "-o");
  if (!(o_.print.voxel_mm >= 0)) throw InvalidInput("`voxel` must be positive");
  input_->streamed =
      open_streamed(input_path(a, input_->temporary, progress), o_.print.chunk_triangles, progress);
  const print::SurfaceSource mesh_mm = input_->streamed.source();
  const Box3f box = print::referenced_bounds(mesh_mm);
  factor_ =
      a.scale > 0 ? a.scale : print::scale_for_height(box, print::surface_height_mm(*a.height_mm, o_.print));
  print::scale_to_print(input_->streamed.vertices, box, factor_);
  estimate_ = print::estimate_memory(mesh_mm, o_.print);
}

PrintJob::~PrintJob() = default;

std::uint64_t PrintJob::vertices() const { return input_->streamed.vertices.size(); }
std::uint64_t PrintJob::face_records() const { return input_->streamed.reader->info().face_records; }

PrintOutcome PrintJob::run(Progress& progress) {
  const print::SurfaceSource mesh_mm = input_->streamed.source();
  // One stage per stage of the library, which reports cumulative counts.
  std::string stage;
  std::uint64_t shown = 0;
  PrintOutcome out;
  out.result = print::make_printable(mesh_mm, o_.print,
                                     [&](std::string_view name, std::uint64_t done, std::uint64_t total) {
                                       if (name != stage) {
                                         stage = name;
                                         shown = 0;
                                         progress.set_label(stage, total);
                                       }
                                       if (done > shown) progress.advance(done - shown);
                                       shown = done;
                                     });
  stream::write_mesh(o_.output, out.result.mesh);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (o_.check) {
    progress.set_label("checking");
    out.check = print::check_printable(out.result.mesh);
    if (out.check->shells > 1) {
      out.shells = print::label_shells(out.result.mesh).shells;
      for (const print::Shell& s : out.shells) (s.volume > 0 ? out.parts : out.cavities) += 1;
      std::sort(out.shells.begin(), out.shells.end(), [](const print::Shell& x, const print::Shell& y) {
        return std::fabs(x.volume) > std::fabs(y.volume);
      });
    } else {
      out.parts = out.check->shells;
    }
  }
  return out;
}

}  // namespace skinbank::pipeline
