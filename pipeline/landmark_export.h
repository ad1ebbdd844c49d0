#pragma once
// The `landmarks` operation's bank side: the landmarks a subject was fitted with (the template's
// feature points on its scan), in its scan frame or the template's normalized frame, as a list or a
// landmark file (.pp or CSV) that `add --landmarks` and `render --landmarks` read back.
#include <filesystem>
#include <string>
#include <vector>

#include "core/errors.h"
#include "store/bank.h"
#include "stream/landmarks.h"

namespace skinbank::pipeline {

//! The frame landmarks are given in.
enum class LandmarkFrame {
  Scan,        //!< the subject's scan frame (as its scan file has them)
  Normalized,  //!< the template's normalized frame (the subject's to_scan undone)
};
//! "scan" or "normalized". \throw InvalidInput for another name.
LandmarkFrame parse_landmark_frame(const std::string& text);

//! The landmarks subject `id` was fitted with, in `frame`.
//! \throw StoreError for an unknown subject; InvalidInput naming the bank and subject when it was
//!        stored without its landmarks.
std::vector<stream::NamedPoint> subject_landmarks(const store::Bank& bank, const std::string& id,
                                                  LandmarkFrame frame);

struct ExportLandmarksOptions {
  std::filesystem::path bank;
  std::string subject;
  std::filesystem::path output;  //!< .pp (MeshLab PickedPoints) or CSV name,x,y,z (any other extension)
  LandmarkFrame frame = LandmarkFrame::Scan;
};

//! Writes the subject's landmarks to o.output. \throw InvalidInput when the output names the bank, or as
//! subject_landmarks; FormatError when it cannot be written.
std::vector<stream::NamedPoint> export_landmarks(const ExportLandmarksOptions& o);

}  // namespace skinbank::pipeline
