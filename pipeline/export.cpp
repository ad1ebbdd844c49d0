// The `export` operations (pipeline/export.h).
#include "pipeline/export.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "core/errors.h"
#include "pipeline/bank_contents.h"
#include "pipeline/detail/subject_frames.h"
#include "pipeline/displacement.h"
#include "pipeline/operation_options.h"
#include "pipeline/summary.h"
#include "pipeline/template_files.h"
#include "store/bank.h"
#include "stream/exr_image.h"
#include "stream/landmarks.h"
#include "stream/mesh_writer.h"
#include "stream/png_writer.h"

namespace skinbank::pipeline {
namespace {

namespace fs = std::filesystem;

// The files an export reads (the bank, its shards, the template OBJ), which no output may replace.
stream::InputFiles export_inputs(const fs::path& bank, const fs::path& template_obj = {}) {
  stream::InputFiles inputs;
  add_read_files(inputs, bank, "bank");
  if (!template_obj.empty()) inputs.add(template_obj, "template");
  return inputs;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// v with `precision` significant digits (iostream's default notation).
std::string number_text(double v, int precision) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

void write_text_file(const fs::path& path, const std::string& text) {
  const fs::path partial = path.string() + ".partial";
  {
    std::ofstream out(partial, std::ios::binary);
    out << text;
    if (!out.flush()) throw FormatError(path.string(), "write failed");
  }
  fs::rename(partial, path);
}

}  // namespace

BaseFrame parse_base_frame(const std::string& text) {
  if (text == "normalized") return BaseFrame::Normalized;
  if (text == "scan") return BaseFrame::Scan;
  throw InvalidInput("`frame` must be normalized or scan, not '" + text + "'");
}

MeshFormat parse_mesh_format(const std::string& text) {
  if (text == "ply") return MeshFormat::Ply;
  if (text == "obj") return MeshFormat::Obj;
  throw InvalidInput("`format` must be ply or obj, not '" + text + "'");
}

namespace {

//! The Loop levels of the subjects' base models: one for all (subjects whose base models went through
//! other Loop steps do not share a connectivity).
std::uint32_t export_levels(const store::Bank& bank, const std::vector<std::string>& ids) {
  const std::uint32_t levels = bank.info(ids.front()).base_loop_levels;
  for (const std::string& id : ids)
    if (bank.info(id).base_loop_levels != levels)
      throw InvalidInput("subjects '" + ids.front() + "' and '" + id +
                         "' have base models of different Loop levels; export them with separate `subjects`");
  return levels;
}

//! Writes subject id's base model (and its landmarks) into the folder; returns its index entry, and
//! its index.csv row in `csv`. `faces`: the connectivity of the subjects before (empty for the first).
nlohmann::json export_base(const store::Bank& bank, const std::string& bank_name, const ExportBasesOptions& o,
                           const store::TemplateRecord& tmpl, const std::string& id, std::vector<Tri>& faces,
                           std::string& csv) {
  const std::string extension = o.format == MeshFormat::Ply ? ".ply" : ".obj";
  store::SubjectReader reader = bank.open_subject(id);
  const store::SubjectInfo& info = reader.info();
  if (faces.empty())
    faces = reader.base_faces();
  else if (reader.base_faces() != faces)
    throw StoreError(bank_name + ": subject '" + id + "' has base faces unlike the others' (damaged bank)");
  Mesh mesh{reader.base_vertices(), faces};
  if (o.frame == BaseFrame::Normalized) {
    const SimilarityTransform to_normalized = to_transform(info.to_scan).inverse();
    for (Vec3f& p : mesh.vertices) p = Vec3f(to_normalized.apply(Vec3d(p)));
  }
  const std::string file = id + extension;
  stream::write_mesh(o.output / file, mesh);
  // The template's feature points are template vertices, which keep their index through Loop steps.
  std::vector<stream::NamedPoint> landmarks;
  nlohmann::json lm = nlohmann::json::object();
  for (std::size_t k = 0; k < tmpl.landmark_names.size(); ++k) {
    const Vec3f& p = mesh.vertices.at(tmpl.landmark_vertices[k]);
    landmarks.push_back({tmpl.landmark_names[k], p});
    lm[tmpl.landmark_names[k]] = {p.x, p.y, p.z};
  }
  const std::string landmarks_file = id + "_landmarks.csv";
  if (!landmarks.empty()) stream::write_landmarks_csv(o.output / landmarks_file, landmarks);
  std::string units;
  const auto params = nlohmann::json::parse(info.parameters_json, nullptr, false);
  if (params.is_object() && params.contains("units") && params["units"].is_string()) units = params["units"];
  nlohmann::json e;
  e["id"] = id;
  e["file"] = file;
  e["source_file"] = info.source_file;
  e["source_hash"] = info.source_hash;
  e["units"] = units.empty() ? nlohmann::json() : nlohmann::json(units);
  e["fit_rms"] = info.fit_rms;
  e["fit_max"] = info.fit_max;
  e["vertices"] = mesh.vertices.size();
  e["scan_vertices"] = info.vertex_count;
  e["scan_triangles"] = info.triangle_count;
  e["mapped"] = info.mapped_count;
  e["landmarks_file"] = landmarks.empty() ? nlohmann::json() : nlohmann::json(landmarks_file);
  e["landmarks"] = lm;
  csv += csv_field(id) + "," + csv_field(file) + "," + csv_field(info.source_file) + "," + info.source_hash +
         "," + csv_field(units) + "," + number_text(info.fit_rms, 9) + "," + number_text(info.fit_max, 9) +
         "," + std::to_string(mesh.vertices.size()) + "," + std::to_string(info.vertex_count) + "," +
         std::to_string(info.triangle_count) + "," + std::to_string(info.mapped_count) + "," +
         (landmarks.empty() ? "" : csv_field(landmarks_file)) + "\n";
  return e;
}

}  // namespace

ExportBasesResult export_bases(const ExportBasesOptions& o, Progress& progress) {
  export_bases_options().validate(o);
  const std::string bank_name = o.bank.string();
  const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
  std::vector<std::string> ids = o.subjects;
  if (ids.empty()) ids = bank.list();
  if (ids.empty()) throw InvalidInput(bank_name + ": the bank holds no subjects");
  for (const std::string& id : ids)
    if (!bank.contains(id)) throw InvalidInput(bank_name + ": no subject '" + id + "'");
  const fs::path& dir = o.output;
  const std::string extension = o.format == MeshFormat::Ply ? ".ply" : ".obj";
  // Every file this export writes is checked before any is written: none may be an input (the bank
  // can be named index.json, an id's landmarks file, ...).
  const stream::InputFiles inputs = export_inputs(o.bank);
  for (const std::string& id : ids) {
    inputs.check_output(dir / (id + extension), "`output`");
    inputs.check_output(dir / (id + "_landmarks.csv"), "`output`");
  }
  inputs.check_output(dir / "index.json", "`output`");
  inputs.check_output(dir / "index.csv", "`output`");
  fs::create_directories(dir);
  const store::TemplateRecord tmpl = bank.read_template();
  const std::uint32_t levels = export_levels(bank, ids);
  std::vector<Tri> faces;
  nlohmann::json doc;
  doc["bank"] = o.bank.filename().string();
  doc["frame"] =
      o.frame == BaseFrame::Normalized ? "the template's normalized frame" : "each scan's own frame";
  doc["connectivity"] =
      "the template after " + std::to_string(levels) + " Loop steps; the same faces in every file";
  doc["fit_quality"] =
      "fit_rms and fit_max: base-to-scan distances relative to the scan's bounding-box diagonal";
  doc["landmarks"] = "the template's feature points on each base model, in the exported frame";
  doc["subjects"] = nlohmann::json::array();
  // index.json is written as the subjects are exported, each entry where the document's dump would
  // put it (the last key, two levels down): a bank of many subjects is never held as one document.
  constexpr auto replace = nlohmann::json::error_handler_t::replace;
  const std::string text = doc.dump(2, ' ', false, replace), empty = "\"subjects\": []";
  const std::size_t at = text.rfind(empty);
  const fs::path index_path = dir / "index.json", partial = index_path.string() + ".partial";
  std::ofstream index(partial, std::ios::binary);
  index << text.substr(0, at) << "\"subjects\": [\n";
  std::string csv =
      "id,file,source_file,source_hash,units,fit_rms,fit_max,vertices,scan_vertices,"
      "scan_triangles,mapped,landmarks_file\n";
  progress.set_label("exporting base models", ids.size());
  try {
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const std::string entry =
          export_base(bank, bank_name, o, tmpl, ids[k], faces, csv).dump(2, ' ', false, replace);
      index << (k ? ",\n    " : "    ");
      for (const char c : entry) index << c << (c == '\n' ? "    " : "");
      progress.advance(1);
    }
    index << "\n  ]" << text.substr(at + empty.size()) << "\n";
    if (!index.flush()) throw FormatError(index_path.string(), "write failed");
    index.close();
    fs::rename(partial, index_path);
  } catch (...) {
    std::error_code ec;
    fs::remove(partial, ec);
    throw;
  }
  write_text_file(dir / "index.csv", csv);
  return {ids, faces.size()};
}

namespace {

//! The files a displacement map export writes, every one checked against its inputs before anything
//! is read: the map, its sidecar (named after the whole map name, so that a.png and a.exr each have
//! their own) and the normal map when asked for.
struct MapFiles {
  fs::path map, sidecar, template_obj;
  bool exr = false;
  bool normals = false;
};

MapFiles check_map_files(const DisplacementMapOptions& o) {
  if (o.subject.empty())
    throw OptionError("subject", "the displacement map needs the subject whose skin it bakes");
  if (o.size == 0) throw OptionError("displacement_map", "no size given");
  displacement_map_options().validate(o);
  MapFiles f;
  f.map = o.output;
  f.exr = f.map.extension() == ".exr";
  if (f.map.extension() != ".png" && !f.exr)
    throw InvalidInput(f.map.string() + ": a displacement map is written as .png (16-bit) or .exr (float)");
  f.template_obj = o.template_obj.empty() ? find_template().mesh : o.template_obj;
  f.sidecar = f.map.string() + ".json";
  const stream::InputFiles inputs = export_inputs(o.bank, f.template_obj);
  inputs.check_output(f.map, "`output`");
  inputs.check_output(f.sidecar, "`output`");
  f.normals = !o.normal_map.empty();
  if (f.normals) {
    if (o.normal_map.extension() != ".png")
      throw InvalidInput(o.normal_map.string() + ": a normal map is written as .png");
    inputs.check_output(o.normal_map, "`normal_map`");
    if (stream::InputFiles({{f.map, "map"}, {f.sidecar, "sidecar"}}).overwritten_by(o.normal_map))
      throw InvalidInput(o.normal_map.string() + ": the normal map needs a name of its own");
  }
  return f;
}

//! What the sidecar says of the map: whose skin, how to decode a value, what surface and texture
//! coordinates it is on. Also written into the image's own text chunk.
nlohmann::json map_description(const DisplacementMapOptions& o, const MapFiles& f,
                               const store::SubjectInfo& info, const DisplacementMap& map,
                               const QuantizedMap& q) {
  nlohmann::json j;
  j["subject"] = o.subject;
  j["source_file"] = info.source_file;
  j["size"] = q.size;
  if (!f.exr) {
    j["offset"] = q.offset;
    j["scale"] = q.scale;
  }
  j["decode"] =
      f.exr ? "d = value (float channel Y)" : "d = offset + scale * value (value: the 16-bit sample)";
  j["d_min"] = q.min;
  j["d_max"] = q.max;
  j["units"] = "the subject's scan units";
  j["surface"] = "the subject's base model after " + std::to_string(info.domain_levels) +
                 " further Loop steps (the bank's domain); d along its interpolated vertex normal";
  j["texture_coordinates"] = "the template's vt (" + f.template_obj.filename().string() +
                             "), carried linearly through the Loop steps; v up, image row 0 at v = 1";
  j["covered_texels"] = map.covered;
  j["padded_texels"] = map.padded;
  j["empty_texels_hold"] = "d = 0";
  j["overlaps"] = "where the scan folds over the base, a texel keeps the largest d";
  return j;
}

//! The map as a 16-bit PNG (quantized) or a float EXR, with a one-line description and the sidecar's
//! JSON in its text chunks.
void write_map_image(const DisplacementMapOptions& o, const MapFiles& f, const DisplacementMap& map,
                     const QuantizedMap& q, const nlohmann::json& description) {
  char line[256];
  if (f.exr)
    std::snprintf(line, sizeof line,
                  "skinbank displacement map of subject %s: d = value of channel Y (scan units)",
                  o.subject.c_str());
  else
    std::snprintf(line, sizeof line,
                  "skinbank displacement map of subject %s: d = %.9g + %.9g * value (scan units)",
                  o.subject.c_str(), q.offset, q.scale);
  const std::vector<stream::PngText> texts = {
      {"Description", line},
      {"skinbank", description.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)}};
  if (f.exr) {
    // Full precision; texels without a value hold 0, as in the PNG.
    std::vector<float> values(map.d);
    for (float& v : values)
      if (std::isnan(v)) v = 0;
    stream::write_exr_float(f.map, map.size, map.size, values, texts);
  } else {
    stream::write_png_gray16(f.map, q.size, q.size, q.values, texts);
  }
}

//! The tangent-space normals as 8-bit RGB (alpha opaque): each component c in [-1, 1] as (c + 1) / 2.
void write_normal_map(const fs::path& path, const DisplacementMap& map) {
  std::vector<std::uint8_t> rgba(map.normals.size() * 4);
  for (std::size_t k = 0; k < map.normals.size(); ++k) {
    for (int c = 0; c < 3; ++c)
      rgba[4 * k + c] =
          std::uint8_t(std::lround(std::clamp((map.normals[k][c] + 1.f) * 0.5f, 0.f, 1.f) * 255.f));
    rgba[4 * k + 3] = 255;
  }
  stream::write_png(path, map.size, map.size, rgba);
}

}  // namespace

DisplacementMapResult export_displacement_map(const DisplacementMapOptions& o, Progress& progress) {
  const MapFiles files = check_map_files(o);
  const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
  const store::TemplateRecord tmpl = bank.read_template();
  const std::vector<TexCoord> template_uv = bank_template_texcoords(tmpl, files.template_obj);
  progress.set_label("reading the skin");
  const SkinTexture skin = read_skin_texture(bank, o.subject, template_uv);
  progress.set_label("baking");
  const DisplacementMap map = bake_displacement(bank, o.subject, skin, o.size, o.padding, files.normals);
  const QuantizedMap q = quantize(map);
  const nlohmann::json description = map_description(o, files, bank.info(o.subject), map, q);
  write_map_image(o, files, map, q, description);
  if (files.normals) write_normal_map(o.normal_map, map);
  write_text_file(files.sidecar,
                  description.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  DisplacementMapResult r;
  r.size = q.size;
  r.exr = files.exr;
  r.covered = map.covered;
  r.sidecar = files.sidecar;
  r.offset = q.offset;
  r.scale = q.scale;
  r.min = q.min;
  r.max = q.max;
  return r;
}

namespace {
std::string frame_name(const ExportBasesOptions& o) {
  return o.frame == BaseFrame::Scan ? "scan" : "normalized";
}
}  // namespace

nlohmann::json export_bases_json(const ExportBasesOptions& o, const ExportBasesResult& r) {
  return {{"output", o.output.string()},
          {"subjects", r.subjects},
          {"triangle_count", r.triangles},
          {"frame", frame_name(o)},
          {"format", o.format == MeshFormat::Obj ? "obj" : "ply"},
          {"index", {(o.output / "index.csv").string(), (o.output / "index.json").string()}}};
}

std::string export_bases_line(const ExportBasesOptions& o, const ExportBasesResult& r) {
  return "wrote " + std::to_string(r.subjects.size()) + " base models (" + std::to_string(r.triangles) +
         " triangles each, " + frame_name(o) + " frame) and index.csv, index.json to " + o.output.string();
}

nlohmann::json displacement_map_json(const DisplacementMapOptions& o, const DisplacementMapResult& r) {
  const std::string normal_map = o.normal_map.string();
  nlohmann::json j{
      {"output", o.output.string()}, {"subject", o.subject},          {"size", r.size}, {"float", r.exr},
      {"covered_texels", r.covered}, {"sidecar", r.sidecar.string()}, {"d_min", r.min}, {"d_max", r.max}};
  if (!r.exr) j.update({{"offset", r.offset}, {"scale", r.scale}});
  j["normal_map"] = normal_map.empty() ? nlohmann::json() : nlohmann::json(normal_map);
  return j;
}

std::vector<std::string> displacement_map_lines(const DisplacementMapOptions& o,
                                                const DisplacementMapResult& r) {
  std::vector<std::string> lines;
  if (!o.normal_map.empty())
    lines.push_back("wrote " + o.normal_map.string() +
                    " (tangent-space normal map, OpenGL convention: +x along u, +y along v)");
  lines.push_back("wrote " + o.output.string() + " (" + std::to_string(r.size) + "x" +
                  std::to_string(r.size) + (r.exr ? ", float; " : ", 16-bit; ") + std::to_string(r.covered) +
                  " texels covered) and " + r.sidecar.string());
  if (!r.exr)
    lines.push_back("d = " + format_number(r.offset, 9) + " + " + format_number(r.scale, 9) +
                    " * value; d in [" + format_number(r.min, 6) + ", " + format_number(r.max, 6) +
                    "] scan units");
  return lines;
}

}  // namespace skinbank::pipeline
