// The Python module `skinbank`: a front end over pipeline/, like the command line. Meshes are numpy
// arrays (vertices float32 n x 3, faces uint32 m x 3); the GIL is released while an operation works;
// the library's errors are raised as skinbank.Error subclasses with the same messages.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "compute/core/errors.h"
#include "pipeline/add.h"
#include "pipeline/bank_contents.h"
#include "pipeline/fit.h"
#include "pipeline/landmark_export.h"
#include "pipeline/reconstitute.h"
#include "pipeline/report.h"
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

Mesh mesh_from_arrays(const py::array& vertices, const py::array& faces) {
  const auto v = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(vertices);
  const auto f = py::array_t<std::uint32_t, py::array::c_style | py::array::forcecast>::ensure(faces);
  if (!v || v.ndim() != 2 || v.shape(1) != 3) throw InvalidInput("vertices must be an n x 3 array");
  if (!f || f.ndim() != 2 || f.shape(1) != 3)
    throw InvalidInput("faces must be an m x 3 array of vertex indices");
  Mesh m;
  m.vertices.resize(std::size_t(v.shape(0)));
  m.faces.resize(std::size_t(f.shape(0)));
  if (!m.vertices.empty())
    std::memcpy(static_cast<void*>(m.vertices.data()), v.data(), m.vertices.size() * sizeof(Vec3f));
  if (!m.faces.empty())
    std::memcpy(static_cast<void*>(m.faces.data()), f.data(), m.faces.size() * sizeof(Tri));
  for (const Tri& t : m.faces)
    for (std::uint32_t i : t)
      if (i >= m.vertices.size()) throw InvalidInput("a face index is out of range");
  return m;
}

// The options a Python keyword gives, by name, applied to AddOptions (the command line's names with
// '_' for '-'). Unknown names are an error, as an unknown option is on the command line.
void apply_add_option(pipeline::AddOptions& o, const std::string& name, const py::handle& value) {
  if (name == "replace")
    o.replace = value.cast<bool>();
  else if (name == "stages")
    o.stages = value.cast<int>();
  else if (name == "domain_levels")
    o.domain_levels = value.cast<int>();
  else if (name == "chunk")
    o.chunk = value.cast<std::size_t>();
  else if (name == "template")
    o.template_mesh = value.cast<fs::path>();
  else if (name == "template_landmarks")
    o.template_landmarks = value.cast<fs::path>();
  else if (name == "landmarks_out")
    o.fit.landmarks_out = value.cast<fs::path>();
  else if (name == "up")
    o.fit.up = value.cast<std::string>();
  else if (name == "front")
    o.fit.front = value.cast<std::string>();
  else if (name == "force")
    o.fit.force = value.cast<bool>();
  else if (name == "unit")
    o.unit = pipeline::parse_length_unit(value.cast<std::string>());
  else if (name == "projection")
    o.fit.projection = pipeline::parse_projection(value.cast<std::string>());
  else if (name == "max_projection")
    o.fit.fit.max_projection = value.cast<double>();
  else if (name == "proxy_triangles")
    o.fit.proxy_triangles = value.cast<std::uint64_t>();
  else if (name == "normal_agreement")
    o.fit.fit.min_normal_agreement = value.cast<double>();
  else if (name == "footprint")
    o.fit.fit.footprint = value.cast<double>();
  else if (name == "tolerance")
    o.mapping.candidate_tolerance = value.cast<double>();
  else if (name == "max_offset")
    o.mapping.max_offset = value.cast<double>();
  else if (name == "alpha")
    o.mapping.alpha = value.cast<double>();
  else if (name == "beta")
    o.mapping.beta = value.cast<double>();
  else if (name == "max_error")
    o.mapping.max_error = value.cast<double>();
  else if (name == "neighbours")
    o.correction.neighbours = value.cast<int>();
  else if (name == "neighbour_radius")
    o.correction.radius = value.cast<double>();
  else if (name == "simplified_triangles")
    o.two_stage.triangles = value.cast<std::size_t>();
  else if (name == "simplified_levels")
    o.two_stage.levels = value.cast<int>();
  else
    throw InvalidInput("add: unknown option '" + name + "'");
}

py::object json_to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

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

  py::tuple base(const std::string& id) const {
    Mesh m;
    {
      py::gil_scoped_release release;
      m = pipeline::read_base(path_, id);
    }
    return mesh_tuple(m);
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

  py::tuple reconstitute(const std::string& skin, const std::optional<std::string>& shape, double exaggerate,
                         const std::optional<std::vector<std::string>>& center,
                         const std::optional<std::map<std::string, double>>& weights,
                         const std::string& outside, const std::string& kernel) const {
    pipeline::ReconstituteOptions o;
    o.bank = path_;
    o.skin = skin;
    o.shape = shape.value_or("");
    o.exaggeration.factor = exaggerate;
    if (center) o.exaggeration.center = *center;
    if (weights) o.exaggeration.weights = *weights;
    o.outside = pipeline::parse_outside(outside);
    o.kernel = pipeline::parse_kernel(kernel);
    Mesh m;
    {
      py::gil_scoped_release release;
      pipeline::reconstitute_to_mesh(o, m);
    }
    return mesh_tuple(m);
  }

  py::dict add(const fs::path& scan, const std::optional<std::string>& id,
               const std::optional<fs::path>& landmarks, const py::kwargs& options) const {
    pipeline::AddOptions o;
    o.bank = path_;
    o.scan = scan;
    o.id = id.value_or("");
    o.fit.landmarks = landmarks;
    for (const auto& [key, value] : options) apply_add_option(o, key.cast<std::string>(), value);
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

  py::dict landmarks(const std::string& id, const std::string& frame) const {
    std::vector<stream::NamedPoint> points;
    {
      py::gil_scoped_release release;
      points = pipeline::subject_landmarks(store::Bank::open(path_, store::OpenMode::ReadOnly), id,
                                           pipeline::parse_landmark_frame(frame));
    }
    py::dict d;
    for (const stream::NamedPoint& p : points)
      d[py::str(p.name)] = py::make_tuple(p.position.x, p.position.y, p.position.z);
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

py::tuple fit(const fs::path& scan, const std::optional<fs::path>& landmarks,
              const std::optional<fs::path>& tmpl, const std::optional<fs::path>& template_landmarks,
              const std::optional<std::string>& up, const std::optional<std::string>& front, bool force,
              const std::string& projection) {
  pipeline::FitScanOptions o;
  o.template_files = pipeline::find_template(tmpl, template_landmarks);
  o.fit.scan = scan;
  o.fit.landmarks = landmarks;
  o.fit.up = up;
  o.fit.front = front;
  o.fit.force = force;
  o.fit.projection = pipeline::parse_projection(projection);
  pipeline::FitScanResult r;
  {
    py::gil_scoped_release release;
    r = pipeline::fit_scan(o, pipeline::quiet_progress());
  }
  return mesh_tuple(Mesh{r.fit.fit.base, r.base_faces});
}

}  // namespace
}  // namespace skinbank::python

PYBIND11_MODULE(skinbank, m) {
  using namespace skinbank;
  using python::Bank;
  m.doc() = "skinbank: fit face scans, bank their 3D skin, reconstitute faces at full resolution";
  m.attr("__version__") = SKINBANK_VERSION;

  // Base class first: pybind11 tries the translators last registered first, so the subclasses win.
  const py::handle error = py::register_exception<Error>(m, "Error", PyExc_RuntimeError);
  py::register_exception<InvalidInput>(m, "InvalidInput", error);
  py::register_exception<FormatError>(m, "FormatError", error);
  py::register_exception<StoreError>(m, "StoreError", error);
  py::register_exception<SolverError>(m, "SolverError", error);

  py::class_<Bank>(m, "Bank",
                   "A skin bank (HDF5 file); opened for each call, so it never holds the file open")
      .def(py::init<fs::path>(), py::arg("path"))
      .def_property_readonly("path", &Bank::path)
      .def("subjects", &Bank::subjects, "Subject ids, sorted")
      .def("info", &Bank::info, py::arg("id"), "What the bank records about a subject, as a dict")
      .def("base", &Bank::base, py::arg("id"),
           "The subject's base model: (vertices float32 n x 3, faces uint32 m x 3)")
      .def("skin", &Bank::skin, py::arg("id"),
           "The subject's skin: one (triangle, u, v, d) per scan vertex; triangle 0xffffffff = unmapped")
      .def(
          "reconstitute", &Bank::reconstitute, py::arg("skin"), py::arg("shape") = py::none(),
          py::arg("exaggerate") = 0.0, py::arg("center") = py::none(), py::arg("weights") = py::none(),
          py::arg("outside") = "follow", py::arg("kernel") = "multiquadric",
          "A skin on a base model (the skin's own, or subject `shape`'s), optionally exaggerated against the "
          "center face of `center` (default: all subjects) with per-region `weights`: (vertices, faces), the "
          "same as `skinbank reconstitute` writes")
      .def("landmarks", &Bank::landmarks, py::arg("id"), py::arg("frame") = "scan",
           "The landmarks the subject was fitted with, {name: (x, y, z)}, in its scan frame or the "
           "template's normalized frame (frame='normalized')")
      .def("report", &Bank::report, py::arg("output"), py::arg("build_log") = py::none(),
           py::arg("thumbnail") = 240, py::arg("thumbnails") = true,
           "Writes the HTML page `skinbank report` writes (pictures in <name>_files/ beside it); build_log: "
           "a build's JSON summary, whose refused rows it lists. Returns the counts")
      .def("add", &Bank::add, py::arg("scan"), py::arg("id") = py::none(), py::arg("landmarks") = py::none(),
           "Fits the scan, captures its skin and stores it (the bank is created when missing); options as "
           "`skinbank add` takes them, e.g. stages=2, replace=True, max_offset=0.02. Returns the subject's "
           "info");

  m.def("fit", &python::fit, py::arg("scan"), py::arg("landmarks") = py::none(),
        py::arg("template") = py::none(), py::arg("template_landmarks") = py::none(),
        py::arg("up") = py::none(), py::arg("front") = py::none(), py::arg("force") = false,
        py::arg("projection") = "normal",
        "Fits the template to a scan: the base model (vertices, faces). Landmarks are found automatically "
        "unless given; up/front are optional hints; a fit that fails its quality check raises InvalidInput "
        "unless force=True");
  m.def(
      "read_mesh",
      [](const fs::path& path) {
        Mesh mesh;
        {
          py::gil_scoped_release release;
          mesh = stream::read_mesh(path);
        }
        return python::mesh_tuple(mesh);
      },
      py::arg("path"), "Reads a .ply, .obj or .stl mesh: (vertices float32 n x 3, faces uint32 m x 3)");
  m.def(
      "write_mesh",
      [](const fs::path& path, const py::array& vertices, const py::array& faces) {
        const Mesh mesh = python::mesh_from_arrays(vertices, faces);
        py::gil_scoped_release release;
        stream::write_mesh(path, mesh);
      },
      py::arg("path"), py::arg("vertices"), py::arg("faces"), "Writes a mesh; the format from the extension");
  m.def(
      "find_template", [] { return pipeline::find_template().mesh; },
      "The template mesh the operations use when none is given");
}
