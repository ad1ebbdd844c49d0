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

#include "core/errors.h"
#include "pipeline/add.h"
#include "pipeline/bank_contents.h"
#include "pipeline/fit.h"
#include "pipeline/landmark_export.h"
#include "pipeline/operation_options.h"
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

// A keyword's value as the option it sets is typed; a value of another Python type is refused naming
// the option (bool is not taken for a number, nor a number for a bool).
pipeline::OptionValue keyword_value(const pipeline::OptionSpec& spec, const py::handle& v) {
  const std::string type = py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>();
  const bool is_bool = py::isinstance<py::bool_>(v), is_int = py::isinstance<py::int_>(v) && !is_bool;
  const auto refuse = [&](const char* expected) -> pipeline::OptionValue {
    throw pipeline::OptionError(spec.name, std::string("must be ") + expected + ", not " + type);
  };
  switch (spec.kind) {
    case pipeline::OptionKind::Flag:
      return is_bool ? pipeline::OptionValue(v.cast<bool>()) : refuse("True or False");
    case pipeline::OptionKind::Integer:
      if (!is_int) return refuse("an int");
      try {
        return v.cast<std::int64_t>();
      } catch (const py::cast_error&) {
        return refuse("an int of at most 64 bits");
      }
    case pipeline::OptionKind::Real:
      if (is_int) return double(v.cast<py::int_>().cast<double>());
      return py::isinstance<py::float_>(v) ? pipeline::OptionValue(v.cast<double>()) : refuse("a number");
    case pipeline::OptionKind::Path:
      if (py::isinstance(v, py::module_::import("os").attr("PathLike")))
        return py::str(py::module_::import("os").attr("fspath")(v)).cast<std::string>();
      return py::isinstance<py::str>(v) ? pipeline::OptionValue(v.cast<std::string>())
                                        : refuse("a str or a path");
    case pipeline::OptionKind::List:
      if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
        std::string joined;
        for (const py::handle item : v) {
          if (!py::isinstance<py::str>(item)) return refuse("a str or a list of str");
          joined += (joined.empty() ? "" : ",") + item.cast<std::string>();
        }
        return joined;
      }
      return py::isinstance<py::str>(v) ? pipeline::OptionValue(v.cast<std::string>())
                                        : refuse("a str or a list of str");
    default:
      if (py::isinstance<py::dict>(v)) {  // region=weight pairs; repr keeps every digit of a float
        std::string joined;
        for (const auto& [key, value] : v.cast<py::dict>())
          joined += (joined.empty() ? "" : ",") + py::str(key).cast<std::string>() + "=" +
                    py::repr(value).cast<std::string>();
        return joined;
      }
      return py::isinstance<py::str>(v) ? pipeline::OptionValue(v.cast<std::string>()) : refuse("a str");
  }
}

// Keyword arguments applied through an operation's option table, checked as the command line checks
// its flags. None leaves an option at its default. \throw InvalidInput naming an unknown keyword.
template <class O>
void apply_keywords(const pipeline::OptionTable<O>& table, O& o, const py::kwargs& keywords,
                    const std::string& operation) {
  for (const auto& [key, value] : keywords) {
    const std::string name = py::cast<std::string>(key);
    const pipeline::Option<O>* opt = table.find(name);
    if (!opt || !(opt->spec.uses & pipeline::kPython) || name.find('-') != std::string::npos) {
      const std::string near = pipeline::nearest_name(name, table.names(pipeline::kPython));
      throw InvalidInput(operation + ": unknown option '" + name + "'" +
                         (near.empty() ? "" : " (did you mean '" + near + "'?)"));
    }
    if (value.is_none()) continue;
    opt->set(o, pipeline::check_option(opt->spec, keyword_value(opt->spec, value)));
  }
}

// The docstring of an operation: its summary, then one line per keyword from the option table.
template <class O>
std::string keyword_doc(const std::string& summary, const pipeline::OptionTable<O>& table) {
  std::string doc = summary + "\n\nKeyword options:\n";
  for (const pipeline::Option<O>& opt : table.options) {
    if (!(opt.spec.uses & pipeline::kPython)) continue;
    doc += "  " + opt.spec.name + " (" + pipeline::option_kind_name(opt.spec.kind);
    if (const std::string range = pipeline::option_range_text(opt.spec); !range.empty()) doc += ", " + range;
    doc += "): " + pipeline::option_help(opt.spec, table.default_value(opt)) + "\n";
  }
  return doc;
}

py::object json_to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(
      j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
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

  py::tuple reconstitute(const std::string& skin, const py::kwargs& options) const {
    pipeline::ReconstituteOptions o;
    o.bank = path_;
    pipeline::reconstitute_options().set_value(o, "skin", skin);
    apply_keywords(pipeline::reconstitute_options(), o, options, "reconstitute");
    Mesh m;
    {
      py::gil_scoped_release release;
      pipeline::reconstitute_to_mesh(o, m);
    }
    return mesh_tuple(m);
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

py::tuple fit(const fs::path& scan, const py::kwargs& options) {
  // The template is the only option of `add` that a fit also takes.
  pipeline::AddOptions templates;
  pipeline::FitScanOptions o;
  py::kwargs fitting;
  for (const auto& [key, value] : options) {
    const std::string name = key.cast<std::string>();
    if (name == "template" || name == "template_landmarks") {
      py::kwargs one;
      one[key] = value;
      apply_keywords(pipeline::add_options(), templates, one, "fit");
    } else {
      fitting[key] = value;
    }
  }
  apply_keywords(pipeline::fit_options(), o.fit, fitting, "fit");
  o.fit.scan = scan;
  o.template_files = pipeline::find_template(templates.template_mesh, templates.template_landmarks);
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
          "reconstitute", &Bank::reconstitute, py::arg("skin"),
          python::keyword_doc(
              "A skin on a base model (the skin's own, or subject `shape`'s), optionally exaggerated against "
              "the center face: (vertices, faces), the same as `skinbank reconstitute` writes",
              pipeline::reconstitute_options())
              .c_str())
      .def("add", &Bank::add, py::arg("scan"),
           python::keyword_doc("Fits the scan, captures its skin and stores it (the bank is created when "
                               "missing). Returns the subject's info",
                               pipeline::add_options())
               .c_str())
      .def("landmarks", &Bank::landmarks, py::arg("id"), py::arg("frame") = "scan",
           "The landmarks the subject was fitted with, {name: (x, y, z)}, in its scan frame or the "
           "template's normalized frame (frame='normalized')")
      .def("report", &Bank::report, py::arg("output"), py::arg("build_log") = py::none(),
           py::arg("thumbnail") = 240, py::arg("thumbnails") = true,
           "Writes the HTML page `skinbank report` writes (pictures in <name>_files/ beside it); build_log: "
           "a build's JSON summary, whose refused rows it lists. Returns the counts");

  m.def("fit", &python::fit, py::arg("scan"),
        python::keyword_doc("Fits the template to a scan: the base model (vertices, faces). A fit that fails "
                            "its quality check raises InvalidInput unless force=True. Also template= and "
                            "template_landmarks= as add takes them",
                            pipeline::fit_options())
            .c_str());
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
