#include "compute/landmarks/face_detector.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/errors.h"
#include "tests/common/test_data.h"

namespace skinbank::landmarks {
namespace {

TEST(FaceDetector, AMissingModelIsAnErrorNamingTheFile) {
  try {
    FaceDetector d("/nonexistent/shape_model.dat");
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/shape_model.dat"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("libdlib-data"), std::string::npos) << e.what();
  }
}

TEST(FaceDetector, AFileThatIsNotAModelIsAnErrorNamingTheFile) {
  testing::TempDir dir;
  std::ofstream(dir / "junk.dat") << "this is not a dlib shape predictor";
  try {
    FaceDetector d(dir / "junk.dat");
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.dat"), std::string::npos) << e.what();
  }
}

TEST(FaceDetector, AModelReadInTheBackgroundReportsADamagedFileWhenItsPointsAreAskedFor) {
  testing::TempDir dir;
  std::ofstream(dir / "junk.dat") << "this is not a dlib shape predictor";
  const FaceDetector d(dir / "junk.dat", FaceDetector::Loading::Background);
  GreyImage flat{200, 200, std::vector<std::uint8_t>(200 * 200, 128)};
  EXPECT_TRUE(d.find_faces(flat).empty());  // the face detector needs no shape model
  FaceDetection box;
  box.left = box.top = 50;
  box.right = box.bottom = 150;
  try {
    d.landmarks(flat, box);
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.dat"), std::string::npos) << e.what();
  }
  EXPECT_THROW(FaceDetector("/nonexistent/shape_model.dat", FaceDetector::Loading::Background), FormatError);
}

TEST(FaceDetector, DetectorsOfOneModelFileShareItsModelsAndAReplacedFileIsReadAgain) {
  testing::TempDir dir;
  std::ofstream(dir / "junk.dat") << "this is not a dlib shape predictor";
  const FaceDetector first(dir / "junk.dat", FaceDetector::Loading::Background);
  const FaceDetector second(dir / "junk.dat", FaceDetector::Loading::Background);
  EXPECT_TRUE(second.shares_models_with(first));
  const FaceDetector installed;
  EXPECT_FALSE(installed.shares_models_with(first));
  {
    const FaceDetector again;
    EXPECT_TRUE(again.shares_models_with(installed));
  }
  // Another file under the same name (another size) is not the models in memory.
  std::ofstream(dir / "junk.dat") << "this is not a dlib shape predictor either, and longer";
  const FaceDetector replaced(dir / "junk.dat", FaceDetector::Loading::Background);
  EXPECT_FALSE(replaced.shares_models_with(first));
}

TEST(FaceDetector, FindsNoFaceInAnEmptyPictureAndRejectsAWrongSize) {
  const FaceDetector d;
  GreyImage flat{200, 200, std::vector<std::uint8_t>(200 * 200, 128)};
  EXPECT_TRUE(d.find_faces(flat).empty());
  GreyImage wrong{200, 200, std::vector<std::uint8_t>(10)};
  EXPECT_THROW(d.find_faces(wrong), InvalidInput);
}

TEST(FaceDetector, SeveralReadingsAverageBoxesMovedWithinAPixelAndTheirCountIsChecked) {
  const FaceDetector d;
  // A picture without a face: the shape model gives its mean shape, placed by the box. Boxes moved by
  // fractions of a pixel about the given one average to it: the points stay within half a pixel.
  GreyImage flat{200, 200, std::vector<std::uint8_t>(200 * 200, 128)};
  FaceDetection box;
  box.left = 50.3f, box.top = 40.6f, box.right = 150.3f, box.bottom = 140.6f;
  const FaceDetection one = d.landmarks(flat, box), many = d.landmarks(flat, box, 16);
  for (std::size_t i = 0; i < 68; ++i) {
    EXPECT_NEAR(many.points[i].x, one.points[i].x, 0.5) << i;
    EXPECT_NEAR(many.points[i].y, one.points[i].y, 0.5) << i;
  }
  EXPECT_THROW(d.landmarks(flat, box, 0), InvalidInput);
  EXPECT_THROW(d.landmarks(flat, box, 65), InvalidInput);
}

}  // namespace
}  // namespace skinbank::landmarks
