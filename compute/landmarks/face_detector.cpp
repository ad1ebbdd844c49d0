#include "compute/landmarks/face_detector.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>

#include "compute/landmarks/detail/frontal_face_model.h"
#include "compute/landmarks/detail/shape_model.h"
#include "core/errors.h"

namespace skinbank::landmarks {

std::filesystem::path default_shape_model() {
  if (const char* env = std::getenv("SKINBANK_DLIB_MODEL"); env && *env) return env;
  return "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}

//! The two models, read once and shared, read-only, by every FaceDetector of the process that names
//! the same file (detect and read points with them from any thread: each detection copies the
//! detector's scratch state, and the shape model is only read).
struct FaceDetector::Impl {
  std::shared_future<std::shared_ptr<const dlib::frontal_face_detector>> detector;
  std::shared_future<std::shared_ptr<const detail::ShapeModel>> predictor;
};

namespace {

std::shared_ptr<const detail::ShapeModel> load_shape_model(std::ifstream in,
                                                           const std::filesystem::path& path) {
  std::shared_ptr<const detail::ShapeModel> model;
  try {
    model = std::make_shared<const detail::ShapeModel>(detail::read_shape_model(in));
  } catch (const detail::ShapeModelError& e) {
    throw FormatError(path.string(), FormatError::Unit::Byte, e.byte, e.problem);
  }
  if (model->num_parts() != 68)
    throw FormatError(path.string(), "the shape model has " + std::to_string(model->num_parts()) +
                                         " parts, not the 68 of the iBUG scheme");
  return model;
}

dlib::array2d<unsigned char> to_dlib(const GreyImage& image) {
  if (image.width == 0 || image.height == 0 || image.pixels.size() != std::size_t(image.width) * image.height)
    throw InvalidInput("face detection: the picture's size does not match its pixels");
  dlib::array2d<unsigned char> out(image.height, image.width);
  for (std::uint32_t r = 0; r < image.height; ++r)
    std::copy_n(&image.pixels[std::size_t(r) * image.width], image.width, &out[r][0]);
  return out;
}

}  // namespace

namespace {

// The models in use, by the shape model file's name and identity: a FaceDetector made while another
// one for the same file lives shares its models instead of reading and decoding them again. A file
// replaced in between is read afresh.
// Only weak references are kept: the models are freed with the last detector using them.
struct ModelKey {
  std::string path;
  std::uintmax_t size = 0;
  std::int64_t modified = 0;
  auto operator<=>(const ModelKey&) const = default;
};

std::mutex models_mutex;
std::map<ModelKey, std::weak_ptr<const FaceDetector::Impl>>& models_in_use() {
  static std::map<ModelKey, std::weak_ptr<const FaceDetector::Impl>> models;
  return models;
}

// What dlib::get_frontal_face_detector() does, from the bytes its compressed text decodes to (decoded
// at build time: the decoding is the costly part).
std::shared_ptr<const dlib::frontal_face_detector> make_face_detector() {
  const std::span<const unsigned char> bytes = detail::frontal_face_model();
  std::istringstream in(std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  auto detector = std::make_shared<dlib::frontal_face_detector>();
  dlib::deserialize(*detector, in);
  return detector;
}

template <class T>
std::shared_future<T> ready(T value) {
  std::promise<T> p;
  p.set_value(std::move(value));
  return p.get_future().share();
}

}  // namespace

FaceDetector::FaceDetector(const std::filesystem::path& shape_model, Loading loading) {
  std::ifstream in(shape_model, std::ios::binary);
  if (!in)
    throw FormatError(shape_model.string(),
                      "cannot open the dlib 68-point face model (Debian package libdlib-data; or set "
                      "SKINBANK_DLIB_MODEL, or give --landmarks)");
  std::error_code ec;
  ModelKey key{std::filesystem::absolute(shape_model, ec).lexically_normal().string(),
               std::filesystem::file_size(shape_model, ec), 0};
  key.modified = std::int64_t(std::filesystem::last_write_time(shape_model, ec).time_since_epoch().count());
  {
    const std::lock_guard lock(models_mutex);
    auto& models = models_in_use();
    std::erase_if(models, [](const auto& entry) { return entry.second.expired(); });
    if (auto it = models.find(key); it != models.end()) impl_ = it->second.lock();
    if (!impl_) {
      auto impl = std::make_shared<Impl>();
      if (loading == Loading::Background) {
        impl->detector = std::async(std::launch::async, make_face_detector).share();
        impl->predictor =
            std::async(std::launch::async, load_shape_model, std::move(in), shape_model).share();
      } else {
        impl->detector = ready(make_face_detector());
        impl->predictor = ready(load_shape_model(std::move(in), shape_model));
      }
      impl_ = impl;
      models[key] = impl_;
    }
  }
  // Now: a model another detector is still reading in the background is waited for, and its error is
  // this constructor's.
  if (loading == Loading::Now) impl_->predictor.get();
}

FaceDetector::~FaceDetector() = default;
FaceDetector::FaceDetector(FaceDetector&&) noexcept = default;
FaceDetector& FaceDetector::operator=(FaceDetector&&) noexcept = default;

std::vector<FaceDetection> FaceDetector::find_faces(const GreyImage& image, double threshold,
                                                    int upsample) const {
  dlib::array2d<unsigned char> img = to_dlib(image);
  float scale = 1;
  for (int i = 0; i < upsample; ++i) {
    dlib::pyramid_up(img);
    scale *= 2;
  }
  // The detector keeps scratch state while it scans: each call scans with its own copy.
  dlib::frontal_face_detector detector = *impl_->detector.get();
  std::vector<dlib::rect_detection> found;
  detector(img, found, threshold);
  std::vector<FaceDetection> out;
  for (const dlib::rect_detection& d : found) {
    FaceDetection f;
    f.score = d.detection_confidence;
    f.filter = int(d.weight_index);
    f.left = d.rect.left() / scale;
    f.top = d.rect.top() / scale;
    f.right = (d.rect.right() + 1) / scale;
    f.bottom = (d.rect.bottom() + 1) / scale;
    out.push_back(f);
  }
  std::sort(out.begin(), out.end(),
            [](const FaceDetection& a, const FaceDetection& b) { return a.score > b.score; });
  return out;
}

FaceDetection FaceDetector::landmarks(const GreyImage& image, const FaceDetection& box, int readings) const {
  if (image.width == 0 || image.height == 0 || image.pixels.size() != std::size_t(image.width) * image.height)
    throw InvalidInput("face detection: the picture's size does not match its pixels");
  if (!(box.right > box.left && box.bottom > box.top))
    throw InvalidInput("face detection: the face box is empty");
  if (readings < 1 || readings > 64) throw InvalidInput("face detection: readings must be 1 to 64");
  // dlib returns whole pixels. The face and a margin of half its size around it are magnified
  // kMagnify times (bilinear) first, so the points come back to a fraction of a pixel.
  constexpr int kMagnify = 4;
  const float margin = 0.5f * std::max(box.right - box.left, box.bottom - box.top);
  const float x0 = std::floor(box.left - margin), y0 = std::floor(box.top - margin);
  const long w = long(std::ceil(box.right + margin - x0)), h = long(std::ceil(box.bottom + margin - y0));
  dlib::array2d<unsigned char> chip(h * kMagnify, w * kMagnify);
  // The centre of chip pixel (c, r) lies at x0 + (c + 1/2) / kMagnify - 1/2 in the picture's
  // pixel-index coordinates (y likewise): between picture pixels i and i + 1 (clamped to the
  // picture) at fraction f. The same for a whole column or row, so it is found once for each.
  struct Tap {
    std::size_t first, second;
    float f;
  };
  auto taps = [](float origin, long count, std::uint32_t size) {
    std::vector<Tap> t(static_cast<std::size_t>(count));
    for (long k = 0; k < count; ++k) {
      const float x = origin + (float(k) + 0.5f) / kMagnify - 0.5f;
      const long i = long(std::floor(x));
      t[std::size_t(k)] = {std::size_t(std::clamp<long>(i, 0, long(size) - 1)),
                           std::size_t(std::clamp<long>(i + 1, 0, long(size) - 1)), x - float(i)};
    }
    return t;
  };
  const std::vector<Tap> columns = taps(x0, chip.nc(), image.width), rows = taps(y0, chip.nr(), image.height);
  // A picture row's interpolation along x, (1 - fx) * p[i] + fx * p[i + 1] for every chip column, is
  // the same for every chip row that takes that picture row (about 2 * kMagnify of them): found once
  // per picture row, kept while consecutive chip rows use it.
  const std::size_t nc = std::size_t(chip.nc());
  std::array<std::vector<float>, 2> along{std::vector<float>(nc), std::vector<float>(nc)};
  std::array<long, 2> along_row{-1, -1};  // the picture row each holds (-1: none yet)
  // The row's interpolation, in a slot other than the one holding row `keep`.
  auto interpolated_row = [&](long row, long keep) -> const float* {
    for (std::size_t k = 0; k < 2; ++k)
      if (along_row[k] == row) return along[k].data();
    const std::size_t k = along_row[0] == keep           ? 1
                          : along_row[1] == keep         ? 0
                          : along_row[0] <= along_row[1] ? 0
                                                         : 1;
    const std::uint8_t* p = &image.pixels[std::size_t(row) * image.width];
    float* out = along[k].data();
    for (std::size_t c = 0; c < nc; ++c) {
      const Tap& tx = columns[c];
      const float fx = tx.f;
      out[c] = (1 - fx) * float(p[tx.first]) + fx * float(p[tx.second]);
    }
    along_row[k] = row;
    return out;
  };
  for (long r = 0; r < chip.nr(); ++r) {
    const Tap& ty = rows[std::size_t(r)];
    const float fy = ty.f;
    const float* above = interpolated_row(long(ty.first), -2);
    const float* below = interpolated_row(long(ty.second), long(ty.first));
    for (std::size_t c = 0; c < nc; ++c) {
      const float v = (1 - fy) * above[c] + fy * below[c];
      // Rounded half away from zero, as lround does (v is not negative; in double the sum is exact).
      chip[r][long(c)] = static_cast<unsigned char>(double(v) + 0.5);
    }
  }
  // Several readings average the box's moves over a square of one picture pixel (a k x k grid of
  // chip pixels, k the smallest whole number with k * k >= readings, taken in a fixed order): each
  // reading samples other chip pixels, and the mean is steadier than any one.
  const auto predictor = impl_->predictor.get();
  std::array<double, 2 * 68> sum{};
  const int k = int(std::ceil(std::sqrt(double(readings))));
  for (int j = 0; j < readings; ++j) {
    const double dx = readings == 1 ? 0.0 : (double(j % k) + 0.5) / k - 0.5;
    const double dy = readings == 1 ? 0.0 : (double(j / k) + 0.5) / k - 0.5;
    const dlib::drectangle rect((box.left - x0 + dx) * kMagnify, (box.top - y0 + dy) * kMagnify,
                                (box.right - x0 + dx) * kMagnify - 1, (box.bottom - y0 + dy) * kMagnify - 1);
    const dlib::full_object_detection shape = (*predictor)(chip, rect);
    for (unsigned long i = 0; i < 68; ++i) {
      sum[2 * i] += double(shape.part(i).x());
      sum[2 * i + 1] += double(shape.part(i).y());
    }
  }
  FaceDetection out = box;
  for (unsigned long i = 0; i < 68; ++i)
    // A chip pixel index i covers picture [x0 + i / k, x0 + (i + 1) / k); its centre is the point.
    out.points[i] = {x0 + (float(sum[2 * i] / readings) + 0.5f) / kMagnify,
                     y0 + (float(sum[2 * i + 1] / readings) + 0.5f) / kMagnify};
  return out;
}

}  // namespace skinbank::landmarks
