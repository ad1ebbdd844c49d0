// What a print reports (pipeline/print_report.h).
#include "pipeline/print_report.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "core/errors.h"
#include "pipeline/bank_contents.h"

namespace skinbank::pipeline {
namespace {

std::string format_printf(const char* format, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

std::vector<std::string> check_lines(const PrintJobResult& out) {
  const print::PrintCheck& c = *out.check;
  std::vector<std::string> lines = {
      format_printf("size %.2f x %.2f x %.2f mm", c.bounds.hi.x - c.bounds.lo.x,
                    c.bounds.hi.y - c.bounds.lo.y, c.bounds.hi.z - c.bounds.lo.z),
      format_printf("volume %.1f mm^3 (%.2f cm^3), surface area %.1f mm^2", c.volume, c.volume / 1000.0,
                    c.area),
      format_printf("shells %.0f, boundary edges %.0f, non-manifold edges %.0f", double(c.shells),
                    double(c.boundary_edges), double(c.nonmanifold_edges)),
      format_printf("misoriented edges %.0f, self-intersecting pairs %.0f, degenerate triangles %.0f",
                    double(c.misoriented_edges), double(c.self_intersections),
                    double(c.degenerate_triangles))};
  if (out.shells.size() > 1) {
    std::string list;
    for (std::size_t k = 0; k < std::min<std::size_t>(out.shells.size(), 5); ++k)
      list += (k ? ", " : "") + format_printf("%.4g mm^3 (%.0f triangles)", out.shells[k].volume,
                                              double(out.shells[k].triangles));
    lines.push_back(format_printf("%.0f separate parts, %.0f enclosed cavities; shell volumes ",
                                  double(out.parts), double(out.cavities)) +
                    list + (out.shells.size() > 5 ? ", ..." : "") + " (negative: a cavity)");
  }
  return lines;
}

}  // namespace

std::vector<std::string> print_estimate_lines(const PrintJob& job) {
  const print::MemoryEstimate& e = job.estimate();
  return {format_printf("input: %.0f vertices held, %.0f triangle records streamed, scale %.6g mm per unit",
                        double(job.vertices()), double(job.face_records()), job.factor()),
          format_printf("voxel %.4g mm, estimated %.0f active voxels, %.2f GiB", e.voxel_mm, e.voxels,
                        e.bytes / double(1ull << 30))};
}

std::vector<std::string> print_result_lines(const PrintJobOptions& o, const PrintJobResult& out) {
  const print::PrintResult& r = out.result;
  std::vector<std::string> lines;
  if (r.islands_removed > 0)
    lines.push_back(
        format_printf("dropped %.0f footprint columns of small islands", double(r.islands_removed)));
  if (r.shells_removed > 0)
    lines.push_back(
        format_printf("removed %.0f small shells (%.0f triangles, %.3g mm^3 in all): below "
                      "`min_shell` of the largest shell's volume",
                      double(r.shells_removed), double(r.shell_triangles_removed), r.shell_volume_removed));
  if (r.holes_filled > 0)
    lines.push_back(format_printf("closed %.0f footprint columns of holes", double(r.holes_filled)));
  const double meshed = double(out.decimation ? out.decimation->triangles_before : r.mesh.faces.size());
  if (r.distance_triangles > 0)
    lines.push_back(format_printf("distances from %.0f triangles of the surface simplified within %.2g mm",
                                  double(r.distance_triangles), r.distance_bound_mm));
  lines.push_back(
      format_printf("meshed %.0f active voxels into %.0f triangles", double(r.active_voxels), meshed));
  if (const auto& d = out.decimation)
    lines.push_back(format_printf("decimated to %.0f triangles within %.3g mm: ", double(d->triangles_after),
                                  d->tolerance_mm) +
                    format_printf("measured deviation max %.4f mm, mean %.4f mm", d->max_deviation_mm,
                                  d->mean_deviation_mm));
  if (o.height_mm)
    lines.push_back(format_printf("height %.3f mm as meshed, scaled by %.6f to %.3f mm", out.meshed_height_mm,
                                  out.height_factor, *o.height_mm));
  lines.push_back("wrote " + o.output.string() + (out.coloured ? " with the input's vertex colours" : "") +
                  format_printf(" (%.1f s)", out.seconds));
  if (out.check)
    for (std::string& line : check_lines(out)) lines.push_back(std::move(line));
  return lines;
}

nlohmann::json print_json(const PrintJobOptions& o, const PrintJob& job, const PrintJobResult& out) {
  const print::MemoryEstimate& e = job.estimate();
  const print::PrintResult& r = out.result;
  nlohmann::json j{{"input", o.input.string()},
                   {"output", o.output.string()},
                   {"vertex_count", job.vertices()},
                   {"face_records", job.face_records()},
                   {"scale_mm_per_unit", job.factor()},
                   {"voxel_mm", e.voxel_mm},
                   {"estimated_voxels", e.voxels},
                   {"estimated_bytes", e.bytes},
                   {"islands_removed", r.islands_removed},
                   {"shells_removed", r.shells_removed},
                   {"holes_filled", r.holes_filled},
                   {"active_voxels", r.active_voxels},
                   {"distance_triangles", r.distance_triangles},
                   {"distance_bound_mm", r.distance_bound_mm},
                   {"triangle_count", r.mesh.faces.size()},
                   {"coloured", out.coloured},
                   {"seconds", out.seconds}};
  if (const auto& d = out.decimation)
    j["decimation"] = {
        {"triangles_before", d->triangles_before}, {"triangles_after", d->triangles_after},
        {"tolerance_mm", d->tolerance_mm},         {"simplifier_bound_mm", d->bound_mm},
        {"max_deviation_mm", d->max_deviation_mm}, {"mean_deviation_mm", d->mean_deviation_mm}};
  else
    j["decimation"] = nullptr;
  if (o.height_mm) {
    j["meshed_height_mm"] = out.meshed_height_mm;
    j["height_factor"] = out.height_factor;
  }
  if (!out.check) return j;
  const print::PrintCheck& c = *out.check;
  j["check"] = {
      {"size_mm",
       {c.bounds.hi.x - c.bounds.lo.x, c.bounds.hi.y - c.bounds.lo.y, c.bounds.hi.z - c.bounds.lo.z}},
      {"volume_mm3", c.volume},
      {"area_mm2", c.area},
      {"shells", c.shells},
      {"parts", out.parts},
      {"cavities", out.cavities},
      {"boundary_edges", c.boundary_edges},
      {"nonmanifold_edges", c.nonmanifold_edges},
      {"misoriented_edges", c.misoriented_edges},
      {"self_intersecting_pairs", c.self_intersections},
      {"degenerate_triangles", c.degenerate_triangles},
      {"printable", c.printable()}};
  return j;
}

std::string print_refusal(const PrintJobResult& out, bool allow_parts) {
  if (!out.check) return "";
  if (!out.check->printable())
    return "the result failed the printability check (see above); it was written anyway";
  if (out.parts > 1 && !allow_parts)
    return format_printf(
        "the result has %.0f separate parts (see above; `allow_shells` accepts them, a larger `min_shell` "
        "removes small ones); it was written anyway",
        double(out.parts));
  return "";
}

std::string print_passed_line(const PrintJobResult& out) {
  if (out.parts > 1)
    return "check passed: closed, consistently oriented, no self-intersections (several parts allowed)";
  if (out.cavities > 0)
    return format_printf(
        "check passed: one closed part, hollow (%.0f enclosed cavities), consistently oriented, no "
        "self-intersections",
        double(out.cavities));
  return "check passed: one closed shell, consistently oriented, no self-intersections";
}

PrintAllResult print_all(const PrintAllOptions& o,
                         const std::function<void(const PrintJobOptions&)>& print_one,
                         const std::function<void(const std::string&)>& say) {
  std::vector<std::string> ids = o.subjects;
  if (ids.empty()) ids = list_subjects(o.job.input);
  if (ids.empty()) throw InvalidInput(o.job.input.string() + ": the bank holds no subjects");
  const std::filesystem::path dir = o.job.output;
  std::filesystem::create_directories(dir);
  PrintAllResult result;
  result.subjects = ids.size();
  for (const std::string& id : ids) {
    PrintJobOptions one = o.job;
    one.skin = id;
    one.output = dir / (id + "." + o.format);
    say("subject " + id + " -> " + one.output.string());
    try {
      print_one(one);
    } catch (const Error& e) {
      ++result.failed;
      say("subject " + id + ": " + e.what());
    }
  }
  if (result.failed > 0)
    throw Error(std::to_string(result.failed) + " of " + std::to_string(ids.size()) +
                " subjects failed (see above)");
  return result;
}

}  // namespace skinbank::pipeline
