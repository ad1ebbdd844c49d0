#include "compute/landmarks/detail/frontal_face_model.h"

#include <dlib/image_processing/frontal_face_detector.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>

namespace skinbank::landmarks {
namespace {

// The detector FaceDetector deserializes is dlib's own: the built-in bytes are what dlib's compressed
// text decodes to, every one of them, and they read back as a detector of its five filters.
TEST(FrontalFaceModel, TheBuiltInBytesAreWhatDlibsCompressedModelDecodesTo) {
  const std::string decoded = dlib::get_serialized_frontal_faces();
  const std::span<const unsigned char> built_in = detail::frontal_face_model();
  ASSERT_EQ(built_in.size(), decoded.size());
  const auto mismatch =
      std::mismatch(built_in.begin(), built_in.end(), decoded.begin(),
                    [](unsigned char a, char b) { return a == static_cast<unsigned char>(b); });
  EXPECT_EQ(mismatch.first, built_in.end())
      << "first differing byte at " << (mismatch.first - built_in.begin());
  std::istringstream in(std::string(reinterpret_cast<const char*>(built_in.data()), built_in.size()));
  dlib::frontal_face_detector detector;
  dlib::deserialize(detector, in);
  EXPECT_EQ(detector.num_detectors(), 5u);
}

}  // namespace
}  // namespace skinbank::landmarks
