#pragma once
// The fitting half of `add`, `fit` and `augment`: template and landmarks in, base model out. Holds the
// scan's proxy in an Embree scene while it runs (refinement casts rays against it); everything is
// released on return.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/progress.h"
#include "pipeline/template_files.h"
#include "compute/auto_landmarks.h"
#include "compute/base_fitting.h"
#include "compute/domain.h"
#include "store/bank.h"
#include "stream/landmarks.h"

namespace skinbank::pipeline {

//! Reads a template mesh and its feature-point CSV. \throw FormatError / InvalidInput naming the file.
store::TemplateRecord load_template(const std::filesystem::path& mesh, const std::filesystem::path& landmarks);
store::TemplateRecord load_template(const TemplateFiles& files);

struct FitJobOptions {
  std::filesystem::path scan;
  std::optional<std::filesystem::path> landmarks;      //!< CSV or .pp; automatic when absent
  std::optional<std::filesystem::path> landmarks_out;  //!< CSV of the landmarks used
  std::string up = "+y", front = "+z";  //!< axes as parse_axis reads them (recorded as given)
  Projection projection = Projection::Normal;
  int base_levels = 1;
  //! Triangles of the refinement proxy; 0: automatic (auto_proxy_triangles).
  std::uint64_t proxy_triangles = 0;
  bool keep_proxy = false;  //!< return the refinement proxy (two-stage capture simplifies it further)
  FitOptions fit;
  AutoLandmarkOptions auto_landmarks;
};

//! The automatic proxy size of a scan of `triangles` triangles: an eighth of them, between 100,000 and
//! 250,000 (so a scan of at most 100,000 triangles is its own proxy). The clustering's memory grows
//! with the proxy; the base fit loses little (RMS distance of the base vertices to the scan, relative
//! to its diagonal, measured with Open3D): igea (268,686 triangles) 2.22e-4 with a 250,000-triangle
//! proxy, 2.30e-4 with 100,000, 2.47e-4 with 67,000; its 1,074,744-triangle subdivision 2.27e-4 with
//! 250,000, 2.38e-4 with 134,000.
std::uint64_t auto_proxy_triangles(std::uint64_t triangles);

struct FitJobResult {
  BaseFit fit;
  std::vector<stream::NamedPoint> landmarks_used;
  bool automatic = false;
  Box3f scan_box;
  double scan_diagonal = 0;
  FitDistances distances;  //!< base vertices to the scan's proxy (the scan itself when it is small)
  std::uint64_t scan_vertices = 0, scan_triangles = 0;
  std::uint64_t proxy_triangles = 0;  //!< triangles of the scan proxy refinement used
  Mesh proxy;                         //!< that proxy, when FitJobOptions::keep_proxy
  nlohmann::json parameters;  //!< every option, for the bank
};

//! Parses an axis such as "+y", "-z", "x" or "0,1,0". \throw InvalidInput.
Vec3f parse_axis(const std::string& text, const char* option);

//! "normal" or "cylindrical" (the names the bank records). \throw InvalidInput for another name.
Projection parse_projection(const std::string& text);
const char* projection_name(Projection p);

//! Checks the options a fit reads before it starts: the axes, that the scan and landmark files can be
//! opened. \throw InvalidInput / FormatError.
void validate(const FitJobOptions& o);

//! Streams the scan twice (bounds and counts, then the clustering proxy), finds or reads its landmarks,
//! fits the template against the proxy. Memory: O(8 bytes per scan vertex + proxy). \throw on bad input.
FitJobResult run_fit(const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy, FitJobOptions o,
                     Progress* progress);

//! The `fit` operation: a scan fitted to the template, its base model written to `output` when given.
struct FitScanOptions {
  TemplateFiles template_files;
  FitJobOptions fit;
  std::optional<std::filesystem::path> output;  //!< base model mesh (.ply, .obj, .stl)
};
struct FitScanResult {
  FitJobResult fit;
  std::vector<Tri> base_faces;  //!< the base model's triangles (fit.fit.base are its vertices)
};
//! \throw InvalidInput / FormatError on bad input, before the scan is read when the options are bad.
FitScanResult fit_scan(const FitScanOptions& o, Progress& progress);

}  // namespace skinbank::pipeline
