#include "compute/landmarks/detail/shape_model.h"

#include <dlib/image_processing.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "compute/landmarks/face_detector.h"
#include "core/errors.h"
#include "tests/common/test_data.h"

namespace skinbank::landmarks::detail {
namespace {

// dlib::shape_predictor keeps its members private; its serialization writes them in order, so two
// models with equal serializations hold the same members. The reader's model is serialized the way
// dlib serializes its own (version, initial shape, forests, anchors, offsets).
std::string serialized(const ShapeModel& m) {
  std::ostringstream out;
  dlib::serialize(int(1), out);
  dlib::serialize(m.initial_shape, out);
  dlib::serialize(m.forests, out);
  dlib::serialize(m.anchor_idx, out);
  dlib::serialize(m.deltas, out);
  return out.str();
}

std::string serialized(const dlib::shape_predictor& p) {
  std::ostringstream out;
  dlib::serialize(p, out);
  return out.str();
}

ShapeModel read(const std::string& bytes) {
  std::istringstream in(bytes);
  return read_shape_model(in);
}

std::string read_error(const std::string& bytes) {
  try {
    read(bytes);
  } catch (const ShapeModelError& e) {
    return "byte " + std::to_string(e.byte) + ": " + e.problem;
  }
  return "no error";
}

// A small model of 3 points and 2 cascades, made by dlib's own constructor: trees of depth 1 and 2
// over the cascade's 4 pixels.
dlib::matrix<float, 0, 1> small_initial_shape() {
  dlib::matrix<float, 0, 1> initial(6);
  initial = 0.25f, 0.3f, 0.75f, 0.3f, 0.5f, 0.8f;
  return initial;
}

dlib::shape_predictor small_model(unsigned long split_pixel = 3, std::size_t leaves_of_second = 4) {
  const dlib::matrix<float, 0, 1> initial = small_initial_shape();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  auto leaf = [&] {
    dlib::matrix<float, 0, 1> l(6);
    for (long i = 0; i < 6; ++i) l(i) = u(rng) * 0.1f;
    return l;
  };
  std::vector<std::vector<dlib::impl::regression_tree>> forests(2);
  std::vector<std::vector<dlib::vector<float, 2>>> pixels(2);
  for (int c = 0; c < 2; ++c) {
    for (int p = 0; p < 4; ++p) pixels[c].emplace_back(0.5f + u(rng), 0.5f + u(rng));
    dlib::impl::regression_tree one;
    one.splits.push_back({0, 1, 3.5f});
    one.leaf_values = {leaf(), leaf()};
    dlib::impl::regression_tree two;
    two.splits = {{2, split_pixel, -1.0f}, {1, 0, 2.0f}, {3, 2, 0.0f}};
    for (std::size_t i = 0; i < leaves_of_second; ++i) two.leaf_values.push_back(leaf());
    forests[c] = {one, two};
  }
  return dlib::shape_predictor(initial, forests, pixels);
}

TEST(ShapeModel, ReadsTheMembersDlibReadsAndPredictsDlibsPointsOnASmallModel) {
  const dlib::shape_predictor dlib_model = small_model();
  const std::string bytes = serialized(dlib_model);
  const ShapeModel ours = read(bytes);
  EXPECT_EQ(ours.num_parts(), 3u);
  EXPECT_EQ(serialized(ours), bytes);
  dlib::array2d<unsigned char> img(120, 160);
  std::mt19937 rng(3);
  for (long r = 0; r < img.nr(); ++r)
    for (long c = 0; c < img.nc(); ++c) img[r][c] = static_cast<unsigned char>(rng() & 0xFF);
  for (int i = 0; i < 30; ++i) {
    const long x = long(rng() % 80), y = long(rng() % 50);
    const dlib::rectangle rect(x, y, x + 40 + long(rng() % 30), y + 40 + long(rng() % 30));
    const auto theirs = dlib_model(img, rect), mine = ours(img, rect);
    ASSERT_EQ(mine.num_parts(), theirs.num_parts());
    for (unsigned long p = 0; p < theirs.num_parts(); ++p) EXPECT_EQ(mine.part(p), theirs.part(p));
  }
}

// The installed 68-point model: every member as dlib reads it (compared through the serialization of
// both), and the same points on a textured picture for many boxes. The points dlib returns are whole
// pixels; FaceDetector reads them on a magnified chip, so a difference in the model would show.
TEST(ShapeModel, ReadsTheInstalledModelAsDlibDoesAndPredictsTheSamePoints) {
  const auto path = default_shape_model();
  dlib::shape_predictor dlib_model;
  {
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(in) << path;
    dlib::deserialize(dlib_model, in);
  }
  std::ifstream in(path, std::ios::binary);
  const ShapeModel ours = read_shape_model(in);
  EXPECT_EQ(ours.num_parts(), 68u);
  EXPECT_EQ(ours.forests.size(), 15u);
  EXPECT_TRUE(serialized(ours) == serialized(dlib_model));

  dlib::array2d<unsigned char> img(400, 400);
  for (long r = 0; r < img.nr(); ++r)
    for (long c = 0; c < img.nc(); ++c)
      img[r][c] =
          static_cast<unsigned char>(128 + 60 * std::sin(c * 0.05) * std::cos(r * 0.07) + (r * c) % 31);
  std::mt19937 rng(11);
  for (int i = 0; i < 40; ++i) {
    const long x = long(rng() % 150), y = long(rng() % 150), side = 80 + long(rng() % 150);
    const dlib::rectangle rect(x, y, x + side, y + side);
    const auto theirs = dlib_model(img, rect), mine = ours(img, rect);
    for (unsigned long p = 0; p < 68; ++p)
      ASSERT_EQ(mine.part(p), theirs.part(p)) << "box " << i << " point " << p;
  }
}

TEST(ShapeModel, RefusesAFileThatEndsEarlyGoesOnOrIsNotAModelSayingWhere) {
  const std::string bytes = serialized(small_model());
  EXPECT_NE(read_error(bytes.substr(0, bytes.size() - 3)).find("ends before the model does"),
            std::string::npos);
  EXPECT_NE(read_error(bytes.substr(0, 1)).find("ends before the model does"), std::string::npos);
  EXPECT_NE(read_error("").find("ends before the model does"), std::string::npos);
  EXPECT_NE(
      read_error(bytes + '\x01').find("byte " + std::to_string(bytes.size()) + ": the file goes on after"),
      std::string::npos)
      << read_error(bytes + '\x01');
  // Text: 't' reads as a four-byte version number.
  EXPECT_NE(read_error("this is not a dlib shape predictor").find("not 1"), std::string::npos)
      << read_error("this is not a dlib shape predictor");
  // A count of 2^56 cascades runs into the file's end instead of allocating them.
  std::ostringstream head;
  dlib::serialize(int(1), head);
  dlib::serialize(small_initial_shape(), head);
  dlib::serialize(static_cast<unsigned long>(1) << 56, head);
  EXPECT_NE(read_error(head.str()).find("ends before the model does"), std::string::npos)
      << read_error(head.str());
  // So does a column of 2^40 rows, refused by its size.
  std::ostringstream column;
  dlib::serialize(int(1), column);
  dlib::serialize(-(1L << 40), column);
  dlib::serialize(-1L, column);
  EXPECT_NE(read_error(column.str())
                .find("byte 2: not a dlib shape model: the initial shape is a 1099511627776 x 1"),
            std::string::npos)
      << read_error(column.str());
}

// dlib takes a model's indices on trust and reads outside its arrays when they are wrong; the reader
// refuses such a model.
TEST(ShapeModel, RefusesAModelWhoseSplitsOrLeavesDoNotFitItsArrays) {
  const std::string far_pixel = read_error(serialized(small_model(4)));
  EXPECT_NE(far_pixel.find("a split of cascade 0 compares pixel 4 of its 4"), std::string::npos) << far_pixel;
  const std::string missing_leaf = read_error(serialized(small_model(3, 3)));
  EXPECT_NE(missing_leaf.find("a tree of 3 splits has 3 leaves"), std::string::npos) << missing_leaf;
  const std::string extra_leaves = read_error(serialized(small_model(3, 8)));
  EXPECT_NE(extra_leaves.find("a tree of 3 splits has 8 leaves"), std::string::npos) << extra_leaves;
}

// FaceDetector's error names the file and the byte.
TEST(ShapeModel, ADamagedModelFileIsAnErrorNamingTheFileAndTheByte) {
  const std::string bytes = serialized(small_model(4));
  skinbank::testing::TempDir dir;
  const auto path = dir / "model.dat";
  std::ofstream(path, std::ios::binary) << bytes;
  try {
    FaceDetector d(path);
    ADD_FAILURE() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ": byte "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("compares pixel 4"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace skinbank::landmarks::detail
