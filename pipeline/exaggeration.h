#pragma once
// Steerable exaggeration, shared by `reconstitute`, `print` and `augment`: the center face of all or chosen
// subjects, per-region weights (compute/face_regions.h) carried from the template to the base model
// through the Loop levels, and the self-intersection check with the largest safe factor
// (compute/self_intersection.h). Also the template-side regions file (JSON, docs/regions.md).
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "compute/domain.h"
#include "compute/face_regions.h"
#include "compute/reconstitution.h"
#include "compute/self_intersection.h"
#include "pipeline/progress.h"
#include "store/bank.h"

namespace skinbank::pipeline {

struct ExaggerationOptions {
  double factor = 0;                      //!< ef (0 = none)
  std::vector<std::string> center;        //!< center-face subjects (empty = all)
  std::map<std::string, double> weights;  //!< per region, e.g. nose 1.5, default 1 (empty = 1 everywhere)
  std::optional<std::filesystem::path> regions;  //!< regions file (default: grown from the bank's template)
  bool check = true;                             //!< test the exaggerated base for self-intersections
};

//! What an exaggeration did, for the provenance of an output: "exaggerated 0.5 against the center face
//! of a,b,c" plus the weights and regions file when given (the center's subjects resolved: all of the
//! bank's when none were chosen). Empty when o.factor is 0.
std::string describe_exaggeration(const ExaggerationOptions& o, const store::Bank& bank);

//! "nose=1.5,chin=0.5" -> map. \throw InvalidInput on a malformed entry or a non-finite number.
std::map<std::string, double> parse_weights(const std::string& text);

//! The regions of a bank's template: from `file` when given (checked against the template), else grown
//! from its feature points with the default seeds and options. \throw FormatError / InvalidInput.
FaceRegions template_regions(const store::TemplateRecord& tmpl,
                             const std::optional<std::filesystem::path>& file);

//! Writes / reads the regions file. \throw FormatError naming the file on a bad file.
void write_regions_file(const std::filesystem::path& path, const FaceRegions& regions,
                        const std::string& template_name);
FaceRegions read_regions_file(const std::filesystem::path& path);

struct ExaggerationReport {
  bool applied = false;  //!< factor != 0
  bool checked = false;  //!< the self-intersection test ran
  SafeFactor safe;       //!< its result
};

//! Prepared once per command (center face, weights on the base), applied to any number of shapes.
class Exaggerator {
 public:
  Exaggerator(const store::Bank& bank, const store::TemplateRecord& tmpl,
              const SubdivisionHierarchy& hierarchy, const ExaggerationOptions& options);
  bool active() const { return options_.factor != 0; }
  //! Exaggerates shape.base in place and, when checking, tests it; warns through `progress` when it
  //! self-intersects, naming the largest factor that does not (the shape is still exaggerated by the
  //! requested factor).
  ExaggerationReport apply(FramedBase& shape, const std::string& what, Progress& progress) const;

 private:
  ExaggerationOptions options_;
  const SubdivisionHierarchy& hierarchy_;
  std::vector<Vec3d> center_;
  std::vector<double> base_weights_;  // empty = 1 everywhere
};

}  // namespace skinbank::pipeline
