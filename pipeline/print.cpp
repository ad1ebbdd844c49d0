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

#include "compute/print/print_colours.h"
#include "compute/print/print_units.h"
#include "core/errors.h"
#include "pipeline/bank_contents.h"
#include "pipeline/operation_options.h"
#include "pipeline/reconstitute.h"
#include "store/bank.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"
#include "stream/output_guard.h"
#include "stream/threemf_file.h"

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
  std::vector<print::Colour8> colours;  //!< one per vertex when read (a 3MF output of a coloured input)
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

bool is_3mf(const fs::path& path) { return path.extension() == ".3mf"; }

//! 8-bit RGB of the rows' colours (the first three channels; floats in [0, 1] rounded).
void append_colours(const VertexAttributes& rows, const AttributeLayout& layout, std::size_t count,
                    std::vector<print::Colour8>& out) {
  const int c = layout.colour_channels;
  for (std::size_t i = 0; i < count; ++i) {
    print::Colour8 rgb{};
    for (int k = 0; k < 3; ++k)
      rgb[k] =
          layout.colour == ColourType::UInt8
              ? rows.colour_u8[i * c + k]
              : std::uint8_t(std::lround(255.0 * std::clamp(double(rows.colour_f32[i * c + k]), 0.0, 1.0)));
    out.push_back(rgb);
  }
}

//! The input's vertices, and its colours when `want_colours` and it has them.
StreamedInput open_streamed(const fs::path& path, std::size_t chunk, bool want_colours, Progress& progress) {
  StreamedInput in;
  in.reader = stream::MeshReader::open(path);
  const stream::MeshInfo& info = in.reader->info();
  const bool colours = want_colours && info.attributes.colour != ColourType::None;
  if (!colours) {
    if (const std::string ignored = stream::ignored_attributes_message(info); !ignored.empty())
      progress.warn(ignored);
  } else if (info.attributes.normals || info.attributes.texcoords != TexCoordKind::None) {
    const bool both = info.attributes.normals && info.attributes.texcoords != TexCoordKind::None;
    progress.warn(path.string() + ": not kept: " +
                  (both                      ? "normals, texture coordinates"
                   : info.attributes.normals ? "normals"
                                             : "texture coordinates") +
                  " (the colours are)");
  }
  in.chunk = chunk;
  const std::uint64_t n = info.vertex_count;
  in.vertices.resize(n);
  if (colours) in.colours.reserve(n);
  VertexAttributes rows;
  std::size_t done = 0;
  while (done < n) {
    const std::span<Vec3f> part = std::span<Vec3f>(in.vertices).subspan(done);
    const std::size_t got = colours ? in.reader->read_vertices_and_attributes(
                                          part.first(std::min<std::size_t>(part.size(), 1 << 16)), rows)
                                    : in.reader->read_vertices(part);
    if (got == 0) throw FormatError(path.string(), "fewer vertices than the header declares");
    if (colours) append_colours(rows, info.attributes, got, in.colours);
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

namespace {

//! A length option: parsed from "60mm", "6cm" or a bare number of millimetres into `field`.
Option<PrintJobOptions> length(const std::string& name, const std::string& help,
                               std::function<double&(PrintJobOptions&)> field, bool positive) {
  OptionSpec s;
  s.name = name;
  s.kind = OptionKind::Text;
  s.help = help + " (a length: 60mm, 6cm; a bare number is mm)";
  const auto parse = [positive, name](const std::string& text) {
    double mm = 0;
    try {
      mm = print::parse_length_mm(text);
    } catch (const InvalidInput& e) {
      throw OptionError(name, e.what());
    }
    if (positive ? !(mm > 0) : !(mm >= 0))
      throw OptionError(name,
                        std::string("must be ") + (positive ? "positive" : "at least 0") + ", not " + text);
    return mm;
  };
  s.check = [parse](const std::string& text) {
    try {
      parse(text);
      return std::string();
    } catch (const OptionError& e) {
      return e.problem();
    }
  };
  Option<PrintJobOptions> o;
  o.spec = s;
  o.set = [parse, field](PrintJobOptions& x, const OptionValue& v) {
    field(x) = parse(std::get<std::string>(v));
  };
  o.get = [field](const PrintJobOptions& x) -> OptionValue {
    return option_text(field(const_cast<PrintJobOptions&>(x))) + "mm";
  };
  return o;
}

OptionSpec described(OptionSpec s, std::string help, std::string default_text = {}) {
  s.help = std::move(help);
  s.default_text = std::move(default_text);
  return s;
}

//! A length with its unit or in mm: the height of the print (its scale is then computed).
Option<PrintJobOptions> height_option() {
  using O = PrintJobOptions;
  OptionSpec height;
  height.name = "height";
  height.kind = OptionKind::Text;
  height.help = "Height of the printed part along +y, shell included, e.g. 60mm or 6cm (a bare number is mm)";
  height.check = [](const std::string& text) {
    try {
      if (!(print::parse_length_mm(text) > 0)) return std::string("must be positive, not ") + text;
      return std::string();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
  };
  Option<O> h = bind<O>(
      height, [](O & o) -> auto& { return o.height_mm; });
  h.set = [](O& o, const OptionValue& v) { o.height_mm = print::parse_length_mm(std::get<std::string>(v)); };
  h.get = [](const O& o) -> OptionValue {
    if (!o.height_mm) return std::monostate{};
    return option_text(*o.height_mm) + "mm";
  };
  return h;
}

Option<PrintJobOptions> scale_option() {
  OptionSpec scale;
  scale.name = "scale";
  scale.kind = OptionKind::Real;
  scale.help = "Millimetres per mesh unit (instead of height)";
  scale.low = 0;
  scale.low_open = true;
  scale.default_text = "none: the height is given";
  return bind<PrintJobOptions>(
      scale, [](PrintJobOptions & o) -> auto& { return o.scale; });
}

Option<PrintJobOptions> solid_option() {
  using O = PrintJobOptions;
  Option<O> solid;
  solid.spec.name = "solid";
  solid.spec.kind = OptionKind::Flag;
  solid.spec.help = "Solid relief: the surface seen from +z extruded back to a flat plate";
  solid.set = [](O& o, const OptionValue& v) {
    o.print.mode = std::get<bool>(v) ? print::PrintMode::Solid : print::PrintMode::Shell;
  };
  solid.get = [](const O& o) -> OptionValue { return o.print.mode == print::PrintMode::Solid; };
  return solid;
}

Option<PrintJobOptions> max_memory_option() {
  using O = PrintJobOptions;
  Option<O> max_memory;
  max_memory.spec.name = "max_memory";
  max_memory.spec.kind = OptionKind::Text;
  max_memory.spec.help = "Refuse when the estimate exceeds this (8GiB, 512MiB, ...)";
  max_memory.spec.check = [](const std::string& text) {
    try {
      print::parse_byte_size(text);
      return std::string();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
  };
  max_memory.set = [](O& o, const OptionValue& v) {
    o.print.max_memory_bytes = print::parse_byte_size(std::get<std::string>(v));
  };
  max_memory.get = [](const O& o) -> OptionValue { return std::to_string(o.print.max_memory_bytes); };
  max_memory.spec.default_text = "8GiB";
  return max_memory;
}

//! "off", or a length: the decimation's tolerance (unset: the default, from the voxel size).
Option<PrintJobOptions> decimate_option() {
  using O = PrintJobOptions;
  Option<O> d;
  d.spec.name = "decimate";
  d.spec.kind = OptionKind::Text;
  d.spec.help =
      "Decimation of the result: the largest distance the surface may move (a length: 0.02mm; a bare "
      "number is mm), or off";
  d.spec.default_text = "a quarter of the voxel";
  const auto parse = [](const std::string& text) {
    if (text == "off") return 0.0;
    double mm = 0;
    try {
      mm = print::parse_length_mm(text);
    } catch (const InvalidInput& e) {
      throw OptionError("decimate", std::string(e.what()) + ", or off");
    }
    if (!(mm > 0)) throw OptionError("decimate", "must be positive (or off), not " + text);
    return mm;
  };
  d.spec.check = [parse](const std::string& text) {
    try {
      parse(text);
      return std::string();
    } catch (const OptionError& e) {
      return e.problem();
    }
  };
  d.set = [parse](O& o, const OptionValue& v) { o.decimate_mm = parse(std::get<std::string>(v)); };
  d.get = [](const O& o) -> OptionValue {
    if (!o.decimate_mm) return std::monostate{};
    return *o.decimate_mm > 0 ? option_text(*o.decimate_mm) + "mm" : std::string("off");
  };
  return d;
}

//! The mesh's making: adaptivity, the memory budget, holes, the check, small shells.
std::vector<Option<PrintJobOptions>> meshing_options() {
  using O = PrintJobOptions;
  Option<O> keep_holes;
  keep_holes.spec.name = "keep_holes";
  keep_holes.spec.kind = OptionKind::Flag;
  keep_holes.spec.help = "With solid: leave enclosed holes as through-holes";
  keep_holes.set = [](O& o, const OptionValue& v) { o.print.fill_holes = !std::get<bool>(v); };
  keep_holes.get = [](const O& o) -> OptionValue { return !o.print.fill_holes; };
  OptionSpec fraction;
  fraction.name = "min_shell";
  fraction.kind = OptionKind::Real;
  fraction.help = "Remove shells smaller than this fraction of the largest shell's volume";
  fraction.low = 0;
  fraction.high = 1;
  OptionSpec adapt = fraction;
  adapt.name = "adaptivity";
  adapt.help = "Mesh adaptivity: fewer triangles on flat parts";
  OptionSpec check;
  check.name = "check";
  check.kind = OptionKind::Flag;
  check.help = "Run the printability check of the result";
  return {bind<O>(
              adapt, [](O & o) -> auto& { return o.print.adaptivity; }),
          decimate_option(),
          max_memory_option(),
          keep_holes,
          bind<O>(
              check, [](O & o) -> auto& { return o.check; }),
          bind<O>(
              fraction, [](O & o) -> auto& { return o.print.min_shell_fraction; })};
}

//! A bank input: the skin, the shape, the exaggeration and its center face.
std::vector<Option<PrintJobOptions>> bank_input_options() {
  using O = PrintJobOptions;
  OptionSpec id;
  id.name = "skin";
  id.kind = OptionKind::Text;
  id.help = "Bank input: subject whose skin is printed";
  id.check = [](const std::string& text) {
    return store::valid_subject_id(text) ? std::string() : "'" + text + "' is not a subject id";
  };
  OptionSpec shape = id;
  shape.name = "shape";
  shape.help = "Bank input: subject whose shape is used";
  shape.default_text = "the skin's";
  const auto& exaggeration = exaggeration_options();
  return {
      bind<O>(
          id, [](O & o) -> auto& { return o.skin; }),
      bind<O>(
          shape, [](O & o) -> auto& { return o.shape; }),
      bind<O>(
          described(exaggeration.find("exaggerate")->spec,
                    "Bank input (skin or all): exaggeration factor against the center face"),
          [](O & o) -> auto& { return o.exaggeration.factor; }),
      bind<O>(
          described(exaggeration.find("center")->spec, "Bank input: center-face subjects, comma-separated",
                    "all"),
          [](O & o) -> auto& { return o.exaggeration.center; }),
  };
}

}  // namespace

const OptionTable<PrintJobOptions>& print_options() {
  using O = PrintJobOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    t.options = {
        height_option(),
        scale_option(),
        length(
            "shell", "Shell wall thickness, centred on the surface",
            [](O& o) -> double& { return o.print.shell_mm; }, true),
        solid_option(),
        length(
            "base_plate", "With solid: plate thickness behind the deepest point",
            [](O& o) -> double& { return o.print.base_plate_mm; }, true),
        length(
            "voxel", "Voxel size", [](O& o) -> double& { return o.print.voxel_mm; }, true),
    };
    for (auto group : {meshing_options, bank_input_options})
      for (Option<O>& o : group()) t.options.push_back(std::move(o));
    for (Option<O>& o : t.options) o.spec.uses = kFrontEnds;
    // The voxel's default is computed from the height.
    for (Option<O>& o : t.options)
      if (o.spec.name == "voxel")
        o.spec.default_text =
            "the surface's mean edge, within height/600 and height/300, finer when the shell or plate needs "
            "it";
    return t;
  }();
  return table;
}

PrintJob::PrintJob(const PrintJobOptions& a, Progress& progress)
    : o_(a), input_(std::make_unique<Input>()), start_(std::chrono::steady_clock::now()) {
  print_options().validate(a);
  if (a.height_mm.has_value() == (a.scale > 0))
    throw InvalidInput("give exactly one of `height` and `scale`");
  // Fail on a bad output name before the expensive work.
  if (!is_3mf(a.output)) stream::format_from_extension(a.output);
  stream::InputFiles inputs;
  add_read_files(inputs, a.input, "input");
  inputs.check_output(a.output, "`output`");
  if (!(o_.print.voxel_mm >= 0)) throw InvalidInput("`voxel` must be positive");
  input_->streamed = open_streamed(input_path(a, input_->temporary, progress), o_.print.chunk_triangles,
                                   is_3mf(a.output), progress);
  const print::SurfaceSource mesh_mm = input_->streamed.source();
  const Box3f box = print::referenced_bounds(mesh_mm);
  factor_ =
      a.scale > 0 ? a.scale : print::scale_for_height(box, print::surface_height_mm(*a.height_mm, o_.print));
  print::scale_to_print(input_->streamed.vertices, box, factor_);
  estimate_ = print::estimate_memory(mesh_mm, o_.print);
}

PrintJob::~PrintJob() = default;

double PrintJob::decimation_tolerance(double voxel_mm) const {
  return o_.decimate_mm ? *o_.decimate_mm : 0.25 * voxel_mm;
}

std::uint64_t PrintJob::vertices() const { return input_->streamed.vertices.size(); }
std::uint64_t PrintJob::face_records() const { return input_->streamed.reader->info().face_records; }

PrintJobResult PrintJob::run(Progress& progress) {
  const print::SurfaceSource mesh_mm = input_->streamed.source();
  // One stage per stage of the library, which reports cumulative counts.
  std::string stage;
  std::uint64_t shown = 0;
  PrintJobResult out;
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
  // The final fit before decimation, whose check then sees the coordinates written; decimation keeps
  // the lowest and highest vertex, so the height stays exact.
  Vec3d fit_origin{0, 0, 0};
  if (o_.height_mm) {
    const Box3f box = print::referenced_bounds(out.result.mesh);
    fit_origin = static_cast<Vec3d>(box.lo);
    out.meshed_height_mm = double(box.hi.y) - double(box.lo.y);
    out.height_factor = print::fit_to_height(out.result.mesh, *o_.height_mm);
  }
  if (const double tolerance = decimation_tolerance(out.result.voxel_mm); tolerance > 0) {
    progress.set_label("decimating");
    out.decimation = print::decimate_print(out.result.mesh, tolerance);
  }
  // Colours of the final vertices, from the surface moved by the same fit as the part.
  std::vector<print::Colour8> colours;
  if (!input_->streamed.colours.empty()) {
    progress.set_label("colouring");
    std::vector<Vec3f> surface = input_->streamed.vertices;
    for (Vec3f& p : surface)
      p = static_cast<Vec3f>(fit_origin + (static_cast<Vec3d>(p) - fit_origin) * out.height_factor);
    colours = print::nearest_colours(surface, input_->streamed.colours, out.result.mesh.vertices);
    out.coloured = true;
  }
  progress.set_label("writing");
  if (is_3mf(o_.output))
    stream::write_3mf(o_.output, out.result.mesh.vertices, out.result.mesh.faces, colours,
                      o_.output.stem().string());
  else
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
