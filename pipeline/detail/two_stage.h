#pragma once
// Internal to skinbank_pipeline (not installed): steps of `add` and `reconstitute`.
// Two-stage parameterization (paper 000 sections 4, 5.4, 5.5, 7.2, 7.3): the scan is
// parameterized on the (subdivided) simplified model, and the simplified model on the base model's
// domain. Points of the simplified model that cannot be parameterized are captured statically and
// placed by detail correction at reconstitution, so the simplified model always comes back whole.
#include <optional>
#include <span>
#include <vector>

#include "compute/detail_correction.h"
#include "compute/point_to_surface.h"
#include "compute/reconstitution.h"
#include "compute/simplified_model.h"
#include "pipeline/add.h"
#include "pipeline/detail/correction_capture.h"
#include "store/bank.h"

namespace skinbank::pipeline {

//! The RBF centres of a stored correction record on reconstitutor `rec`: where they were (their
//! original positions in the output frame) and where they go (their tuples evaluated).
struct CorrectionCenters {
  std::vector<Vec3f> from, to;
};
CorrectionCenters correction_centers(const Reconstitutor& rec, const store::CorrectionRecord& c);

//! The correction problem of stored record c for these unmapped vertices (output frame), their
//! clusters, the centres and the base model's change. The spans must outlive the problem.
CorrectionProblem correction_problem(const store::CorrectionRecord& c, std::span<const Vec3f> unmapped,
                                     std::span<const std::uint32_t> cluster, const CorrectionCenters& centers,
                                     std::span<const Vec3f> base_from, std::span<const Vec3f> base_to);

//! The simplified model of the scan (made from its refinement proxy), its tuples on the base model's
//! domain (`base`), and the correction data of its unmapped points.
store::TwoStageRecord capture_simplified(const Mesh& proxy, const PointMapper& base,
                                         const TwoStageOptions& options,
                                         const CorrectionCaptureOptions& correction);

//! The domain a subject's skin tuples are evaluated on, for an output whose base-model domain is
//! `base`: `base` itself for a one-stage subject; for a two-stage one, the simplified model
//! reconstituted on `base` (its unmapped points by detail correction, driven by base_from -> base_to
//! like the outside parts of the scan), subdivided, with its normals.
Reconstitutor skin_reconstitutor(const std::optional<store::TwoStageRecord>& two, const Reconstitutor& base,
                                 std::span<const Vec3f> base_from, std::span<const Vec3f> base_to,
                                 double offset_scale, const SimilarityTransform& unmapped_map,
                                 const CorrectionOptions& options);

}  // namespace skinbank::pipeline
