// The companion module _skinbank_heavy: the operations whose libraries are heavy to load (print links
// OpenVDB, export OpenEXR), imported by `skinbank` when one of them is first called, so that
// `import skinbank` loads neither. It raises the exceptions `skinbank` defines.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <string>

#include "pipeline/export.h"
#include "pipeline/operation_options.h"
#include "pipeline/print.h"
#include "python/errors.h"
#include "python/keywords.h"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace skinbank::python {
namespace {

py::dict print_mesh(const fs::path& input, const fs::path& output, const py::kwargs& options) {
  pipeline::PrintJobOptions o;
  o.input = input;
  o.output = output;
  apply_keywords(pipeline::print_options(), o, options, "print_mesh");
  pipeline::PrintJobResult r;
  {
    py::gil_scoped_release release;
    pipeline::PrintJob job(o);
    r = job.run();
  }
  py::dict d;
  d["triangles"] = r.result.mesh.faces.size();
  d["vertices"] = r.result.mesh.vertices.size();
  d["voxel_mm"] = r.result.voxel_mm;
  d["shells_removed"] = r.result.shells_removed;
  d["seconds"] = r.seconds;
  if (r.check) {
    d["closed_manifold"] = r.check->closed_manifold();
    d["self_intersections"] = r.check->self_intersections;
    d["volume_mm3"] = r.check->volume;
    d["parts"] = r.parts;
    d["cavities"] = r.cavities;
  }
  return d;
}

py::dict export_bases(const fs::path& bank, const fs::path& output, const py::kwargs& options) {
  pipeline::ExportBasesOptions o;
  o.bank = bank;
  o.output = output;
  apply_keywords(pipeline::export_bases_options(), o, options, "export_bases");
  pipeline::ExportBasesResult r;
  {
    py::gil_scoped_release release;
    r = pipeline::export_bases(o);
  }
  py::dict d;
  d["subjects"] = r.subjects;
  d["triangle_count"] = r.triangles;
  return d;
}

py::dict export_displacement_map(const fs::path& bank, const fs::path& output, const std::string& subject,
                                 std::uint32_t size, const py::kwargs& options) {
  pipeline::DisplacementMapOptions o;
  o.bank = bank;
  o.output = output;
  const auto& table = pipeline::displacement_map_options();
  table.set_value(o, "subject", subject);
  table.set_value(o, "displacement_map", std::int64_t(size));
  apply_keywords(table, o, options, "export_displacement_map", {"subject", "displacement_map"});
  pipeline::DisplacementMapResult r;
  {
    py::gil_scoped_release release;
    r = pipeline::export_displacement_map(o);
  }
  py::dict d;
  d["size"] = r.size;
  d["float"] = r.exr;
  d["covered_texels"] = r.covered;
  d["sidecar"] = r.sidecar;
  d["d_min"] = r.min;
  d["d_max"] = r.max;
  if (!r.exr) {
    d["offset"] = r.offset;
    d["scale"] = r.scale;
  }
  return d;
}

}  // namespace
}  // namespace skinbank::python

PYBIND11_MODULE(_skinbank_heavy, m) {
  using namespace skinbank;
  m.doc() = "skinbank's print and export operations (OpenVDB, OpenEXR); use them through the module skinbank";
  python::raise_errors_of_skinbank();
  m.def(
      "print_mesh", &python::print_mesh, py::arg("input"), py::arg("output"),
      python::keyword_doc("Makes a closed, checked mesh for 3D printing, in millimetres, as `skinbank print` "
                          "does: input a mesh file, or a bank with skin= (and shape=, exaggerate=). Lengths "
                          "are text with a unit ('60mm', '6cm'; a bare number is mm). Returns the counts and "
                          "the printability check",
                          pipeline::print_options())
          .c_str());
  m.def("export_bases", &python::export_bases, py::arg("bank"), py::arg("output"),
        "Bank.export_bases(output, **options) for the bank at `bank`");
  m.def("export_displacement_map", &python::export_displacement_map, py::arg("bank"), py::arg("output"),
        py::arg("subject"), py::arg("size"),
        "Bank.export_displacement_map(output, subject, size, **options) for the bank at `bank`");
}
