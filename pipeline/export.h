#pragma once
// The `export` operations: datasets out of a bank.
//  - export_bases: every chosen subject's base model in the template's connectivity (the same faces
//    for all, ready for statistical shape models), in the template's normalized frame or the scan's,
//    with the template's feature points on each and an index (index.csv, index.json) of ids, sources,
//    fit quality and landmarks.
//  - export_displacement_map: a subject's skin offsets baked into the template's texture layout
//    (compute/displacement_map.h), a 16-bit grayscale PNG whose text chunks and JSON sidecar give
//    d = offset + scale * value, or an OpenEXR float channel of d; optionally its tangent-space normal map.
// Linked as skinbank_pipeline_export (with OpenEXR, through skinbank_exr), apart from skinbank_pipeline.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/progress.h"

namespace skinbank::pipeline {

//! The frame exported base models are in.
enum class BaseFrame {
  Normalized,  //!< the template's normalized frame (the subjects superimposed)
  Scan,        //!< each subject's own scan frame
};
//! "normalized" or "scan". \throw InvalidInput for another name.
BaseFrame parse_base_frame(const std::string& text);

enum class MeshFormat { Ply, Obj };
//! "ply" or "obj". \throw InvalidInput for another name.
MeshFormat parse_mesh_format(const std::string& text);

struct ExportBasesOptions {
  std::filesystem::path bank;
  std::filesystem::path output;  //!< folder (made if missing): ID.ply or ID.obj, ID_landmarks.csv, the index
  std::vector<std::string> subjects;  //!< empty = all
  BaseFrame frame = BaseFrame::Normalized;
  MeshFormat format = MeshFormat::Ply;
};
struct ExportBasesResult {
  std::vector<std::string> subjects;  //!< those exported, in order
  std::uint64_t triangles = 0;        //!< per base model (the same faces in every file)
};
//! \throw InvalidInput for an empty bank, an unknown subject, subjects of different Loop levels or an
//!        output that is the bank; StoreError when a subject's faces differ from the others' (damage).
ExportBasesResult export_bases(const ExportBasesOptions& o, Progress& progress = quiet_progress());

struct DisplacementMapOptions {
  std::filesystem::path bank;
  std::filesystem::path output;  //!< .png (16-bit, quantized) or .exr (float); the sidecar is <output>.json
  std::string subject;
  std::uint32_t size = 0;     //!< texels per side, 1..32768
  std::uint32_t padding = 4;  //!< texels padded around the covered region
  //! The bank's template OBJ with its texture coordinates (empty: find_template()'s).
  std::filesystem::path template_obj;
  std::filesystem::path normal_map;  //!< also the tangent-space normal map, an 8-bit RGB PNG (empty: none)
};
struct DisplacementMapResult {
  std::uint32_t size = 0;
  bool exr = false;               //!< float values (no quantization)
  std::uint64_t covered = 0;      //!< texels the scan covers
  std::filesystem::path sidecar;  //!< the JSON description written next to the map
  double offset = 0, scale = 0;   //!< PNG: d = offset + scale * value
  double min = 0, max = 0;        //!< range of d, scan units
};
//! Checks the options (subject given, output extensions, outputs that are not the bank and differ),
//! then bakes and writes the map, the sidecar and the normal map. \throw InvalidInput for bad options,
//! a two-stage subject or a template OBJ that is not the bank's; StoreError from the bank; FormatError
//! for a failed write.
DisplacementMapResult export_displacement_map(const DisplacementMapOptions& o,
                                              Progress& progress = quiet_progress());

//! The base models exported: subjects, triangles, frame, format and the index files.
nlohmann::json export_bases_json(const ExportBasesOptions& o, const ExportBasesResult& r);
std::string export_bases_line(const ExportBasesOptions& o, const ExportBasesResult& r);
//! The displacement map written: its size, coverage, sidecar, range (and its encoding when 16-bit).
nlohmann::json displacement_map_json(const DisplacementMapOptions& o, const DisplacementMapResult& r);
std::vector<std::string> displacement_map_lines(const DisplacementMapOptions& o,
                                                const DisplacementMapResult& r);

}  // namespace skinbank::pipeline
