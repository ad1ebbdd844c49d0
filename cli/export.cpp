// skinbank export: datasets out of a bank.
//  - --bases -o DIR/: every subject's base model in the template's connectivity (the same faces for
//    all, ready for statistical shape models), in the template's normalized frame or the scan's, with
//    an index (CSV and JSON) of ids, sources, fit quality and landmarks.
//  - --subject ID --displacement-map N -o map.png: the subject's skin offsets baked into the template's
//    texture layout (compute/displacement_map.h), a 16-bit grayscale PNG whose text chunks and JSON
//    sidecar (map.json) give d = offset + scale * value, or (map.exr) an OpenEXR float channel of d.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/common.h"
#include "pipeline/displacement.h"
#include "pipeline/fit.h"
#include "pipeline/subject_frames.h"
#include "compute/core/errors.h"
#include "store/bank.h"
#include "stream/exr_image.h"
#include "stream/landmarks.h"
#include "stream/mesh_writer.h"
#include "stream/png_writer.h"

namespace skinbank::cli {
namespace {

namespace fs = std::filesystem;
using pipeline::bake_displacement;
using pipeline::bank_template_texcoords;
using pipeline::read_skin_texture;
using pipeline::SkinTexture;
using pipeline::split_list;
using pipeline::to_transform;

struct ExportArgs {
  std::string bank;
  std::string output;
  bool bases = false;
  std::string frame = "normalized";
  std::string subjects;  // comma-separated; empty = all
  std::string format = "ply";
  std::string subject;
  std::uint32_t displacement_map = 0;
  std::uint32_t padding = 4;
  fs::path template_obj;
  std::string normal_map;  // --normal-map FILE.png
  int threads = 0;
};

// Refuses an output that is an input (the bank).
void refuse_input(const fs::path& output, const fs::path& bank) {
  std::error_code ec;
  if (fs::exists(output, ec) && fs::equivalent(output, bank, ec))
    throw InvalidInput(output.string() + " is the bank itself; choose another output");
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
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

void export_bases(const ExportArgs& a) {
  if (a.frame != "normalized" && a.frame != "scan")
    throw InvalidInput("--frame must be normalized or scan, not '" + a.frame + "'");
  if (a.format != "ply" && a.format != "obj") throw InvalidInput("--format must be ply or obj, not '" + a.format + "'");
  const store::Bank bank = store::Bank::open(a.bank, store::OpenMode::ReadOnly);
  std::vector<std::string> ids = split_list(a.subjects);
  if (ids.empty()) ids = bank.list();
  if (ids.empty()) throw InvalidInput(a.bank + ": the bank holds no subjects");
  for (const std::string& id : ids)
    if (!bank.contains(id)) throw InvalidInput(a.bank + ": no subject '" + id + "'");
  const fs::path dir = a.output;
  fs::create_directories(dir);
  const store::TemplateRecord tmpl = bank.read_template();

  // One connectivity for all: subjects whose base models went through other Loop steps do not share it.
  const std::uint32_t levels = bank.info(ids.front()).base_loop_levels;
  for (const std::string& id : ids)
    if (bank.info(id).base_loop_levels != levels)
      throw InvalidInput("subjects '" + ids.front() + "' and '" + id +
                         "' have base models of different Loop levels; export them with separate --subjects");
  std::vector<Tri> faces;
  nlohmann::json index = nlohmann::json::array();
  std::string csv = "id,file,source_file,source_hash,units,fit_rms,fit_max,vertices,scan_vertices,"
                    "scan_triangles,mapped,landmarks_file\n";
  Progress progress("exporting base models", ids.size());
  for (const std::string& id : ids) {
    store::SubjectReader reader = bank.open_subject(id);
    const store::SubjectInfo& info = reader.info();
    if (faces.empty())
      faces = reader.base_faces();
    else if (reader.base_faces() != faces)
      throw StoreError(a.bank + ": subject '" + id + "' has base faces unlike the others' (damaged bank)");
    Mesh mesh{reader.base_vertices(), faces};
    if (a.frame == "normalized") {
      const SimilarityTransform to_normalized = to_transform(info.to_scan).inverse();
      for (Vec3f& p : mesh.vertices) p = Vec3f(to_normalized.apply(Vec3d(p)));
    }
    const std::string file = id + "." + a.format;
    refuse_input(dir / file, a.bank);
    stream::write_mesh(dir / file, mesh);
    // The template's feature points are template vertices, which keep their index through Loop steps.
    std::vector<stream::NamedPoint> landmarks;
    nlohmann::json lm = nlohmann::json::object();
    for (std::size_t k = 0; k < tmpl.landmark_names.size(); ++k) {
      const Vec3f& p = mesh.vertices.at(tmpl.landmark_vertices[k]);
      landmarks.push_back({tmpl.landmark_names[k], p});
      lm[tmpl.landmark_names[k]] = {p.x, p.y, p.z};
    }
    const std::string landmarks_file = id + "_landmarks.csv";
    if (!landmarks.empty()) stream::write_landmarks_csv(dir / landmarks_file, landmarks);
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
    index.push_back(e);
    csv += csv_field(id) + "," + csv_field(file) + "," + csv_field(info.source_file) + "," + info.source_hash + "," +
           csv_field(units) + "," + format_number(info.fit_rms, 9) + "," + format_number(info.fit_max, 9) + "," +
           std::to_string(mesh.vertices.size()) + "," + std::to_string(info.vertex_count) + "," +
           std::to_string(info.triangle_count) + "," + std::to_string(info.mapped_count) + "," +
           (landmarks.empty() ? "" : csv_field(landmarks_file)) + "\n";
    progress.advance(1);
  }
  nlohmann::json doc;
  doc["bank"] = fs::path(a.bank).filename().string();
  doc["frame"] = a.frame == "normalized" ? "the template's normalized frame" : "each scan's own frame";
  doc["connectivity"] = "the template after " + std::to_string(levels) + " Loop steps; the same faces in every file";
  doc["fit_quality"] = "fit_rms and fit_max: base-to-scan distances relative to the scan's bounding-box diagonal";
  doc["landmarks"] = "the template's feature points on each base model, in the exported frame";
  doc["subjects"] = index;
  write_text_file(dir / "index.json", doc.dump(2) + "\n");
  write_text_file(dir / "index.csv", csv);
  say("wrote " + std::to_string(ids.size()) + " base models (" + std::to_string(faces.size()) +
      " triangles each, " + a.frame + " frame) and index.csv, index.json to " + dir.string());
}

void export_displacement_map(const ExportArgs& a) {
  if (a.subject.empty()) throw InvalidInput("--displacement-map needs --subject ID");
  const fs::path out = a.output;
  const bool exr = out.extension() == ".exr";
  if (out.extension() != ".png" && !exr)
    throw InvalidInput(out.string() + ": a displacement map is written as .png (16-bit) or .exr (float)");
  refuse_input(out, a.bank);
  if (!a.normal_map.empty()) {
    if (fs::path(a.normal_map).extension() != ".png") throw InvalidInput(a.normal_map + ": a normal map is written as .png");
    refuse_input(a.normal_map, a.bank);
    if (fs::path(a.normal_map) == out) throw InvalidInput(a.normal_map + ": the normal map needs a name of its own");
  }
  const store::Bank bank = store::Bank::open(a.bank, store::OpenMode::ReadOnly);
  const store::TemplateRecord tmpl = bank.read_template();
  const fs::path obj = a.template_obj.empty() ? pipeline::find_template().mesh : a.template_obj;
  const std::vector<TexCoord> template_uv = bank_template_texcoords(tmpl, obj);
  SkinTexture skin;
  {
    Progress p("reading the skin", 0);
    skin = read_skin_texture(bank, a.subject, template_uv);
  }
  DisplacementMap map;
  {
    Progress p("baking", 0);
    map = bake_displacement(bank, a.subject, skin, a.displacement_map, a.padding, !a.normal_map.empty());
  }
  const QuantizedMap q = quantize(map);
  const store::SubjectInfo info = bank.info(a.subject);
  nlohmann::json j;
  j["subject"] = a.subject;
  j["source_file"] = info.source_file;
  j["size"] = q.size;
  if (!exr) {
    j["offset"] = q.offset;
    j["scale"] = q.scale;
  }
  j["decode"] = exr ? "d = value (float channel Y)" : "d = offset + scale * value (value: the 16-bit sample)";
  j["d_min"] = q.min;
  j["d_max"] = q.max;
  j["units"] = "the subject's scan units";
  j["surface"] = "the subject's base model after " + std::to_string(info.domain_levels) +
                 " further Loop steps (the bank's domain); d along its interpolated vertex normal";
  j["texture_coordinates"] = "the template's vt (" + obj.filename().string() +
                             "), carried linearly through the Loop steps; v up, image row 0 at v = 1";
  j["covered_texels"] = map.covered;
  j["padded_texels"] = map.padded;
  j["empty_texels_hold"] = "d = 0";
  j["overlaps"] = "where the scan folds over the base, a texel keeps the largest d";
  char description[256];
  if (exr)
    std::snprintf(description, sizeof description,
                  "skinbank displacement map of subject %s: d = value of channel Y (scan units)", a.subject.c_str());
  else
    std::snprintf(description, sizeof description,
                  "skinbank displacement map of subject %s: d = %.9g + %.9g * value (scan units)", a.subject.c_str(),
                  q.offset, q.scale);
  const std::vector<stream::PngText> texts = {{"Description", description}, {"skinbank", j.dump()}};
  fs::path sidecar = out;
  sidecar.replace_extension(".json");
  refuse_input(sidecar, a.bank);
  if (exr) {
    // Full precision; texels without a value hold 0, as in the PNG.
    std::vector<float> values(map.d);
    for (float& v : values)
      if (std::isnan(v)) v = 0;
    stream::write_exr_float(out, map.size, map.size, values, texts);
  } else {
    stream::write_png_gray16(out, q.size, q.size, q.values, texts);
  }
  if (!a.normal_map.empty()) {
    // 8-bit RGB (alpha opaque): each component c in [-1, 1] as (c + 1) / 2.
    std::vector<std::uint8_t> rgba(map.normals.size() * 4);
    for (std::size_t k = 0; k < map.normals.size(); ++k) {
      for (int c = 0; c < 3; ++c)
        rgba[4 * k + c] = std::uint8_t(std::lround(std::clamp((map.normals[k][c] + 1.f) * 0.5f, 0.f, 1.f) * 255.f));
      rgba[4 * k + 3] = 255;
    }
    stream::write_png(a.normal_map, map.size, map.size, rgba);
    say("wrote " + a.normal_map + " (tangent-space normal map, OpenGL convention: +x along u, +y along v)");
  }
  write_text_file(sidecar, j.dump(2) + "\n");
  say("wrote " + out.string() + " (" + std::to_string(q.size) + "x" + std::to_string(q.size) + (exr ? ", float; " : ", 16-bit; ") +
      std::to_string(map.covered) + " texels covered) and " + sidecar.string());
  if (!exr)
    say("d = " + format_number(q.offset, 9) + " + " + format_number(q.scale, 9) + " * value; d in [" +
        format_number(q.min, 6) + ", " + format_number(q.max, 6) + "] scan units");
}

}  // namespace

void register_export(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand("export", "Export datasets from a bank: base models, displacement maps");
  cmd->add_option("bank", a->bank, "Skin bank (.h5)")->required()->check(input_file());
  cmd->add_option("-o,--output", a->output, "Output folder (--bases), or .png (16-bit) / .exr (float) for --displacement-map")->required();
  cmd->add_flag("--bases", a->bases, "Every subject's base model, one connectivity, with index.csv and index.json");
  cmd->add_option("--frame", a->frame, "--bases: normalized (the template's frame, default) or scan")
      ->check(CLI::IsMember({"normalized", "scan"}));
  cmd->add_option("--subjects", a->subjects, "--bases: subject ids, comma-separated (default: all)");
  cmd->add_option("--format", a->format, "--bases: ply (default) or obj")->check(CLI::IsMember({"ply", "obj"}));
  cmd->add_option("--subject", a->subject, "--displacement-map: the subject whose skin is baked");
  cmd->add_option("--displacement-map", a->displacement_map, "Bake a displacement map of N x N texels")
      ->check(CLI::Range(1, 32768));
  cmd->add_option("--normal-map", a->normal_map,
                  "--displacement-map: also write the scan's tangent-space normal map (8-bit RGB PNG) here");
  cmd->add_option("--padding", a->padding, "--displacement-map: texels padded around the covered region (4)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--template", a->template_obj,
                  "--displacement-map: the bank's template OBJ with its texture coordinates "
                  "(default: canonical_face_model.obj of the data folder)")
      ->check(input_file());
  add_threads_option(*cmd, a->threads);
  cmd->callback([a] {
    const int code = run_command("export", [&] {
      ThreadLimit limit(a->threads);
      if (a->bases == (a->displacement_map > 0))
        throw InvalidInput("give one of --bases and --displacement-map");
      if (a->bases)
        export_bases(*a);
      else
        export_displacement_map(*a);
    });
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace skinbank::cli
