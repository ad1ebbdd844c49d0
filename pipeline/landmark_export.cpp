#include "pipeline/landmark_export.h"

#include "pipeline/detail/subject_frames.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {

LandmarkFrame parse_landmark_frame(const std::string& text) {
  if (text == "scan") return LandmarkFrame::Scan;
  if (text == "normalized") return LandmarkFrame::Normalized;
  throw InvalidInput("landmark frame must be scan or normalized, not '" + text + "'");
}

std::vector<stream::NamedPoint> subject_landmarks(const store::Bank& bank, const std::string& id,
                                                  LandmarkFrame frame) {
  const store::SubjectInfo info = bank.info(id);
  const store::LandmarkRecord record = bank.landmarks(id);
  if (record.names.empty())
    throw InvalidInput(bank.path().string() + ": subject '" + id +
                       "' was stored without its landmarks (by a version before they were kept)");
  const SimilarityTransform to_normalized = to_transform(info.to_scan).inverse();
  std::vector<stream::NamedPoint> out;
  for (std::size_t i = 0; i < record.names.size(); ++i) {
    const Vec3f& p = record.positions[i];
    out.push_back({record.names[i], frame == LandmarkFrame::Scan ? p : Vec3f(to_normalized.apply(Vec3d(p)))});
  }
  return out;
}

std::vector<stream::NamedPoint> export_landmarks(const ExportLandmarksOptions& o) {
  const stream::InputFiles inputs{{o.bank, "bank"}};
  inputs.check_output(o.output, "`output`");
  const store::Bank bank = store::Bank::open(o.bank, store::OpenMode::ReadOnly);
  std::vector<stream::NamedPoint> points = subject_landmarks(bank, o.subject, o.frame);
  stream::write_landmarks(o.output, points);
  return points;
}

}  // namespace skinbank::pipeline
