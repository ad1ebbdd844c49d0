#pragma once
// Learning the detector's correction (landmarks::detector_bias): from faces whose 68 points are
// annotated, the annotated point minus the found one in the face's frame, as a mean plus a linear
// function of the found shape's first principal modes (ridge regression on the modes' weights, each
// weight in units of its mode's standard deviation). Written as compute/landmarks/detector_bias.inc.
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <stdexcept>
#include <vector>

#include "compute/landmarks/image_landmarks.h"

namespace skinbank::bench {

struct BiasSample {
  std::array<double, landmarks::kShapeValues> shape{};  //!< landmarks::shape_descriptor of the points found
  std::array<Vec3f, landmarks::kPoints> target{};       //!< annotated minus found, face frame
};

struct BiasModel {
  int modes = 0;
  Eigen::VectorXd mean;          //!< of the shapes
  Eigen::MatrixXd vectors;       //!< kShapeValues x modes, unit columns
  Eigen::VectorXd scale, limit;  //!< per mode: standard deviation, largest |weight| learned from
  Eigen::MatrixXd coefficients;  //!< (modes + 1) x (3 * kPoints)

  std::array<Vec3f, landmarks::kPoints> apply(
      const std::array<double, landmarks::kShapeValues>& shape) const {
    Eigen::VectorXd w(modes + 1);
    w(0) = 1;
    const Eigen::Map<const Eigen::VectorXd> d(shape.data(), landmarks::kShapeValues);
    for (int k = 0; k < modes; ++k)
      w(k + 1) = std::clamp((d - mean).dot(vectors.col(k)) / scale(k), -limit(k), limit(k));
    const Eigen::VectorXd b = coefficients.transpose() * w;
    std::array<Vec3f, landmarks::kPoints> out{};
    for (int i = landmarks::kFirstInner; i < landmarks::kPoints; ++i)
      out[std::size_t(i)] = Vec3f{float(b(3 * i)), float(b(3 * i + 1)), float(b(3 * i + 2))};
    return out;
  }
};

//! `modes` principal modes of the samples' shapes; coefficients by ridge regression with `ridge`
//! times the sample count on the modes' terms (the mean's is free).
inline BiasModel learn_bias(const std::vector<const BiasSample*>& samples, int modes, double ridge) {
  const int n = int(samples.size()), m = landmarks::kShapeValues;
  if (n < 2) throw std::runtime_error("learning the detector's correction: fewer than 2 faces");
  BiasModel model;
  model.modes = std::min(modes, n - 1);
  Eigen::MatrixXd shapes(n, m), targets(n, 3 * landmarks::kPoints);
  for (int s = 0; s < n; ++s) {
    for (int j = 0; j < m; ++j) shapes(s, j) = samples[std::size_t(s)]->shape[std::size_t(j)];
    for (int i = 0; i < landmarks::kPoints; ++i) {
      const Vec3f& t = samples[std::size_t(s)]->target[std::size_t(i)];
      targets(s, 3 * i) = t.x, targets(s, 3 * i + 1) = t.y, targets(s, 3 * i + 2) = t.z;
    }
  }
  model.mean = shapes.colwise().mean().transpose();
  const Eigen::MatrixXd centred = shapes.rowwise() - model.mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(centred.transpose() * centred / double(n));
  model.vectors.resize(m, model.modes);
  model.scale.resize(model.modes);
  model.limit.resize(model.modes);
  Eigen::MatrixXd features(n, model.modes + 1);
  features.col(0).setOnes();
  for (int k = 0; k < model.modes; ++k) {
    const int c = m - 1 - k;  // eigenvalues ascend
    model.vectors.col(k) = eigen.eigenvectors().col(c);
    model.scale(k) = std::sqrt(std::max(eigen.eigenvalues()(c), 1e-12));
    features.col(k + 1) = centred * model.vectors.col(k) / model.scale(k);
    model.limit(k) = features.col(k + 1).cwiseAbs().maxCoeff();
  }
  Eigen::MatrixXd normal = features.transpose() * features;
  for (int k = 1; k <= model.modes; ++k) normal(k, k) += ridge * double(n);
  model.coefficients = normal.ldlt().solve(features.transpose() * targets);
  return model;
}

//! The model as the rows compute/landmarks/detector_bias.inc holds.
inline void write_bias_table(const BiasModel& model, std::ostream& out) {
  const int m = landmarks::kShapeValues;
  char number[32];
  auto list = [&](const auto& value, int count, const char* suffix) {
    std::string text = "{";
    for (int j = 0; j < count; ++j) {
      std::snprintf(number, sizeof number, "%s%.6g%s", j ? ", " : "", double(value(j)), suffix);
      text += number;
    }
    return text + "}";
  };
  out << "// Written by benchmarks/landmark_accuracy --learn-bias (see detector_bias() in "
         "image_landmarks.h).\n"
      << "constexpr int kBiasModes = " << model.modes << ";\n"
      << "constexpr std::array<double, kShapeValues> kBiasMean" << list(model.mean, m, "") << ";\n"
      << "constexpr std::array<std::array<double, kShapeValues>, kBiasModes> kBiasModeVectors"
      << (model.modes ? "{{\n" : "{};\n");
  for (int k = 0; k < model.modes; ++k)
    out << "    " << list([&](int j) { return model.vectors(j, k); }, m, "") << ",\n";
  out << (model.modes ? "}};\n" : "") << "constexpr std::array<double, kBiasModes> kBiasModeScale"
      << list(model.scale, model.modes, "") << ";\n"
      << "constexpr std::array<double, kBiasModes> kBiasModeLimit" << list(model.limit, model.modes, "")
      << ";\n"
      << "// Per point of the 68 (x, y, z in the face's frame, eye-mouth units): the mean, then each "
         "mode's.\n"
      << "constexpr std::array<std::array<double, 3 * kPoints>, kBiasModes + 1> kBiasCoefficients{{\n";
  for (int k = 0; k <= model.modes; ++k)
    out << "    " << list([&](int j) { return model.coefficients(k, j); }, 3 * landmarks::kPoints, "")
        << ",\n";
  out << "}};\n";
}

}  // namespace skinbank::bench
