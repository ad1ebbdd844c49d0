#pragma once
// dlib's frontal face detector as the bytes dlib::deserialize reads: what
// dlib::get_serialized_frontal_faces() returns, decoded at build time (embed_frontal_detector.cpp).
#include <span>

namespace skinbank::landmarks::detail {

//! The serialized dlib::frontal_face_detector (object_detector<scan_fhog_pyramid<pyramid_down<6>>>).
std::span<const unsigned char> frontal_face_model();

}  // namespace skinbank::landmarks::detail
