#pragma once
// The fitting half of `add` and `fit`: template and landmarks in, base model out. Holds the scan in
// an Embree scene while it runs (refinement casts rays against it); everything is released on return.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cli/common.h"
#include "compute/auto_landmarks.h"
#include "compute/base_fitting.h"
#include "compute/domain.h"
#include "store/bank.h"
#include "stream/landmarks.h"

namespace skinbank::cli {

//! The shared data folder: $SKINBANK_DATA, else the one configured at build time.
std::filesystem::path default_data_dir();

//! Reads a template mesh and its feature-point CSV. \throw FormatError / InvalidInput naming the file.
store::TemplateRecord load_template(const std::filesystem::path& mesh, const std::filesystem::path& landmarks);

struct FitJobOptions {
  std::filesystem::path scan;
  std::optional<std::filesystem::path> landmarks;      //!< CSV or .pp; automatic when absent
  std::optional<std::filesystem::path> landmarks_out;  //!< CSV of the landmarks used
  std::string up = "+y", front = "+z";
  std::string projection = "normal";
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

//! Adds the fitting options (--landmarks, --landmarks-out, --up, --front, --projection,
//! --max-projection, --normal-agreement, --footprint) to a subcommand.
void add_fit_options(CLI::App& cmd, FitJobOptions& o);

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

//! Streams the scan twice (bounds and counts, then the clustering proxy), finds or reads its landmarks,
//! fits the template against the proxy. Memory: O(8 bytes per scan vertex + proxy). \throw on bad input.
FitJobResult run_fit(const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy, FitJobOptions o,
                     Progress* progress);

}  // namespace skinbank::cli
