#include "pipeline/detail/subject_frames.h"

#include <sstream>

namespace skinbank::pipeline {

SimilarityTransform to_transform(const store::Similarity& s) {
  SimilarityTransform t;
  t.scale = s.scale;
  t.rotation = s.rotation;
  t.translation = {s.translation[0], s.translation[1], s.translation[2]};
  return t;
}

FramedBase framed_base(const store::Bank& bank, const std::string& id) {
  FramedBase b;
  b.to_scan = to_transform(bank.info(id).to_scan);
  b.base = bank.base_vertices(id);
  return b;
}

std::vector<Vec3d> bank_center_face(const store::Bank& bank, std::vector<std::string> ids) {
  if (ids.empty()) ids = bank.list();
  if (ids.empty()) throw InvalidInput(bank.path().string() + ": the bank holds no subjects");
  // One base at a time: a bank of many subjects is never held whole.
  CenterFaceSum sum;
  for (const std::string& id : ids) sum.add(framed_base(bank, id));
  return sum.mean();
}

}  // namespace skinbank::pipeline
