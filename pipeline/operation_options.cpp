// The tables of pipeline/operation_options.h. Help lines say what an option does; the defaults come
// from the options structs, the ranges from the fields below.
#include "pipeline/operation_options.h"

#include <functional>
#include <sstream>
#include <tuple>

#include "store/bank.h"

namespace skinbank::pipeline {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

OptionSpec spec(std::string name, OptionKind kind, std::string help) {
  OptionSpec s;
  s.name = std::move(name);
  s.kind = kind;
  s.help = std::move(help);
  return s;
}

OptionSpec number(std::string name, std::string help, std::string unit, double low, double high,
                  bool low_open = false) {
  OptionSpec s = spec(std::move(name), OptionKind::Real, std::move(help));
  s.unit = std::move(unit);
  s.low = low;
  s.high = high;
  s.low_open = low_open;
  return s;
}

OptionSpec positive(std::string name, std::string help, std::string unit) {
  return number(std::move(name), std::move(help), std::move(unit), 0, kInf, true);
}

OptionSpec integer(std::string name, std::string help, double low, double high) {
  OptionSpec s = spec(std::move(name), OptionKind::Integer, std::move(help));
  s.low = low;
  s.high = high;
  return s;
}

OptionSpec input_path(std::string name, std::string help) {
  OptionSpec s = spec(std::move(name), OptionKind::Path, std::move(help));
  s.reads_file = true;
  return s;
}

template <class S>
S with(S s, unsigned uses, std::vector<std::string> aliases = {}, std::string default_text = {}) {
  s.uses = uses;
  s.aliases = std::move(aliases);
  s.default_text = std::move(default_text);
  return s;
}

std::string axis_problem(const std::string& text) {
  try {
    parse_axis(text, "axis");
    return "";
  } catch (const InvalidInput&) {
    return "'" + text + "' is not an axis (use +x, -y, z or x,y,z)";
  }
}

std::string subject_id_problem(const std::string& id) {
  return store::valid_subject_id(id) ? ""
                                     : "'" + id +
                                           "' is an invalid subject id: use 1 to 128 characters from A-Z a-z "
                                           "0-9 _ . -, other than . and ..";
}

std::string weights_problem(const std::string& text) {
  try {
    parse_weights(text);
    return "";
  } catch (const OptionError& e) {
    return e.problem();
  }
}

//! The problem `parse` finds in a text, without the option name its message starts with ("" when fine).
std::string parse_problem(const std::function<void()>& parse) {
  try {
    parse();
    return "";
  } catch (const InvalidInput& e) {
    const std::string what = e.what();
    const std::size_t end = what.find("`: ");
    return what.rfind('`', 0) == 0 && end != std::string::npos ? what.substr(end + 3) : what;
  }
}

//! A Text option read by `parse` into O (its value is not kept as text: get() says absent).
template <class O>
Option<O> parsed(OptionSpec s, std::function<void(O&, const std::string&)> parse) {
  s.check = [parse](const std::string& text) {
    return parse_problem([&] {
      O scratch{};
      parse(scratch, text);
    });
  };
  Option<O> o;
  o.spec = std::move(s);
  o.set = [parse](O& x, const OptionValue& v) { parse(x, std::get<std::string>(v)); };
  o.get = [](const O&) -> OptionValue { return std::monostate{}; };
  return o;
}

//! A Flag whose value is read and written by `get` and `set` (a field that is not a bool).
template <class O>
Option<O> flag_of(OptionSpec s, std::function<bool(O&)> get, std::function<void(O&, bool)> set) {
  Option<O> o;
  o.spec = std::move(s);
  o.set = [set](O& x, const OptionValue& v) { set(x, std::get<bool>(v)); };
  o.get = [get](const O& x) -> OptionValue { return get(const_cast<O&>(x)); };
  return o;
}

//! An option of the whole operation given per job: its description, offered as a manifest column too.
OptionSpec manifest_column(OptionSpec s) {
  s.uses |= kManifest;
  return s;
}

const char* const kDiagonal = "relative to the domain's bounding-box diagonal";

}  // namespace

const OptionTable<FitJobOptions>& fit_options() {
  using O = FitJobOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    OptionSpec axis =
        spec("up", OptionKind::Text, "Hint for automatic landmarks: the scan's up axis (+x, -y, z or x,y,z)");
    axis.check = axis_problem;
    OptionSpec front = axis;
    front.name = "front";
    front.help = "Hint for automatic landmarks: the direction the face looks to (+x, -y, z or x,y,z)";
    t.options = {
        bind<O>(
            with(
                input_path(
                    "landmarks",
                    "Scan feature points: CSV name,x,y,z or MeshLab .pp of the template's names, or an "
                    "iBUG-68 file (68 rows numbered as dlib numbers them: point,x,y,z, point,vertex or .pp)"),
                kFrontEnds | kManifest, {}, "found automatically"),
            [](O & o) -> auto& { return o.landmarks; }),
        bind<O>(
            spec("landmarks_out", OptionKind::Path,
                 "Write the landmarks used, as MeshLab PickedPoints (.pp) or CSV (any other extension)"),
            [](O & o) -> auto& { return o.landmarks_out; }),
        bind<O>(
            with(axis, kFrontEnds | kManifest, {}, "searched"), [](O & o) -> auto& { return o.up; }),
        bind<O>(
            with(front, kFrontEnds | kManifest, {}, "searched"), [](O & o) -> auto& { return o.front; }),
        bind<O>(
            with(spec("force", OptionKind::Flag,
                      "Keep a fit that fails the fit-quality check (stored marked as forced); without a "
                      "face found, fit by ICP from up and front (+y, +z when not given)"),
                 kFrontEnds | kManifest),
            [](O & o) -> auto& { return o.force; }),
        bind_choice<O, Projection>(
            spec("projection", OptionKind::Choice,
                 "Refinement: along the vertex normals (normal) or cylindrical"),
            [](O & o) -> auto& { return o.projection; },
            {{Projection::Normal, "normal"}, {Projection::Cylindrical, "cylindrical"}}),
        bind<O>(
            positive("max_projection", "Largest refinement move",
                     "relative to the fitted template's bounding-box diagonal"),
            [](O & o) -> auto& { return o.fit.max_projection; }),
        bind<O>(
            with(integer("proxy_triangles",
                         "Size of the scan proxy that refinement casts rays against (a scan of at most "
                         "this many triangles is used as is)",
                         1, kInf),
                 kFrontEnds, {}, "an eighth of the scan's triangles, between 100000 and 250000"),
            [](O & o) -> auto& { return o.proxy_triangles; }),
        bind<O>(
            number("normal_agreement", "Least |cos| between a base normal and the triangle it hits", "", 0,
                   1),
            [](O & o) -> auto& { return o.fit.min_normal_agreement; }),
        bind<O>(
            number("footprint",
                   "Refinement footprint radius: each base vertex moves to a robust local quadratic fit of "
                   "the scan under it, so scan lines and spikes stay out of the base (0: the single ray, "
                   "base vertices exactly on the scan)",
                   "base edge lengths", 0, kInf),
            [](O & o) -> auto& { return o.fit.footprint; }),
    };
    return t;
  }();
  return table;
}

namespace {

//! add's own options before the fit's: the subject, and the template of a new bank.
std::vector<Option<AddOptions>> add_subject_options() {
  using O = AddOptions;
  OptionSpec id = with(spec("id", OptionKind::Text, "Subject id"), kFrontEnds, {}, "the scan's file stem");
  id.check = subject_id_problem;
  OptionSpec unit = with(spec("unit", OptionKind::Choice,
                              "The scan's length unit, recorded with the subject; fit errors are then also "
                              "given in it, and a refused fit's distances in mm"),
                         kFrontEnds | kManifest | kStored, {}, "not recorded");
  unit.stored_as = "units";  // as banks have always stored it
  return {
      bind<O>(
          id, [](O & o) -> auto& { return o.id; }),
      bind<O>(
          spec("replace", OptionKind::Flag, "Replace a subject with the same id"),
          [](O & o) -> auto& { return o.replace; }),
      bind_choice<O, LengthUnit>(
          unit, [](O & o) -> auto& { return o.unit; },
          {{LengthUnit::Millimetre, "mm"}, {LengthUnit::Centimetre, "cm"}, {LengthUnit::Metre, "m"}}),
      bind<O>(
          with(input_path("template", "Template mesh for a new bank (an existing bank keeps its own)"),
               kFrontEnds, {}, "SKINBANK_TEMPLATE, SKINBANK_DATA, the installation's, the source tree's"),
          [](O & o) -> auto& { return o.template_mesh; }),
      bind<O>(
          with(input_path("template_landmarks", "Template feature points (CSV name,vertex)"), kFrontEnds, {},
               "canonical_face_landmarks.csv beside the template"),
          [](O & o) -> auto& { return o.template_landmarks; }),
  };
}

//! The mapping of the scan's vertices onto the domain (paper 001 section 4).
std::vector<Option<AddOptions>> add_mapping_options() {
  using O = AddOptions;
  return {
      bind<O>(
          with(integer("domain_levels", "Loop steps from the base model to the domain the scan maps onto", 0,
                       4),
               kFrontEnds | kManifest | kStored),
          [](O & o) -> auto& { return o.domain_levels; }),
      bind<O>(
          with(positive("candidate_tolerance", "Candidate box growth e", kDiagonal), kFrontEnds | kStored,
               {"tolerance"}),
          [](O & o) -> auto& { return o.mapping.candidate_tolerance; }),
      bind<O>(
          with(positive("max_offset", "Largest offset |d| a mapped vertex may have", kDiagonal),
               kFrontEnds | kStored),
          [](O & o) -> auto& { return o.mapping.max_offset; }),
      bind<O>(
          with(number("alpha", "Lower bound of u, v and u+v", "", -kInf, kInf), kFrontEnds | kStored),
          [](O & o) -> auto& { return o.mapping.alpha; }),
      bind<O>(
          with(number("beta", "Upper bound of u, v and u+v", "", -kInf, kInf), kFrontEnds | kStored),
          [](O & o) -> auto& { return o.mapping.beta; }),
      bind<O>(
          with(positive("max_error", "Largest reconstruction error of a mapped vertex", kDiagonal),
               kFrontEnds | kStored),
          [](O & o) -> auto& { return o.mapping.max_error; }),
  };
}

//! The detail correction of the vertices left unmapped.
std::vector<Option<AddOptions>> add_correction_options() {
  using O = AddOptions;
  return {
      bind<O>(
          with(integer("correction_neighbours",
                       "Mapped neighbours per unmapped vertex, the centers of detail correction", 1, 64),
               kFrontEnds | kStored, {"neighbours"}),
          [](O & o) -> auto& { return o.correction.neighbours; }),
      bind<O>(
          with(positive("correction_radius", "Farthest neighbour of detail correction", kDiagonal),
               kFrontEnds | kStored, {"neighbour_radius"}),
          [](O & o) -> auto& { return o.correction.radius; }),
  };
}

//! The two-stage parameterization, and how the scan is streamed.
std::vector<Option<AddOptions>> add_stage_options() {
  using O = AddOptions;
  return {
      bind<O>(
          with(integer("stages",
                       "1: the scan maps onto the base model's domain; 2: onto a simplified model of the "
                       "scan, which maps onto the base (the two-stage parameterization)",
                       1, 2),
               kFrontEnds | kManifest | kStored),
          [](O & o) -> auto& { return o.stages; }),
      bind<O>(
          with(integer("simplified_triangles", "Size of the two-stage simplified model", 100, 1000000),
               kFrontEnds | kManifest | kStored),
          [](O & o) -> auto& { return o.two_stage.triangles; }),
      bind<O>(
          with(integer("simplified_levels",
                       "Loop steps from the two-stage simplified model to the domain the scan maps onto", 0,
                       3),
               kFrontEnds | kManifest | kStored),
          [](O & o) -> auto& { return o.two_stage.levels; }),
      bind<O>(
          integer("chunk", "Vertices per pipeline chunk", 1, 1 << 24),
          [](O & o) -> auto& { return o.chunk; }),
  };
}

}  // namespace

const OptionTable<AddOptions>& add_options() {
  static const OptionTable<AddOptions> table = [] {
    OptionTable<AddOptions> t;
    t.options = add_subject_options();
    append_options(t.options, fit_options(), &AddOptions::fit);
    for (auto group : {add_mapping_options, add_correction_options, add_stage_options})
      for (auto& o : group()) t.options.push_back(std::move(o));
    return t;
  }();
  return table;
}

const OptionTable<ExaggerationOptions>& exaggeration_options() {
  using O = ExaggerationOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    OptionSpec weights =
        spec("weights", OptionKind::Text,
             "Per-region exaggeration weights, e.g. nose=1.5,chin=0.5,default=1 (regions: nose, chin, brow, "
             "cheeks, mouth, eyes, jaw)");
    weights.default_text = "1 everywhere";
    weights.check = weights_problem;
    Option<O> w;
    w.spec = weights;
    w.set = [](O& o, const OptionValue& v) { o.weights = parse_weights(std::get<std::string>(v)); };
    w.get = [](const O& o) -> OptionValue {
      std::string s;
      for (const auto& [region, value] : o.weights)
        s += (s.empty() ? "" : ",") + region + "=" + option_text(value);
      return s;
    };
    t.options = {
        bind<O>(
            with(number("exaggerate", "Exaggeration factor ef against the center face", "", -kInf, kInf),
                 kFrontEnds, {"exaggeration"}),
            [](O & o) -> auto& { return o.factor; }),
        bind<O>(
            with(spec("center", OptionKind::List, "Subjects of the center face, comma-separated"), kFrontEnds,
                 {}, "all"),
            [](O & o) -> auto& { return o.center; }),
        w,
        bind<O>(
            with(input_path("regions", "Regions file (JSON, from `regions`)"), kFrontEnds, {},
                 "grown from the bank's template"),
            [](O & o) -> auto& { return o.regions; }),
        bind<O>(
            spec("intersection_check", OptionKind::Flag, "Test the exaggerated base for self-intersections"),
            [](O & o) -> auto& { return o.check; }),
    };
    return t;
  }();
  return table;
}

namespace {
Option<ReconstituteOptions> outside_option_r() {
  return bind_choice<ReconstituteOptions, Outside>(
      spec("outside", OptionKind::Choice,
           "Scan parts outside the template: follow (move with the base model) or crop (drop them)"),
      [](ReconstituteOptions & o) -> auto& { return o.outside; },
      {{Outside::Follow, "follow"}, {Outside::Crop, "crop"}});
}
}  // namespace

const OptionTable<ReconstituteOptions>& reconstitute_options() {
  using O = ReconstituteOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    OptionSpec skin = spec("skin", OptionKind::Text, "Subject whose skin is used");
    skin.check = subject_id_problem;
    OptionSpec shape = with(spec("shape", OptionKind::Text, "Subject whose base model (shape) is used"),
                            kFrontEnds, {}, "the skin's");
    shape.check = subject_id_problem;
    t.options = {
        bind<O>(
            skin, [](O & o) -> auto& { return o.skin; }),
        bind<O>(
            shape, [](O & o) -> auto& { return o.shape; }),
    };
    append_options(t.options, exaggeration_options(), &O::exaggeration);
    t.options.push_back(outside_option_r());
    t.options.push_back(bind_choice<O, CorrectionKernel>(
        spec("kernel", OptionKind::Choice, "Detail correction kernel"),
        [](O & o) -> auto& { return o.kernel; },
        {{CorrectionKernel::Multiquadric, "multiquadric"}, {CorrectionKernel::Thin_plate, "thin-plate"}}));
    t.options.push_back(bind<O>(
        integer("chunk", "Vertices per pipeline chunk", 1, 1 << 24), [](O & o) -> auto& { return o.chunk; }));
    return t;
  }();
  return table;
}

const OptionTable<AugmentOptions>& augment_options() {
  using O = AugmentOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    t.options = {bind<O>(
        spec("keep", OptionKind::Flag,
             "Also write the scan's base model (<output>_base.ply) and landmarks "
             "(<output>_landmarks.csv)"),
        [](O & o) -> auto& { return o.keep; })};
    append_options(t.options, fit_options(), &O::fit);
    append_options(t.options, exaggeration_options(), &O::exaggeration);
    t.options.push_back(bind_choice<O, Outside>(
        spec("outside", OptionKind::Choice,
             "Scan parts outside the template: follow (move with the base model) or crop (drop them)"),
        [](O & o) -> auto& { return o.outside; }, {{Outside::Follow, "follow"}, {Outside::Crop, "crop"}}));
    t.options.push_back(bind<O>(
        integer("chunk", "Vertices per pipeline chunk", 1, 1 << 24), [](O & o) -> auto& { return o.chunk; }));
    return t;
  }();
  return table;
}

const OptionTable<AugmentJob>& augment_job_options() {
  using O = AugmentJob;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    t.options = {
        bind<O>(
            with(input_path("input", "Low-quality scan (.ply, .obj, .stl)"), kManifest),
            [](O & o) -> auto& { return o.input; }),
        bind<O>(
            manifest_column(fit_options().find("landmarks")->spec),
            [](O & o) -> auto& { return o.landmarks; }),
        bind<O>(
            with(spec("skin", OptionKind::List, "Skins to use, comma-separated (one output each)"),
                 kFrontEnds | kManifest, {"skins"}),
            [](O & o) -> auto& { return o.skins; }),
        bind<O>(
            manifest_column(exaggeration_options().find("exaggerate")->spec),
            [](O & o) -> auto& { return o.exaggeration; }),
        bind<O>(
            with(spec("output", OptionKind::Text,
                      "Output mesh; {skin} is replaced by the skin's id (needed for several skins)"),
                 kManifest, {}, "<input stem>_<skin>.ply"),
            [](O & o) -> auto& { return o.output; }),
    };
    return t;
  }();
  return table;
}

const OptionTable<BuildOptions>& build_options() {
  using O = BuildOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    Option<O> memory;
    memory.spec = with(spec("max_memory", OptionKind::Text,
                            "Memory the adds running at once may need together, e.g. 8G or 512M; a scan "
                            "needing more runs alone"),
                       kFrontEnds, {}, "half the physical memory");
    memory.spec.check = [](const std::string& text) {
      try {
        parse_memory_size(text);
        return std::string();
      } catch (const OptionError& e) {
        return e.problem();
      }
    };
    memory.set = [](O& o, const OptionValue& v) {
      o.max_memory = parse_memory_size(std::get<std::string>(v));
    };
    memory.get = [](const O& o) -> OptionValue {
      if (o.max_memory == 0) return std::monostate{};
      return std::to_string(o.max_memory);
    };
    Option<O> shard;
    shard.spec =
        spec("shard", OptionKind::Text,
             "K/N: build only shard K (0 <= K < N) of N into the bank (a shard bank; `merge` links the "
             "shards into one). Shard K gets the manifest's rows K, K+N, K+2N, ..., so the deal depends on "
             "the manifest alone, not on which scans are present (e.g. a Slurm array task: "
             "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)");
    shard.spec.default_text = "all rows";
    shard.spec.check = [](const std::string& text) {
      try {
        parse_shard(text);
        return std::string();
      } catch (const OptionError& e) {
        return e.problem();
      }
    };
    shard.set = [](O& o, const OptionValue& v) { o.shard = parse_shard(std::get<std::string>(v)); };
    shard.get = [](const O& o) -> OptionValue {
      if (o.shard.count <= 1) return std::monostate{};
      return std::to_string(o.shard.index) + "/" + std::to_string(o.shard.count);
    };
    t.options = {
        bind<O>(
            spec("replace", OptionKind::Flag,
                 "Replace a stored subject whose scan changed (else that row fails)"),
            [](O & o) -> auto& { return o.replace; }),
        bind<O>(
            with(integer("jobs", "Adds at once at most", 1, 256), kFrontEnds, {}, "the number of cores"),
            [](O & o) -> auto& { return o.jobs; }),
        memory,
        shard,
    };
    return t;
  }();
  return table;
}

const OptionTable<CenterOptions>& center_options() {
  using O = CenterOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    OptionSpec frame = with(spec("frame", OptionKind::Text, "Write in this subject's scan frame"), kFrontEnds,
                            {}, "the template's normalized frame");
    frame.check = subject_id_problem;
    t.options = {
        bind<O>(
            with(spec("subjects", OptionKind::List, "Subjects to average, comma-separated"), kFrontEnds, {},
                 "all"),
            [](O & o) -> auto& { return o.subjects; }),
        bind<O>(
            frame, [](O & o) -> auto& { return o.frame; }),
    };
    return t;
  }();
  return table;
}

const OptionTable<RegionGrowthOptions>& regions_options() {
  using O = RegionGrowthOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    t.options = {
        bind<O>(
            positive("radius", "Geodesic growth radius from the feature points",
                     "fraction of the template diagonal"),
            [](O & o) -> auto& { return o.radius; }),
        bind<O>(
            number("falloff", "Border falloff kernel radius (0: hard borders)",
                   "fraction of the template diagonal", 0, kInf),
            [](O & o) -> auto& { return o.falloff; }),
    };
    return t;
  }();
  return table;
}

const OptionTable<ExportBasesOptions>& export_bases_options() {
  using O = ExportBasesOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    t.options = {
        bind_choice<O, BaseFrame>(spec("frame", OptionKind::Choice,
                                       "The frame of the base models: the template's normalized frame (the "
                                       "subjects superimposed) or "
                                       "each subject's scan frame"),
                                  [](O & o) -> auto& { return o.frame; },
                                  {{BaseFrame::Normalized, "normalized"}, {BaseFrame::Scan, "scan"}}),
        bind<O>(
            with(spec("subjects", OptionKind::List, "Subjects to export, comma-separated"), kFrontEnds, {},
                 "all"),
            [](O & o) -> auto& { return o.subjects; }),
        bind_choice<O, MeshFormat>(spec("format", OptionKind::Choice, "Mesh format of the base models"),
                                   [](O & o) -> auto& { return o.format; },
                                   {{MeshFormat::Ply, "ply"}, {MeshFormat::Obj, "obj"}}),
    };
    return t;
  }();
  return table;
}

const OptionTable<DisplacementMapOptions>& displacement_map_options() {
  using O = DisplacementMapOptions;
  static const OptionTable<O> table = [] {
    OptionTable<O> t;
    OptionSpec subject = spec("subject", OptionKind::Text, "The subject whose skin is baked");
    subject.check = subject_id_problem;
    t.options = {
        bind<O>(
            subject, [](O & o) -> auto& { return o.subject; }),
        bind<O>(
            with(integer("displacement_map", "Bake a displacement map of N x N texels", 1, 32768), kFrontEnds,
                 {}, "none"),
            [](O & o) -> auto& { return o.size; }),
        bind<O>(
            integer("padding", "Texels padded around the covered region", 0, 1024),
            [](O & o) -> auto& { return o.padding; }),
        bind<O>(
            with(input_path("template", "The bank's template OBJ with its texture coordinates"), kFrontEnds,
                 {}, "canonical_face_model.obj of the data folder"),
            [](O & o) -> auto& { return o.template_obj; }),
        bind<O>(
            with(spec("normal_map", OptionKind::Path,
                      "Also write the scan's tangent-space normal map (8-bit RGB PNG) here"),
                 kFrontEnds, {}, "none"),
            [](O & o) -> auto& { return o.normal_map; }),
    };
    return t;
  }();
  return table;
}

namespace {

std::string uses_text(unsigned uses) {
  std::string s;
  for (const auto& [bit, name] : {std::pair{kCommandLine, "flag"}, std::pair{kPython, "Python"},
                                  std::pair{kManifest, "manifest"}, std::pair{kStored, "stored"}})
    if (uses & bit) s += (s.empty() ? "" : ", ") + std::string(name);
  return s;
}

template <class O>
std::string table_markdown(const std::string& title, const OptionTable<O>& t) {
  std::string s =
      "## " + title +
      "\n\n| option | type | unit | default | range | in | help |\n|---|---|---|---|---|---|---|\n";
  for (const Option<O>& o : t.options) {
    std::string name = "`" + o.spec.name + "`";
    for (const std::string& a : o.spec.aliases) name += " (alias `" + a + "`)";
    if (!o.spec.stored_as.empty()) name += " (stored as `" + o.spec.stored_as + "`)";
    const std::string def =
        o.spec.default_text.empty() ? option_text(t.default_value(o)) : o.spec.default_text;
    std::string help = o.spec.help;
    for (std::size_t at = help.find('|'); at != std::string::npos; at = help.find('|', at + 2))
      help.replace(at, 1, "\\|");
    s += "| " + name + " | " + option_kind_name(o.spec.kind) + " | " + o.spec.unit + " | " + def + " | " +
         option_range_text(o.spec) + " | " + uses_text(o.spec.uses) + " | " + help + " |\n";
  }
  return s + "\n";
}

}  // namespace

namespace {

using RO = RenderPictureOptions;

OptionSpec render_text(std::string name, std::string help, std::string default_text) {
  return with(spec(std::move(name), OptionKind::Text, std::move(help)), kFrontEnds, {},
              std::move(default_text));
}

//! A heat map's file, which also says where the heat comes from.
Option<RO> heat_option(std::string name, std::string help, HeatSource source) {
  Option<RO> o = bind<RO>(
      input_path(std::move(name), std::move(help)), [](RO & x) -> auto& { return x.heat_file; });
  o.set = [source](RO& x, const OptionValue& v) {
    x.heat = source;
    x.heat_file = std::get<std::string>(v);
  };
  o.get = [source](const RO& x) -> OptionValue {
    if (x.heat != source) return std::monostate{};
    return x.heat_file.string();
  };
  return o;
}

//! The camera and the picture: views, size, sampling, projection, shading, background.
std::vector<Option<RO>> render_camera_options() {
  using O = RO;
  return {
      parsed<O>(
          render_text("view",
                      "Views, comma-separated: front, back, left, right, top, bottom, three-quarter, face "
                      "(upright from the face's front whatever the axes: a bank subject by its fit, a mesh "
                      "by finding its face); or one direction x,y,z to look along (front looks along -z "
                      "with +y up)",
                      "front"),
          [](O& o, const std::string& v) { o.views = parse_views(v); }),
      parsed<O>(render_text("size", "Picture size WxH of each view", "800x800"),
                [](O& o, const std::string& v) {
                  std::tie(o.picture.width, o.picture.height) = parse_picture_size(v, "`size`");
                }),
      bind<O>(
          with(integer("samples", "Anti-aliasing: NxN jittered rays per pixel", 1, 16), kFrontEnds, {"aa"}),
          [](O & o) -> auto& { return o.picture.samples; }),
      flag_of<O>(
          spec("perspective", OptionKind::Flag, "Perspective camera (else orthographic)"),
          [](O& o) -> bool { return o.picture.projection == render::Projection::Perspective; },
          [](O& o, bool on) {
            o.picture.projection = on ? render::Projection::Perspective : render::Projection::Orthographic;
          }),
      flag_of<O>(
          spec("flat", OptionKind::Flag, "Flat faces instead of smooth shading"),
          [](O& o) -> bool { return !o.picture.smooth; }, [](O& o, bool on) { o.picture.smooth = !on; }),
      flag_of<O>(
          spec("unlit", OptionKind::Flag, "Surface or heat colours without lighting"),
          [](O& o) -> bool { return o.picture.shading == render::Shading::Unlit; },
          [](O& o, bool on) { o.picture.shading = on ? render::Shading::Unlit : render::Shading::Lit; }),
      bind<O>(
          with(number("field_of_view", "Perspective field of view across the shorter side", "degrees", 0, 180,
                      true),
               kFrontEnds, {"fov"}),
          [](O & o) -> auto& { return o.picture.field_of_view; }),
      parsed<O>(
          render_text("background", "transparent, white, black, grey, #rrggbb or #rrggbbaa", "transparent"),
          [](O& o, const std::string& v) { o.picture.background = parse_background(v); })};
}

//! The sheet of pictures: its grid and labels.
std::vector<Option<RO>> render_sheet_options() {
  using O = RO;
  return {parsed<O>(render_text("grid", "Sheet layout CxR: columns x rows", "one row per mesh"),
                    [](O& o, const std::string& v) {
                      std::tie(o.grid_columns, o.grid_rows) = parse_picture_size(v, "`grid`");
                    }),
          parsed<O>(render_text("labels", "Comma-separated labels, one per picture (mesh-major, then view)",
                                "none"),
                    [](O& o, const std::string& v) {
                      o.labels.clear();
                      std::stringstream in(v);
                      for (std::string part; std::getline(in, part, ',');) o.labels.push_back(part);
                      if (!v.empty() && v.back() == ',') o.labels.emplace_back();
                    })};
}

//! What is drawn over the surface: landmarks, a close-up, heat maps and their colour bar.
std::vector<Option<RO>> render_overlay_options() {
  using O = RO;
  return {
      bind<O>(
          with(input_path("landmarks",
                          "Landmarks to draw: CSV name,x,y,z, MeshLab .pp, CSV name,vertex (indices into "
                          "each mesh) or an iBUG-68 file; on a bank subject they must be in its scan frame"),
               kFrontEnds, {}, "none"),
          [](O & o) -> auto& { return o.landmarks; }),
      parsed<O>(
          render_text(
              "zoom",
              "Close-up x,y,z[,r] or NAME[,r]: centre in mesh coordinates (or a landmark of `landmarks`) "
              "and half-width r of the picture's shorter side in mesh units (r: 10% of the mesh's "
              "bounding-box diagonal when not given)",
              "none"),
          [](O& o, const std::string& v) { o.zoom = parse_zoom(v); }),
      heat_option("heat", "Heat map: raw little-endian float32 file, one value per vertex", HeatSource::File),
      heat_option("heat_diff", "Heat map of per-vertex distance to this mesh (same vertex count and order)",
                  HeatSource::VertexDistance),
      heat_option("heat_distance",
                  "Heat map of each vertex's distance to this surface (e.g. the scan; any connectivity)",
                  HeatSource::SurfaceDistance),
      parsed<O>(render_text("range", "Heat colour range min,max", "the values' min and max"),
                [](O& o, const std::string& v) {
                  std::tie(o.picture.heat.min, o.picture.heat.max) = parse_range(v);
                }),
      bind<O>(
          render_text("heat_label", "Text above the colour bar", "none"),
          [](O & o) -> auto& { return o.picture.heat.label; })};
}

//! Bank inputs: which subjects and what of them.
std::vector<Option<RO>> render_subject_options() {
  using O = RO;
  return {
      bind<O>(
          with(spec("subject", OptionKind::List,
                    "Bank input: subject ids to draw, comma-separated (one picture each)"),
               kFrontEnds, {"subjects"}),
          [](O & o) -> auto& { return o.subjects; }),
      bind_choice<O, SubjectPicture>(
          spec("what", OptionKind::Choice,
               "Bank input: base (the base model), scan (the scan reconstituted from its skin, all stored "
               "triangles), skin-offset (the scan coloured by the signed offset d in the subject's scan "
               "units, "
               "range +-(99th percentile of |d|) unless `range`; unmapped vertices in the plain surface "
               "colour), "
               "mapping (mapped vertices yellow, unmapped purple, and a legend)"),
          [](O & o) -> auto& { return o.what; },
          {{SubjectPicture::Base, "base"},
           {SubjectPicture::Scan, "scan"},
           {SubjectPicture::SkinOffset, "skin-offset"},
           {SubjectPicture::Mapping, "mapping"}}),
      bind<O>(
          spec("abs", OptionKind::Flag, "Bank input, `what` skin-offset: colour by |d| instead of d"),
          [](O & o) -> auto& { return o.absolute; })};
}

//! How surfaces and landmarks are drawn.
std::vector<Option<RO>> render_drawing_options() {
  using O = RO;
  return {
      bind_choice<O, SurfaceColour>(
          with(spec("colour", OptionKind::Choice,
                    "Mesh files and bank scans: colour (their vertex colours or PNG texture, when they have "
                    "them) or shaded (the shape alone)"),
               kFrontEnds, {"color"}),
          [](O & o) -> auto& { return o.colour; },
          {{SurfaceColour::Colour, "colour"}, {SurfaceColour::Shaded, "shaded"}}),
      bind<O>(
          spec("stored_landmarks", OptionKind::Flag,
               "Bank input: draw each subject's stored landmarks (those it was fitted with)"),
          [](O & o) -> auto& { return o.stored_landmarks; }),
      bind_choice<O, render::LabelStyle>(
          spec("landmark_labels", OptionKind::Choice,
               "Landmark names: names (beside their dots, or with leader lines; numbered with a legend "
               "where none fits), numbers (all in a legend) or none (dots only)"),
          [](O & o) -> auto& { return o.picture.label_style; },
          {{render::LabelStyle::Names, "names"},
           {render::LabelStyle::Numbers, "numbers"},
           {render::LabelStyle::None, "none"}}),
      parsed<O>(render_text("marker_size", "Radius of the landmark dots in pixels, 0.5 to 200",
                            "from the picture size"),
                [](O& o, const std::string& v) {
                  char* end = nullptr;
                  const float r = std::strtof(v.c_str(), &end);
                  if (end == v.c_str() || *end != '\0' || !(r >= 0.5f && r <= 200.f))
                    throw OptionError("marker_size", "must be a number from 0.5 to 200, not '" + v + "'");
                  o.picture.marker_radius = r;
                }),
      bind_choice<O, render::BackFaces>(
          spec("back_faces", OptionKind::Choice,
               "tinted (drawn red, with a legend when any shows) or hidden (not drawn: what is behind them "
               "shows)"),
          [](O & o) -> auto& { return o.picture.back_faces; },
          {{render::BackFaces::Tinted, "tinted"}, {render::BackFaces::Hidden, "hidden"}})};
}

//! Mesh files: the memory budget and the chunks that keep a render within it.
std::vector<Option<RO>> render_memory_options() {
  using O = RO;
  Option<O> memory =
      parsed<O>(render_text("max_memory",
                            "Mesh files: when a whole-mesh render is estimated above this, render "
                            "from chunks of triangles that "
                            "fit (512MiB, 2GiB, ...)",
                            "4GiB"),
                [](O& o, const std::string& v) { o.max_memory = parse_memory_size(v); });
  Option<O> chunks = bind<O>(
      with(integer("chunk_triangles",
                   "Mesh files: render from chunks of this many triangles (each with its own "
                   "BVH) instead of one scene; the picture is the same (0: automatic)",
                   0, kInf),
           kFrontEnds, {}, "one scene, or chunks when over `max_memory`"),
      [](O & o) -> auto& { return o.chunk_triangles; });
  return {memory, chunks};
}

}  // namespace

const OptionTable<RenderPictureOptions>& render_options() {
  static const OptionTable<RO> table = [] {
    OptionTable<RO> t;
    for (auto group : {render_camera_options, render_sheet_options, render_overlay_options,
                       render_subject_options, render_drawing_options, render_memory_options})
      for (Option<RO>& o : group()) t.options.push_back(std::move(o));
    return t;
  }();
  return table;
}

std::string options_reference() {
  return "# Options of the operations\n\n"
         "Generated from the one description of each operation's options "
         "(`pipeline/operation_options.cpp`);\n"
         "`tests/pipeline/option_table_test.cpp` checks that this file is that text. A flag is the name with "
         "`-`\n"
         "for `_` after two dashes (a flag that is on by default is turned off with `no-` before its name), "
         "a Python keyword is the "
         "name, a\n"
         "manifest column is the name (or an alias). \"in\" says where an option is offered; every option "
         "is\n"
         "checked the same way wherever its value comes from. print's table is `print_options()` in\n"
         "`pipeline/print.cpp`, beside the print geometry it alone links (the help of `skinbank print` lists "
         "it).\n\n" +
         table_markdown("fit (and the fit of add and augment)", fit_options()) +
         table_markdown(
             "add (with the fit's options; the build manifest's columns are those marked manifest)",
             add_options()) +
         table_markdown("exaggeration (reconstitute, augment)", exaggeration_options()) +
         table_markdown("reconstitute (with the exaggeration's options)", reconstitute_options()) +
         table_markdown("augment (with the fit's and the exaggeration's options)", augment_options()) +
         table_markdown("augment job (the augment manifest's columns)", augment_job_options()) +
         table_markdown("build", build_options()) + table_markdown("center", center_options()) +
         table_markdown("regions", regions_options()) +
         table_markdown("export of the bases (Python `Bank.export_bases`)", export_bases_options()) +
         table_markdown("export of a displacement map (Python `Bank.export_displacement_map`)",
                        displacement_map_options()) +
         table_markdown("render", render_options());
}

}  // namespace skinbank::pipeline
