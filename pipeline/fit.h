#pragma once
// The fitting half of `add`, `fit` and `augment`: template and landmarks in, base model out. Holds the
// scan's proxy in an Embree scene while it runs (refinement casts rays against it); everything is
// released on return.
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "compute/auto_landmarks.h"
#include "compute/base_fitting.h"
#include "compute/domain.h"
#include "pipeline/progress.h"
#include "pipeline/template_files.h"
#include "store/bank.h"
#include "stream/landmarks.h"
#include "stream/mesh_reader.h"

namespace skinbank::pipeline {

//! Reads a template mesh and its feature-point CSV. \throw FormatError / InvalidInput naming the file.
store::TemplateRecord load_template(const std::filesystem::path& mesh,
                                    const std::filesystem::path& landmarks);
store::TemplateRecord load_template(const TemplateFiles& files);

//! The fit-quality gate: a fit passes when its quality is at least this, and, with image landmarks,
//! a face was detected.
constexpr double kMinFitQuality = 0.5;
//! The landmark residual (relative to the eye-mouth distance) at which the quality falls to 0.
constexpr double kResidualScale = 0.3;
//! With image landmarks, a fit passes only while every inner image point lies within this distance
//! (relative to the eye-mouth distance) of where the fitted base puts the template's own point of the
//! same meaning (FitCheck::point_distance).
constexpr double kMaxPointDistance = 0.2;

//! With image landmarks, a scan's mouth is held open when its inner lips stand farther apart than the
//! template's by this much (relative to the eye-mouth distance; pipeline/fit.cpp, hold_open_mouth).
constexpr double kOpenLips = 0.05;
//! A point farther off than kMaxPointDistance that gives no feature point, while the two points beside
//! it on its contour lie within this of where the template puts them, is a misreading of that point
//! alone and is taken from the fit (FitCheck::taken_from_fit); at most kMaxPointsTakenFromFit such.
constexpr double kAgreeingPointDistance = 0.1;
constexpr std::size_t kMaxPointsTakenFromFit = 2;

//! Where iBUG point `i` (0-67, dlib's numbering) lies on a face, e.g. "mouth: lower inner lip".
std::string point_region(int i);

struct FitJobOptions {
  std::filesystem::path scan;
  std::optional<std::filesystem::path> landmarks;      //!< CSV or .pp; automatic when absent
  std::optional<std::filesystem::path> landmarks_out;  //!< the landmarks used: .pp (MeshLab) or CSV
  //! Hints for automatic landmarks: the scan's up axis and the direction its face looks to, as
  //! parse_axis reads them. Absent: every orientation is searched.
  std::optional<std::string> up, front;
  bool force = false;  //!< keep a fit that fails the quality check (and fit by ICP when no face is found)
  //! Millimetres per scan unit when the caller knows the scan's unit (add's `unit`): a refusal then
  //! gives its distances in mm. NaN: in the scan's units.
  double millimetres_per_unit = NAN;
  Projection projection = Projection::Normal;
  int base_levels = 1;
  //! Triangles of the refinement proxy; 0: automatic (auto_proxy_triangles).
  std::uint64_t proxy_triangles = 0;
  bool keep_proxy = false;  //!< return the refinement proxy (two-stage capture simplifies it further)
  //! Hold an open mouth's closure band off the scan (hold_open_mouth in fit.cpp); off only to measure
  //! the fit without it (benchmarks/expression_correspondence --closed-mouths).
  bool open_mouths = true;
  //! Whether the caller keeps the scan's attributes (add stores them): the warning about what is not
  //! kept then names only what the reader cannot read.
  stream::AttributeUse attributes = stream::AttributeUse::Dropped;
  FitOptions fit;
  AutoLandmarkOptions auto_landmarks;
};

//! The automatic proxy size of a scan of `triangles` triangles: an eighth of them, between 100,000 and
//! 250,000 (so a scan of at most 100,000 triangles is its own proxy). The clustering's memory grows
//! with the proxy, while the base fit loses little with a smaller one (docs/design-notes.md, "Proxy
//! size").
std::uint64_t auto_proxy_triangles(std::uint64_t triangles);

//! How a fit was judged (store::SubjectInfo keeps the same figures).
struct FitCheck {
  double quality = 0;   //!< min(coverage, 1 - residual / kResidualScale)
  double coverage = 0;  //!< fraction of base vertices refinement placed on the scan
  double residual = 0;  //!< landmarks after the best similarity to the template's, / eye-mouth distance
  double detection_score = NAN;  //!< image landmarks only
  //! Image landmarks only: per iBUG point (68, the jaw line's NaN), its distance from where the fitted
  //! base puts the template's own point of that meaning, / eye-mouth distance; NaN for a point whose
  //! ray missed. The largest, and its point (-1 when none was measured).
  std::vector<double> point_distance;
  double worst_distance = NAN;
  int worst_point = -1;
  double eye_mouth = NAN;  //!< the eye-mouth distance point_distance is relative to, scan units
  //! Image points re-examined and taken from the fit (the stored point is then where the fitted base
  //! puts it), with the distance they were read at; worst_distance is over the others.
  struct TakenPoint {
    int point = -1;
    double distance = NAN;
  };
  std::vector<TakenPoint> taken_from_fit;
  //! Pairs of base faces that cross each other (other than at a shared corner or edge): a base folded
  //! through itself, as a closed template's lips are where the scan's lips roll into the mouth. The
  //! template's named point nearest the first such pair says where (empty when none cross).
  std::uint64_t crossing_pairs = 0;
  std::string crossing_near;
  bool passed = false;
  std::string problem;  //!< why it failed, a sentence fragment; empty when passed
};

struct FitJobResult {
  BaseFit fit;
  std::vector<stream::NamedPoint> landmarks_used;
  bool automatic = false;
  std::string landmark_method;      //!< "image", "icp" or "file"
  store::LandmarkRecord landmarks;  //!< what the bank keeps of them
  FitCheck check;
  bool forced = false;  //!< the check failed and --force kept the fit
  Box3f scan_box;
  double scan_diagonal = 0;
  FitDistances distances;  //!< base vertices to the scan's proxy (the scan itself when it is small)
  std::uint64_t scan_vertices = 0, scan_triangles = 0;
  std::uint64_t proxy_triangles = 0;  //!< triangles of the scan proxy refinement used
  Mesh proxy;                         //!< that proxy, when FitJobOptions::keep_proxy
  nlohmann::json parameters;          //!< every option, for the bank
};

//! One line on how the landmarks were found and how the fit was judged, e.g. "landmarks: image
//! (detector score 2.1); fit quality 0.93 (coverage 0.97, landmark residual 0.04)".
std::string describe_fit(const FitJobResult& r);
//! The same figures for --json, keyed by the bank's attribute names.
nlohmann::json fit_check_json(const FitJobResult& r);
//! The check's figures, the landmark method and whether the fit was forced, as fit_check_json(r).
nlohmann::json fit_check_json(const FitCheck& check, const std::string& landmark_method, bool forced);
//! Copies the check's figures and the landmark method into a subject's attributes.
void record_fit_check(const FitJobResult& r, store::SubjectInfo& info);

//! Parses an axis such as "+y", "-z", "x" or "0,1,0". \throw InvalidInput.
Vec3f parse_axis(const std::string& text, const char* option);

//! "normal" or "cylindrical" (the names the bank records). \throw InvalidInput for another name.
Projection parse_projection(const std::string& text);
const char* projection_name(Projection p);

//! Checks the options a fit reads before it starts: the axes, that the scan and landmark files can be
//! opened. \throw InvalidInput / FormatError.
void validate(const FitJobOptions& o);

//! Streams the scan twice (bounds and counts, then the clustering proxy), finds or reads its landmarks,
//! fits the template against the proxy and checks the fit. Memory: O(8 bytes per scan vertex + proxy).
//! \throw on bad input; FitRefused (an InvalidInput) naming the scan when no face is found or the fit
//! fails its check (unless o.force).
FitJobResult run_fit(const store::TemplateRecord& tmpl, const SubdivisionHierarchy& hierarchy,
                     FitJobOptions o, Progress* progress);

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
