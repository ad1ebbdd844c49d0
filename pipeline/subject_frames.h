#pragma once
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
//! Splits "a,b,c" into ids (empty entries dropped).
std::vector<std::string> split_list(const std::string& text);

}  // namespace skinbank::pipeline
