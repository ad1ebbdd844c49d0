#pragma once
// Internal to skinbank_pipeline (not installed).
// Reading base models with their frames out of a bank, for center faces, exaggeration and transfer.
#include <string>
#include <vector>

#include "compute/reconstitution.h"
#include "store/bank.h"

namespace skinbank::pipeline {

SimilarityTransform to_transform(const store::Similarity& s);
FramedBase framed_base(const store::Bank& bank, const std::string& id);
//! The center face of the given subjects (all subjects when ids is empty), normalized frame.
std::vector<Vec3d> bank_center_face(const store::Bank& bank, std::vector<std::string> ids);

}  // namespace skinbank::pipeline
