// The Python module `skinbank`: a front end over pipeline/, like the command line, for every operation.
// Meshes are numpy arrays (vertices float32 n x 3, faces uint32 m x 3) or skinbank.Mesh with their
// attributes; stacks of base models and landmarks are arrays ready for learning; the GIL is released
// while an operation works; the library's errors are raised as skinbank.Error subclasses with the same
// messages. print and export run in the companion module _skinbank_heavy (OpenVDB, OpenEXR), loaded on
// first use.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/errors.h"
#include "pipeline/add.h"
#include "pipeline/augment.h"
#include "pipeline/bank_contents.h"
#include "pipeline/bank_edit.h"
#include "pipeline/build.h"
#include "pipeline/center.h"
#include "pipeline/fit.h"
#include "pipeline/landmark_export.h"
#include "pipeline/operation_options.h"
#include "pipeline/reconstitute.h"
#include "pipeline/render.h"
#include "pipeline/report.h"
#include "pipeline/verify.h"
#include "python/errors.h"
#include "python/keywords.h"
#include "python/mesh_object.h"
#include "stream/mesh_reader.h"
#include "stream/mesh_writer.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace skinbank::python {
namespace {

py::array_t<float> vertices_array(const std::vector<Vec3f>& v) {
  py::array_t<float> a({py::ssize_t(v.size()), py::ssize_t(3)});
  static_assert(sizeof(Vec3f) == 3 * sizeof(float));
  if (!v.empty()) std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(Vec3f));
  return a;
}

py::array_t<std::uint32_t> faces_array(const std::vector<Tri>& f) {
  py::array_t<std::uint32_t> a({py::ssize_t(f.size()), py::ssize_t(3)});
  static_assert(sizeof(Tri) == 3 * sizeof(std::uint32_t));
  if (!f.empty()) std::memcpy(a.mutable_data(), f.data(), f.size() * sizeof(Tri));
  return a;
}

py::tuple mesh_tuple(const Mesh& m) {
  return py::make_tuple(vertices_array(m.vertices), faces_array(m.faces));
}

py::object json_to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(
      j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

//! "scan" or "normalized", the frame of base models and landmarks. \throw OptionError naming `frame`.
pipeline::LandmarkFrame parse_frame(const std::string& text) {
  if (text == "scan") return pipeline::LandmarkFrame::Scan;
  if (text == "normalized") return pipeline::LandmarkFrame::Normalized;
  throw pipeline::OptionError("frame", "must be scan or normalized, not '" + text + "'");
}

//! A folder of its own under the system's temporary folder, removed with everything in it.
class TemporaryFolder {
 public:
  TemporaryFolder() {
    std::string pattern = (fs::temp_directory_path() / "skinbank-python-XXXXXX").string();
    if (!mkdtemp(pattern.data())) throw FormatError(pattern, "cannot make a temporary folder");
    path_ = pattern;
  }
  ~TemporaryFolder() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TemporaryFolder(const TemporaryFolder&) = delete;
  TemporaryFolder& operator=(const TemporaryFolder&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

//! One CSV field, quoted as stream/csv_line reads it back. \throw InvalidInput for a line break.
std::string csv_field(const std::string& text) {
  if (text.find_first_of("\r\n") != std::string::npos)
    throw InvalidInput("a scan path or id holds a line break: '" + text + "'");
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

//! A file a pipeline operation wrote, read back as a Python mesh; the texture, when the file names one
//! that the bank knows from the skin's scan, is that image (a temporary output's copy goes with it).
PyMesh read_back(const fs::path& file, const std::vector<std::string>& provenance,
                 const std::optional<fs::path>& texture = std::nullopt) {
  MeshData m;
  {
    py::gil_scoped_release release;
    m = read_mesh_data(file);
  }
  m.provenance = provenance;
  if (texture && !m.texture.empty()) m.texture = *texture;
  return to_python(m);
}

//! Where the skin subject's texture image is (its scan's, recorded when it was added), or its name
//! when it was not found then; none when its scan had no texture.
std::optional<fs::path> skin_texture(const store::Bank& bank, const std::string& skin) {
  const store::SubjectInfo info = bank.info(skin);
  if (info.texture_file.empty()) return std::nullopt;
  return fs::path(info.texture_source.empty() ? info.texture_file : info.texture_source);
}

py::dict build_row_dict(const pipeline::BuildRowResult& r) {
  py::dict d;
  d["line"] = r.line;
  d["id"] = r.id;
  d["scan"] = r.scan;
  d["status"] = pipeline::row_status_name(r.status);
  d["error"] = r.error.empty() ? py::object(py::none()) : py::object(py::str(r.error));
  d["seconds"] = r.seconds;
  return d;
}

py::dict render_result_dict(const pipeline::RenderPictureResult& r) {
  py::dict d;
  d["width"] = r.width;
  d["height"] = r.height;
  d["pictures"] = r.pictures;
  d["seconds"] = r.seconds;
  return d;
}

//! render(inputs, output, **options): pictures of mesh files or of one bank's subjects.
py::dict render_files(const std::vector<fs::path>& inputs, const fs::path& output,
                      const py::kwargs& options) {
  pipeline::RenderPictureOptions o;
  o.inputs = inputs;
  o.output = output;
  apply_keywords(pipeline::render_options(), o, options, "render");
  pipeline::RenderPictureResult r;
  {
    py::gil_scoped_release release;
    r = pipeline::render_picture(o);
  }
  return render_result_dict(r);
}

py::module_ heavy() { return py::module_::import("_skinbank_heavy"); }

class Bank {
 public:
  explicit Bank(fs::path path) : path_(std::move(path)) {}
  const fs::path& path() const { return path_; }

  std::vector<std::string> subjects() const {
    py::gil_scoped_release release;
    return pipeline::list_subjects(path_);
  }

  py::object info(const std::string& id) const {
    nlohmann::json j;
    {
      py::gil_scoped_release release;
      j = pipeline::subject_json(path_, id);
    }
    return json_to_python(j);
  }

  py::tuple base(const std::string& id, const std::string& frame) const {
    const pipeline::LandmarkFrame f = parse_frame(frame);
    Mesh m;
    {
      py::gil_scoped_release release;
      m = pipeline::read_base(store::Bank::open(path_, store::OpenMode::ReadOnly), id, f);
    }
    return mesh_tuple(m);
  }

  py::tuple bases(const std::string& frame, const std::optional<std::vector<std::string>>& subjects) const {
    const pipeline::LandmarkFrame f = parse_frame(frame);
    std::vector<Mesh> meshes;
    std::vector<std::string> ids;
    {
      py::gil_scoped_release release;
      ids = subjects ? *subjects : pipeline::list_subjects(path_);
      if (ids.empty()) throw InvalidInput(path_.string() + ": no subjects to stack");
      const store::Bank bank = store::Bank::open(path_, store::OpenMode::ReadOnly);
      for (const std::string& id : ids) {
        meshes.push_back(pipeline::read_base(bank, id, f));
        // One connectivity for the stack: a subject fitted with other Loop levels has other faces.
        if (meshes.back().faces != meshes.front().faces)
          throw InvalidInput(path_.string() + ": subjects '" + ids.front() + "' and '" + id +
                             "' have base models of different connectivity (Loop levels); stack them apart");
      }
    }
    const auto n = py::ssize_t(meshes.size()), v = py::ssize_t(meshes.front().vertices.size());
    py::array_t<float> stack({n, v, py::ssize_t(3)});
    for (py::ssize_t i = 0; i < n; ++i)
      std::memcpy(stack.mutable_data(i), meshes[std::size_t(i)].vertices.data(),
                  std::size_t(v) * sizeof(Vec3f));
    return py::make_tuple(stack, faces_array(meshes.front().faces));
  }

  py::tuple landmarks(const std::string& frame,
                      const std::optional<std::vector<std::string>>& subjects) const {
    const pipeline::LandmarkFrame f = parse_frame(frame);
    std::vector<std::vector<stream::NamedPoint>> points;
    {
      py::gil_scoped_release release;
      const std::vector<std::string> ids = subjects ? *subjects : pipeline::list_subjects(path_);
      if (ids.empty()) throw InvalidInput(path_.string() + ": no subjects to stack");
      const store::Bank bank = store::Bank::open(path_, store::OpenMode::ReadOnly);
      for (const std::string& id : ids) {
        points.push_back(pipeline::subject_landmarks(bank, id, f));
        const auto& first = points.front();
        const auto& these = points.back();
        bool same = these.size() == first.size();
        for (std::size_t k = 0; same && k < these.size(); ++k) same = these[k].name == first[k].name;
        // A subject fitted with a landmark file of other names has no row in the stack's order.
        if (!same)
          throw InvalidInput(path_.string() + ": subject '" + id +
                             "' was fitted with other landmarks than '" + ids.front() +
                             "'; stack them apart");
      }
    }
    const auto n = py::ssize_t(points.size()), k = py::ssize_t(points.front().size());
    py::array_t<float> stack({n, k, py::ssize_t(3)});
    auto s = stack.mutable_unchecked<3>();
    for (py::ssize_t i = 0; i < n; ++i)
      for (py::ssize_t j = 0; j < k; ++j) {
        const Vec3f& p = points[std::size_t(i)][std::size_t(j)].position;
        s(i, j, 0) = p.x, s(i, j, 1) = p.y, s(i, j, 2) = p.z;
      }
    std::vector<std::string> names;
    for (const stream::NamedPoint& p : points.front()) names.push_back(p.name);
    return py::make_tuple(names, stack);
  }

  py::dict subject_landmarks(const std::string& id, const std::string& frame) const {
    const pipeline::LandmarkFrame f = parse_frame(frame);
    std::vector<stream::NamedPoint> points;
    {
      py::gil_scoped_release release;
      points = pipeline::subject_landmarks(store::Bank::open(path_, store::OpenMode::ReadOnly), id, f);
    }
    py::dict d;
    for (const stream::NamedPoint& p : points)
      d[py::str(p.name)] = py::make_tuple(p.position.x, p.position.y, p.position.z);
    return d;
  }

  py::array skin(const std::string& id) const {
    std::vector<SkinTuple> s;
    {
      py::gil_scoped_release release;
      s = pipeline::read_skin(path_, id);
    }
    // A structured array with the bank's field names.
    py::list fields;
    fields.append(py::make_tuple("triangle", "<u4"));
    fields.append(py::make_tuple("u", "<f4"));
    fields.append(py::make_tuple("v", "<f4"));
    fields.append(py::make_tuple("d", "<f4"));
    const py::dtype dtype = py::dtype::from_args(fields);
    static_assert(sizeof(SkinTuple) == 16);
    py::array a(dtype, std::vector<py::ssize_t>{py::ssize_t(s.size())});
    if (!s.empty()) std::memcpy(a.mutable_data(), s.data(), s.size() * sizeof(SkinTuple));
    return a;
  }

  PyMesh reconstitute(const std::string& skin, const py::kwargs& options) const {
    pipeline::ReconstituteOptions o;
    o.bank = path_;
    pipeline::reconstitute_options().set_value(o, "skin", skin);
    apply_keywords(pipeline::reconstitute_options(), o, options, "reconstitute", {"skin"});
    o.attributes = true;
    MeshData m;
    {
      py::gil_scoped_release release;
      std::vector<std::string> provenance = pipeline::reconstitution_provenance(o);
      pipeline::reconstitute(
          o, [&](std::uint64_t vertices, std::uint64_t triangles, const AttributeLayout& layout) {
            return memory_writer(m, vertices, triangles, layout);
          });
      m.provenance = std::move(provenance);  // the writer starts m afresh
      if (const auto texture = skin_texture(store::Bank::open(path_, store::OpenMode::ReadOnly), o.skin))
        m.texture = *texture;
    }
    return to_python(m);
  }

  py::dict add(const fs::path& scan, const py::kwargs& options) const {
    pipeline::AddOptions o;
    o.bank = path_;
    o.scan = scan;
    apply_keywords(pipeline::add_options(), o, options, "add");
    pipeline::AddResult r;
    {
      py::gil_scoped_release release;
      r = pipeline::add(o);
    }
    py::dict d = json_to_python(pipeline::subject_json(r.info));
    d["holes"] = r.holes;
    d["outside"] = r.outside;
    d["seconds"] = r.seconds;
    return d;
  }

  py::dict build(const std::optional<fs::path>& manifest, const py::object& scans, py::kwargs options) const {
    if (manifest.has_value() == !scans.is_none())
      throw InvalidInput("build: give one of manifest= and scans=");
    pipeline::BuildOptions o;
    o.bank = path_;
    apply_keywords(pipeline::build_options(), o, take_keywords(pipeline::build_options(), options), "build");
    apply_keywords(pipeline::add_options(), o.defaults, options, "build", {"id"});
    std::optional<TemporaryFolder> folder;
    if (manifest) {
      o.manifest = *manifest;
    } else {
      // A list of scans (ids their file stems) or {id: scan}: the manifest the command would read.
      std::vector<std::pair<std::string, fs::path>> rows;
      if (py::isinstance<py::dict>(scans)) {
        for (const auto& [id, scan] : scans.cast<py::dict>())
          rows.emplace_back(py::cast<std::string>(id), py::cast<fs::path>(scan));
      } else {
        for (const py::handle scan : scans) {
          const fs::path p = py::cast<fs::path>(scan);
          rows.emplace_back(p.stem().string(), p);
        }
      }
      folder.emplace();
      o.manifest = folder->path() / "scans.csv";
      std::ofstream out(o.manifest);
      out << "id,scan\n";
      for (const auto& [id, scan] : rows)
        out << csv_field(id) << "," << csv_field(fs::absolute(scan).string()) << "\n";
      if (!out.flush()) throw FormatError(o.manifest.string(), "cannot write the manifest");
    }
    pipeline::BuildResult r;
    {
      py::gil_scoped_release release;
      r = pipeline::build(o);
    }
    py::dict d;
    py::list rows;
    for (const pipeline::BuildRowResult& row : r.rows) rows.append(build_row_dict(row));
    d["rows"] = rows;
    d["added"] = r.added;
    d["replaced"] = r.replaced;
    d["skipped"] = r.skipped;
    d["failed"] = r.failed;
    d["jobs"] = r.jobs;
    d["seconds"] = r.seconds;
    return d;
  }

  py::dict verify() const {
    pipeline::VerifyResult r;
    {
      py::gil_scoped_release release;
      r = pipeline::verify(path_);
    }
    py::list problems;
    for (const store::VerifyProblem& p : r.report.problems) {
      py::dict e;
      e["subject"] = p.subject;
      e["dataset"] = p.dataset;
      e["problem"] = p.message;
      problems.append(e);
    }
    py::dict d;
    d["ok"] = r.report.ok();
    d["subjects"] = r.report.subjects;
    d["subjects_reconstituted"] = r.reconstituted;
    d["datasets_read"] = r.report.datasets;
    d["bytes_read"] = r.report.bytes;
    d["problems"] = problems;
    d["notes"] = r.report.notes;
    d["forced"] = r.forced;
    return d;
  }

  py::object augment(const fs::path& scan, const py::object& skin, const std::optional<std::string>& output,
                     py::kwargs options) const {
    pipeline::AugmentOptions o;
    o.bank = path_;
    pipeline::AugmentJob job;
    job.input = scan;
    const bool several = !py::isinstance<py::str>(skin);
    const pipeline::OptionSpec& skin_spec = pipeline::augment_job_options().find("skin")->spec;
    pipeline::augment_job_options().set_value(job, "skin", keyword_value(skin_spec, skin));
    apply_keywords(pipeline::augment_job_options(), job,
                   take_keywords(pipeline::augment_job_options(), options), "augment",
                   {"input", "skin", "output"});
    apply_keywords(pipeline::augment_options(), o, options, "augment");
    std::optional<TemporaryFolder> folder;
    if (output) {
      job.output = *output;
    } else {
      folder.emplace();
      job.output = (folder->path() / (job.skins.size() > 1 ? "{skin}.ply" : "augmented.ply")).string();
    }
    pipeline::AugmentResult r;
    std::vector<std::optional<fs::path>> textures;
    {
      py::gil_scoped_release release;
      const pipeline::Augmenter augmenter(o);
      r = augmenter.run(job);
      const store::Bank bank = store::Bank::open(path_, store::OpenMode::ReadOnly);
      for (const std::string& s : job.skins) textures.push_back(skin_texture(bank, s));
    }
    py::list meshes;
    for (std::size_t i = 0; i < r.outputs.size(); ++i)
      // An output of the caller's carries its own copy of the texture; a temporary one's goes with it.
      meshes.append(read_back(r.outputs[i], r.provenance[i], output ? std::nullopt : textures[i]));
    return several ? py::object(meshes) : meshes[0];
  }

  PyMesh center(const std::optional<fs::path>& output, const py::kwargs& options) const {
    pipeline::CenterOptions o;
    o.bank = path_;
    apply_keywords(pipeline::center_options(), o, options, "center");
    std::optional<TemporaryFolder> folder;
    if (output) {
      o.output = *output;
    } else {
      folder.emplace();
      o.output = folder->path() / "center.ply";
    }
    pipeline::CenterResult r;
    {
      py::gil_scoped_release release;
      r = pipeline::center(o);
    }
    return read_back(o.output, r.provenance);
  }

  py::dict regions(const fs::path& output, const py::kwargs& options) const {
    RegionGrowthOptions growth;
    apply_keywords(pipeline::regions_options(), growth, options, "regions");
    FaceRegions regions;
    {
      py::gil_scoped_release release;
      regions = pipeline::write_regions(path_, output, growth).regions;
    }
    py::dict members;
    for (std::size_t r = 0; r < regions.names.size(); ++r)
      members[py::str(regions.names[r])] = regions.members[r];
    py::dict d;
    d["regions"] = members;
    d["template_vertices"] = regions.template_vertices;
    d["falloff"] = regions.falloff;
    return d;
  }

  py::dict render(const fs::path& output, const py::kwargs& options) const {
    return render_files({path_}, output, options);
  }

  py::object export_bases(const fs::path& output, const py::kwargs& options) const {
    return heavy().attr("export_bases")(path_, output, **options);
  }

  py::object export_displacement_map(const fs::path& output, const std::string& subject, std::uint32_t size,
                                     const py::kwargs& options) const {
    return heavy().attr("export_displacement_map")(path_, output, subject, size, **options);
  }

  void remove(const std::vector<std::string>& ids) const {
    py::gil_scoped_release release;
    pipeline::remove_subjects(path_, ids);
  }

  void rename(const std::string& from, const std::string& to) const {
    py::gil_scoped_release release;
    pipeline::rename_subject(path_, from, to);
  }

  py::dict merge(const std::vector<fs::path>& others, bool copy) const {
    pipeline::MergeResult r;
    {
      py::gil_scoped_release release;
      r = pipeline::merge_banks({path_, others, copy});
    }
    py::list subjects;
    for (const pipeline::MergedSubject& s : r.subjects) subjects.append(py::make_tuple(s.id, s.from));
    py::dict d;
    d["subjects"] = subjects;
    d["already_linked"] = r.already;
    d["created"] = r.created;
    d["copied"] = r.copied;
    return d;
  }

  py::dict compact() const {
    store::CompactResult r;
    {
      py::gil_scoped_release release;
      r = pipeline::compact_bank(path_);
    }
    py::dict d;
    d["subjects"] = r.subjects;
    d["linked"] = r.linked;
    d["bytes_before"] = r.bytes_before;
    d["bytes_after"] = r.bytes_after;
    return d;
  }

  py::dict report(const fs::path& output, const std::optional<fs::path>& build_log, std::uint32_t thumbnail,
                  bool thumbnails) const {
    pipeline::ReportOptions o;
    o.bank = path_;
    o.output = output;
    o.build_log = build_log;
    o.thumbnail = thumbnail;
    o.thumbnails = thumbnails;
    pipeline::ReportResult r;
    {
      py::gil_scoped_release release;
      r = pipeline::write_report(o);
    }
    py::dict d;
    d["subjects"] = r.subjects;
    d["with_warnings"] = r.warned;
    d["refused"] = r.refused;
    d["pictures"] = r.folder;
    d["seconds"] = r.seconds;
    return d;
  }

 private:
  fs::path path_;
};

//! The fit's options and the template's (the only options of `add` a fit also takes).
pipeline::FitScanOptions fit_scan_options(const fs::path& scan, const py::kwargs& options,
                                          const std::string& operation) {
  pipeline::AddOptions templates;
  pipeline::FitScanOptions o;
  py::kwargs fitting;
  for (const auto& [key, value] : options) {
    const std::string name = key.cast<std::string>();
    if (name == "template" || name == "template_landmarks") {
      py::kwargs one;
      one[key] = value;
      apply_keywords(pipeline::add_options(), templates, one, operation);
    } else {
      fitting[key] = value;
    }
  }
  apply_keywords(pipeline::fit_options(), o.fit, fitting, operation);
  o.fit.scan = scan;
  o.template_files = pipeline::find_template(templates.template_mesh, templates.template_landmarks);
  return o;
}

py::tuple fit(const fs::path& scan, const py::kwargs& options) {
  const pipeline::FitScanOptions o = fit_scan_options(scan, options, "fit");
  pipeline::FitScanResult r;
  {
    py::gil_scoped_release release;
    r = pipeline::fit_scan(o, pipeline::quiet_progress());
  }
  return mesh_tuple(Mesh{r.fit.fit.base, r.base_faces});
}

py::tuple detect_landmarks(const fs::path& scan, const py::kwargs& options) {
  const pipeline::FitScanOptions o = fit_scan_options(scan, options, "detect_landmarks");
  pipeline::FitScanResult r;
  {
    py::gil_scoped_release release;
    r = pipeline::fit_scan(o, pipeline::quiet_progress());
  }
  const std::vector<stream::NamedPoint>& points = r.fit.landmarks_used;
  std::vector<std::string> names;
  std::vector<Vec3f> positions;
  for (const stream::NamedPoint& p : points) {
    names.push_back(p.name);
    positions.push_back(p.position);
  }
  return py::make_tuple(names, vertices_array(positions), json_to_python(pipeline::fit_check_json(r.fit)));
}

const char* const kFrames =
    "frame='scan': the subject's scan frame (its scan file's coordinates and unit). frame='normalized': the "
    "template's normalized frame (to_scan undone: position, orientation and scale taken out, the frame "
    "`export --bases` writes), where subjects differ by shape only.";

//! The Bank's reading: its subjects, what it records, base models, landmarks and skins, reconstitution.
void bind_bank_reading(py::class_<Bank>& cls) {
  const std::string frames = kFrames;
  cls.def_property_readonly("path", &Bank::path)
      .def("subjects", &Bank::subjects, "Subject ids, sorted")
      .def("info", &Bank::info, py::arg("id"), "What the bank records about a subject, as a dict")
      .def("base", &Bank::base, py::arg("id"), py::arg("frame") = "scan",
           ("The subject's base model: (vertices float32 n x 3, faces uint32 m x 3, the template's after its "
            "Loop levels). " +
            frames)
               .c_str())
      .def("bases", &Bank::bases, py::arg("frame") = "normalized", py::arg("subjects") = py::none(),
           ("Every subject's base model stacked for learning: (vertices float32 n_subjects x n_vertices x 3 "
            "in "
            "the order of `subjects` (default: subjects()), faces uint32 m x 3 shared by all). " +
            frames + " Subjects of different Loop levels raise InvalidInput.")
               .c_str())
      .def("landmarks", &Bank::landmarks, py::arg("frame") = "normalized", py::arg("subjects") = py::none(),
           ("The landmarks the subjects were fitted with, stacked: (names, float32 n_subjects x k x 3), rows "
            "in "
            "the order of `subjects` (default: subjects()), columns in the order of names. " +
            frames)
               .c_str())
      .def("subject_landmarks", &Bank::subject_landmarks, py::arg("id"), py::arg("frame") = "scan",
           ("The landmarks one subject was fitted with, {name: (x, y, z)} (what `skinbank landmarks "
            "--subject` "
            "exports). " +
            frames)
               .c_str())
      .def(
          "skin", &Bank::skin, py::arg("id"),
          "The subject's skin: one (triangle, u, v, d) per scan vertex, in scan order; triangle 0xffffffff = "
          "unmapped; d along the domain's normal, in the scan's unit")
      .def(
          "reconstitute", &Bank::reconstitute, py::arg("skin"),
          keyword_doc(
              "A skin on a base model (the skin's own, or subject `shape`'s), optionally exaggerated against "
              "the center face: a Mesh with the skin's colours and texture coordinates (normals: the stored "
              "ones in a round trip, recomputed otherwise), in the shape's scan frame and unit, vertices in "
              "the skin's scan order; the same as `skinbank reconstitute` writes",
              pipeline::reconstitute_options(), {"skin"})
              .c_str());
}

//! The Bank's operations: add, build, verify, augment, center, regions, render, export.
void bind_bank_operations(py::class_<Bank>& cls) {
  cls.def("add", &Bank::add, py::arg("scan"),
          keyword_doc("Fits the scan, captures its skin and stores it (the bank is created when "
                      "missing). Returns the subject's info. A scan the fit refuses raises FitRefused",
                      pipeline::add_options())
              .c_str())
      .def("build", &Bank::build, py::arg("manifest") = py::none(), py::arg("scans") = py::none(),
           (keyword_doc(
                "Adds many scans, resumable, as `skinbank build` does: from a CSV manifest (manifest=), or a "
                "list of scans (ids their file stems) or a dict {id: scan} (scans=). A failed row does not "
                "stop the rest: it is in the result's rows with status 'failed' and its error. Returns "
                "{rows, added, replaced, skipped, failed, jobs, seconds}",
                pipeline::build_options()) +
            "\nAnd every option of add, as the rows' default:\n" +
            keyword_lines(pipeline::add_options(), {"id", "replace"}))
               .c_str())
      .def(
          "verify", &Bank::verify,
          "Reads the whole bank and checks it (checksums, ranges, counts, every subject's round trip), as "
          "`skinbank verify` does. Returns {ok, subjects, subjects_reconstituted, datasets_read, bytes_read, "
          "problems: [{subject, dataset, problem}], notes, forced}")
      .def("augment", &Bank::augment, py::arg("scan"), py::arg("skin"), py::arg("output") = py::none(),
           // The job's own keywords (landmarks, exaggerate) are the same options as these.
           keyword_doc(
               "Resolution augmentation of a low-quality scan: the template fitted to it (not stored), "
               "optionally exaggerated, with the bank's skin on it. A Mesh (a list of them when `skin` is a "
               "list), in the scan's frame and unit, with the skin's colours and texture coordinates. "
               "output: also written there ({skin} in it is each skin's id)",
               pipeline::augment_options())
               .c_str())
      .def("center", &Bank::center, py::arg("output") = py::none(),
           keyword_doc("The center face (the mean base model) of all or chosen subjects: a Mesh in the "
                       "template's normalized frame, or subject `frame`'s scan frame. output: also "
                       "written there",
                       pipeline::center_options())
               .c_str())
      .def("regions", &Bank::regions, py::arg("output"),
           keyword_doc("Writes the template's face regions as JSON (the file `regions=` takes). Returns "
                       "{regions: {name: vertices}, template_vertices, falloff}",
                       pipeline::regions_options())
               .c_str())
      .def("render", &Bank::render, py::arg("output"),
           keyword_doc("Pictures of the bank's subjects (subject=) as one PNG, as `skinbank render "
                       "bank.h5` draws them. Returns {width, height, pictures, seconds}",
                       pipeline::render_options())
               .c_str())
      .def("export_bases", &Bank::export_bases, py::arg("output"),
           keyword_doc("Writes every chosen subject's base model into the folder `output` (one "
                       "connectivity, the template's feature points, index.csv and index.json), "
                       "as `skinbank export --bases` does. Returns {subjects, triangle_count}",
                       pipeline::export_bases_options())
               .c_str())
      .def("export_displacement_map", &Bank::export_displacement_map, py::arg("output"), py::arg("subject"),
           py::arg("size"),
           keyword_doc("Bakes the subject's skin offsets into the template's texture layout, size x size "
                       "texels: a 16-bit PNG (d = offset + scale * value) or an OpenEXR float map (.exr), "
                       "with a JSON sidecar, as `skinbank export --displacement-map` does. Returns the "
                       "figures (d in the scan's unit)",
                       pipeline::displacement_map_options(), {"subject", "displacement_map"})
               .c_str());
}

//! The Bank's subject management and its report.
void bind_bank_edits(py::class_<Bank>& cls) {
  cls.def("remove", &Bank::remove, py::arg("ids"),
          "Removes subjects (all checked first: an unknown id removes nothing); compact() gives the space "
          "back")
      .def("rename", &Bank::rename, py::arg("old"), py::arg("new"), "Gives a subject another id")
      .def("merge", &Bank::merge, py::arg("others"), py::arg("copy") = false,
           "Brings the subjects of other banks (same template) in: linked (the other banks must stay) or "
           "copied. The bank is created when missing. Returns {subjects: [(id, from)], already_linked, "
           "created, copied}")
      .def("compact", &Bank::compact,
           "Rewrites the bank into a new file, verifies it and puts it in place (the space of removed "
           "subjects "
           "back). Returns {subjects, linked, bytes_before, bytes_after}")
      .def(
          "report", &Bank::report, py::arg("output"), py::arg("build_log") = py::none(),
          py::arg("thumbnail") = 240, py::arg("thumbnails") = true,
          "Writes the HTML page `skinbank report` writes (pictures in <name>_files/ beside it); build_log: a "
          "build's JSON summary, whose refused rows it lists. Returns the counts");
}

//! The module's functions on scans and mesh files.
void bind_functions(py::module_& m) {
  m.def("fit", &fit, py::arg("scan"),
        keyword_doc("Fits the template to a scan: the base model (vertices float32 n x 3 in the scan's "
                    "frame and unit, faces uint32 m x 3). A fit that fails its quality check raises "
                    "FitRefused unless force=True. Also template= and template_landmarks= as add takes "
                    "them",
                    pipeline::fit_options())
            .c_str());
  m.def("detect_landmarks", &detect_landmarks, py::arg("scan"),
        keyword_doc("Finds a scan's landmarks as `skinbank landmarks scan.ply` does (the fit and its "
                    "quality check included): (names, float32 k x 3 in the scan's frame and unit, the "
                    "fit check as a dict). landmarks_out= also writes them (.pp or CSV). Also "
                    "template= and template_landmarks=",
                    pipeline::fit_options())
            .c_str());
  m.def(
      "read_mesh",
      [](const fs::path& path) {
        MeshData mesh;
        {
          py::gil_scoped_release release;
          mesh = read_mesh_data(path);
        }
        return to_python(mesh);
      },
      py::arg("path"),
      "Reads a .ply, .obj or .stl mesh with the colours, normals and texture coordinates it has: a Mesh in "
      "the "
      "file's coordinates");
  m.def(
      "write_mesh",
      [](const fs::path& path, const PyMesh& mesh) {
        const MeshData data = from_python(mesh);
        py::gil_scoped_release release;
        write_mesh_data(path, data);
      },
      py::arg("path"), py::arg("mesh"),
      "Writes a Mesh (format from the extension: PLY keeps every attribute, OBJ colours, normals, texture "
      "coordinates and the texture's material, STL none), its provenance and this writer named in the "
      "header, its texture image copied beside it");
  m.def(
      "write_mesh",
      [](const fs::path& path, const py::object& vertices, const py::object& faces) {
        const MeshData data = from_python({vertices, faces, py::none(), py::none(), py::none(), {}, {}});
        py::gil_scoped_release release;
        write_mesh_data(path, data);
      },
      py::arg("path"), py::arg("vertices"), py::arg("faces"),
      "Writes vertices (n x 3) and faces (m x 3); the format from the extension");
  m.def(
      "render",
      [](const py::object& inputs, const fs::path& output, const py::kwargs& options) {
        std::vector<fs::path> files;
        if (py::isinstance<py::str>(inputs) ||
            py::isinstance(inputs, py::module_::import("os").attr("PathLike")))
          files.push_back(py::cast<fs::path>(inputs));
        else
          files = py::cast<std::vector<fs::path>>(inputs);
        return render_files(files, output, options);
      },
      py::arg("inputs"), py::arg("output"),
      keyword_doc("Pictures of mesh files (a path or a list), or of one bank's subjects, as one PNG, as "
                  "`skinbank render` draws them. Returns {width, height, pictures, seconds}",
                  pipeline::render_options())
          .c_str());
  m.def(
      "find_template", [] { return pipeline::find_template().mesh; },
      "The template mesh the operations use when none is given");
}

//! print_mesh comes from the companion module, loaded when it is first asked for (it links OpenVDB).
void bind_heavy_lookup(py::module_& m) {
  m.def(
      "__getattr__",
      [](const std::string& name) -> py::object {
        if (name == "print_mesh") return heavy().attr("print_mesh");
        throw py::attribute_error("module 'skinbank' has no attribute '" + name + "'");
      },
      py::arg("name"));
  m.def("__dir__", [m]() {
    py::list names = py::module_::import("builtins").attr("list")(m.attr("__dict__").attr("keys")());
    names.append("print_mesh");
    return names;
  });
}

}  // namespace
}  // namespace skinbank::python

PYBIND11_MODULE(skinbank, m) {
  using namespace skinbank;
  m.doc() =
      "skinbank: fit face scans, bank their 3D skin, reconstitute faces at full resolution.\n\n"
      "Every operation of the command line, with the same options as keywords (docs/options.md). Lengths "
      "are in the unit of the scan they come from unless an option says otherwise.";
  m.attr("__version__") = SKINBANK_VERSION;
  python::define_errors(m);
  python::bind_mesh(m);
  py::class_<python::Bank> bank(
      m, "Bank", "A skin bank (HDF5 file); opened for each call, so it never holds the file open");
  bank.def(py::init<fs::path>(), py::arg("path"));
  python::bind_bank_reading(bank);
  python::bind_bank_operations(bank);
  python::bind_bank_edits(bank);
  python::bind_functions(m);
  python::bind_heavy_lookup(m);
}
