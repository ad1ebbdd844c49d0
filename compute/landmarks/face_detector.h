#pragma once
// Faces and their 68 iBUG / Multi-PIE landmarks in a greyscale picture, by dlib (King 2009): the HOG
// frontal face detector (Dalal & Triggs 2005, five filters: frontal, turned left and right, rolled
// left and right) and the ensemble-of-regression-trees shape predictor (Kazemi & Sullivan 2014)
// trained on iBUG 300-W. dlib's headers stay in this target's sources (face_detector.cpp, shape_model.cpp).
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

namespace skinbank::landmarks {

//! 8-bit greyscale picture, rows top to bottom.
struct GreyImage {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  //!< width * height
};

//! A point in picture coordinates: pixel (c, r) covers [c, c+1) x [r, r+1).
struct Point2 {
  float x = 0, y = 0;
};

struct FaceDetection {
  double score = 0;  //!< the detector's confidence (0 is its own threshold; higher is surer)
  int filter = 0;    //!< which of the detector's filters fired (0 frontal, 1-4 turned or rolled)
  float left = 0, top = 0, right = 0, bottom = 0;  //!< the face box
  std::array<Point2, 68> points{};  //!< the 68 landmarks, dlib's numbering (0-16 jaw ... 48-67 mouth)
};

//! The shape model Debian's libdlib-data installs (iBUG 300-W, CC0 there); SKINBANK_DLIB_MODEL
//! overrides it.
std::filesystem::path default_shape_model();

//! The face detector and the shape model, read once per process and shared: detectors made while
//! another one for the same shape model file lives share its models (read-only), so that many scans
//! in one process pay for reading them once; they are freed with the last such detector. Detection
//! is thread-safe (each call uses its own copy of the detector's scratch state).
class FaceDetector {
 public:
  //! Now: the constructor returns once both models are read. Background: it returns once the file is
  //! open and reads the models on threads (about 100 MB, a tenth of a second); find_faces() and
  //! landmarks() wait for the model they need. A model being read in the background for another
  //! detector is shared, not read again.
  enum class Loading { Now, Background };
  //! \throw FormatError naming the file when the shape model cannot be opened, or (Now) read.
  explicit FaceDetector(const std::filesystem::path& shape_model = default_shape_model(),
                        Loading loading = Loading::Now);
  ~FaceDetector();
  FaceDetector(FaceDetector&&) noexcept;
  FaceDetector& operator=(FaceDetector&&) noexcept;
  FaceDetector(const FaceDetector&) = delete;
  FaceDetector& operator=(const FaceDetector&) = delete;

  //! Face boxes whose score is above `threshold` (the detector's own threshold is 0), best first,
  //! without landmarks. `upsample` doubles the picture that many times first (finds faces smaller than
  //! the detector's 80-pixel window).
  std::vector<FaceDetection> find_faces(const GreyImage& image, double threshold = 0, int upsample = 0) const;
  //! The 68 landmarks of the face in `box` (its left/top/right/bottom; score and filter are kept).
  //! `readings` > 1 averages that many readings with the box moved by fractions of a pixel (within
  //! one pixel's square): steadier points, from one picture.
  //! \throw InvalidInput for readings outside 1-64; FormatError naming the file when a model loaded in
  //! the background could not be read.
  FaceDetection landmarks(const GreyImage& image, const FaceDetection& box, int readings = 1) const;

  //! True when both use the same models in memory (made for the same shape model file while one of
  //! them, or another detector sharing them, was alive).
  bool shares_models_with(const FaceDetector& other) const { return impl_ && impl_ == other.impl_; }

  struct Impl;  //!< opaque; public only so that the process's table of shared models can name it

 private:
  std::shared_ptr<const Impl> impl_;
};

}  // namespace skinbank::landmarks
