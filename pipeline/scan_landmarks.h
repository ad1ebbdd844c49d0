#pragma once
// Landmark files as a fit reads them: the template's named feature points (stream/landmarks.h), or an
// iBUG-68 file (stream/ibug68.h), whose points give the feature points the image landmarks give
// (each the midpoint of one or two of the 68, landmarks::image_features()).
#include <array>
#include <filesystem>
#include <vector>

#include "core/errors.h"
#include "stream/landmarks.h"

namespace skinbank::pipeline {

//! The scan landmarks the file `landmarks` gives for the scan `scan`: as named in the file, or, for an
//! iBUG-68 file, the feature points its 68 points give (by vertex index: the scan's vertices, read in
//! one pass). The caller matches the names to the template's.
//! \throw FormatError naming the landmark file on a malformed file, or naming it and the scan when a
//!        vertex index is outside the scan's vertices; FormatError from reading the scan.
std::vector<stream::NamedPoint> read_scan_landmarks(const std::filesystem::path& landmarks,
                                                    const std::filesystem::path& scan);

//! The feature points iBUG-68 points give, by the landmarks::image_features() table: each the midpoint
//! of its one or two points, named as the template names it.
std::vector<stream::NamedPoint> ibug68_features(const std::array<Vec3f, 68>& points);

}  // namespace skinbank::pipeline
