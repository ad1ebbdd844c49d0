#pragma once
// The `add` operation: fit a scan, capture its 3D skin, store both in a bank (method.md steps 1-5).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "compute/point_to_surface.h"
#include "pipeline/fit.h"
#include "pipeline/progress.h"
#include "store/bank.h"

namespace skinbank::pipeline {

//! Detail correction's capture (pipeline/detail/correction_capture.h).
struct CorrectionCaptureOptions {
  int neighbours = 12;   //!< k mapped neighbours per unmapped vertex
  double radius = 0.05;  //!< farthest neighbour, relative to the domain diagonal
};

//! The two-stage parameterization (pipeline/detail/two_stage.h).
struct TwoStageOptions {
  std::size_t triangles = 2000;  //!< size of the simplified model (paper 000: ~2K)
  int levels = 1;                //!< Loop steps from the simplified model to the domain the scan maps onto
};

//! The length unit of a scan's coordinates, when its user knows it.
enum class LengthUnit { Unknown, Millimetre, Centimetre, Metre };
//! "mm", "cm" or "m". \throw InvalidInput for another name.
LengthUnit parse_length_unit(const std::string& text);
//! "mm", "cm", "m"; "" for Unknown.
const char* length_unit_name(LengthUnit u);

struct AddOptions {
  std::filesystem::path bank;  //!< created when missing (and removed again when the add fails)
  std::filesystem::path scan;
  std::string id;        //!< subject id (empty: the scan's file stem)
  bool replace = false;  //!< replace a subject with the same id
  //! The scan's unit: recorded with the subject (parameter `units`), and the fit's errors are then also
  //! given as lengths (fit_rms_length, fit_max_length in AddResult and `info`).
  LengthUnit unit = LengthUnit::Unknown;
  int domain_levels = 2;        //!< Loop steps from the base model to the domain the scan maps onto
  std::size_t chunk = 1 << 13;  //!< vertices per pipeline chunk
  //! Template for a new bank (an existing bank keeps its own); absent: found by find_template.
  std::optional<std::filesystem::path> template_mesh, template_landmarks;
  FitJobOptions fit;  //!< fit.scan is set from `scan`
  MappingOptions mapping;
  CorrectionCaptureOptions correction;
  int stages = 1;  //!< 1: the scan maps onto the base's domain; 2: onto a simplified model of the scan
  TwoStageOptions two_stage;
};

struct AddResult {
  store::SubjectInfo info;  //!< as committed (counts, fit figures, parameters)
  bool automatic_landmarks = false;
  //! How the landmarks were found and the fit judged: describe_fit's line, and the check's figures (the
  //! landmark method, forced and most figures are in info too; fit_check_json makes their JSON).
  std::string fit_summary;
  FitCheck fit_check;
  std::size_t refined = 0;  //!< base vertices moved onto the scan by refinement
  std::size_t base_vertices = 0;
  std::uint64_t holes = 0, outside = 0;  //!< unmapped vertices inside the coverage / outside the template
  std::size_t simplified_vertices = 0, simplified_triangles = 0, simplified_mapped = 0;  //!< two-stage only
  double seconds = 0;
  double scan_diagonal = 0;  //!< of the scan's bounding box, scan units (the fit's errors are relative to it)
};

//! Checks the options before any work. \throw InvalidInput.
void validate(const AddOptions& o);

//! Adds one scan to the bank. Nothing of a failed add stays in the bank (a bank it created is removed).
//! The bank is locked against other writers from the start and only read until the fit has passed its
//! quality check (pipeline/fit.h): a refused scan leaves the bank as it was, byte for byte.
//! \throw StoreError when the subject exists and !replace, InvalidInput / FormatError on bad input,
//! FitRefused (an InvalidInput) naming the scan when no face is found or the fit fails its check (unless
//! fit.force).
AddResult add(const AddOptions& options, Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline
