#include "compute/nonrigid_refinement.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "compute/rbf_deformation.h"
#include "core/errors.h"

namespace skinbank {
namespace {

// A flat sheet of unit spacing in the x-y plane, bent isometrically round a cylinder whose axis is
// parallel to y: (x, y, 0) -> (R sin(x / R), y, R (1 - cos(x / R))), x measured from the sheet's middle.
constexpr int kColumns = 21, kRows = 11;
constexpr double kRadius = 6.0;  // the sheet's 20 units bend by 190 degrees

Vec3d bend(const Vec3d& p) {
  const double a = p.x / kRadius;
  return {kRadius * std::sin(a), p.y, kRadius * (1 - std::cos(a))};
}

struct Grid {
  std::vector<Vec3f> vertices;
  std::vector<Tri> faces;
};

//! A grid of columns x rows vertices spaced `step` apart, centred on x = 0, y from 0.
Grid grid(int columns, int rows, double step) {
  Grid g;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c)
      g.vertices.push_back(Vec3f(Vec3d{(c - (columns - 1) / 2.0) * step, r * step, 0}));
  for (int r = 0; r + 1 < rows; ++r)
    for (int c = 0; c + 1 < columns; ++c) {
      const std::uint32_t a = std::uint32_t(r * columns + c), b = a + 1, d = a + std::uint32_t(columns),
                          e = d + 1;
      g.faces.push_back({a, b, e});
      g.faces.push_back({a, e, d});
    }
  return g;
}

struct Bent {
  Grid sheet;                // rest shape
  std::vector<Vec3f> truth;  // the sheet bent onto the cylinder
  Grid scan;                 // the cylinder, finer and a little wider than the sheet
  std::vector<std::uint32_t> features;
  std::vector<Vec3f> targets;
  std::vector<Vec3f> warped;  // the RBF through the features: a space warp, off the skin between them
};

Bent bent_sheet() {
  Bent b;
  b.sheet = grid(kColumns, kRows, 1.0);
  for (const Vec3f& p : b.sheet.vertices) b.truth.push_back(Vec3f(bend(Vec3d(p))));
  b.scan = grid(4 * kColumns + 8, 4 * kRows + 8, 0.25);
  for (Vec3f& p : b.scan.vertices) p = Vec3f(bend(Vec3d(p) - Vec3d{0, 1, 0}));
  // Corners, the middles of the long sides and the centre, as the template's feature points are sparse.
  for (int r : {0, kRows / 2, kRows - 1})
    for (int c : {0, kColumns / 4, kColumns / 2, 3 * kColumns / 4, kColumns - 1})
      b.features.push_back(std::uint32_t(r * kColumns + c));
  std::vector<Vec3d> centers, targets;
  for (const std::uint32_t v : b.features) {
    centers.push_back(Vec3d(b.sheet.vertices[v]));
    targets.push_back(Vec3d(b.truth[v]));
    b.targets.push_back(b.truth[v]);
  }
  RbfOptions flat;  // the centres lie on one plane, which leaves an affine term undetermined
  flat.polynomial = RbfOptions::Polynomial::Constant;
  const RbfInterpolator rbf(centers, targets, flat);
  b.warped.resize(b.sheet.vertices.size());
  rbf.evaluate(b.sheet.vertices, b.warped);
  return b;
}

double mean_distance(const std::vector<Vec3f>& a, const std::vector<Vec3f>& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += norm(Vec3d(a[i]) - Vec3d(b[i]));
  return sum / double(a.size());
}

//! Distance of p to the cylinder's surface (its radius about the axis x = 0, z = R).
double off_cylinder(const Vec3f& p) {
  return std::abs(std::hypot(double(p.x), double(p.z) - kRadius) - kRadius);
}

TEST(NonrigidRefinement, ABentSheetKeepsItsPointsOnTheirPlaceOfTheSurface) {
  // The RBF through 15 points of a sheet bent round a cylinder puts the points between them off the
  // surface and along it; projecting them onto the surface would leave them slid. The refinement with
  // the flat sheet as rest shape brings them to where the isometric bend puts them.
  const Bent b = bent_sheet();
  const TriangleScene scan(b.scan.vertices, b.scan.faces);
  const NonrigidResult r =
      refine_nonrigid(b.sheet.vertices, b.warped, b.sheet.faces, b.features, b.targets, scan);
  const double before = mean_distance(b.warped, b.truth), after = mean_distance(r.vertices, b.truth);
  EXPECT_GT(before, 0.1) << "the RBF alone is off";
  EXPECT_LT(after, 0.3 * before) << "before " << before << ", after " << after;
  // Projected onto the surface (to the closest point), the RBF's vertices stay slid along it.
  std::vector<Vec3f> projected = b.warped;
  for (Vec3f& p : projected) {
    const double a = std::atan2(double(p.x), kRadius - double(p.z));
    p = Vec3f(Vec3d{kRadius * std::sin(a), double(p.y), kRadius * (1 - std::cos(a))});
  }
  EXPECT_GT(mean_distance(projected, b.truth), 3 * after);
  double off = 0;
  for (const Vec3f& p : r.vertices) off += off_cylinder(p);
  EXPECT_LT(off / double(r.vertices.size()), 0.05) << "mean distance to the surface";
  EXPECT_LT(r.feature_rms, 0.05);
  EXPECT_GT(r.pulled, r.vertices.size() / 2);
}

TEST(NonrigidRefinement, WithoutAScanWithinReachOnlyTheFeaturesAndTheRestShapeDecide) {
  // The scan moved far away: no vertex is pulled, the features still are held, and the sheet keeps
  // its rest shape's form (an ARAP deformation through the features alone, smooth between them).
  Bent b = bent_sheet();
  for (Vec3f& p : b.scan.vertices) p = p + Vec3f{0, 0, 100};
  const TriangleScene scan(b.scan.vertices, b.scan.faces);
  const NonrigidResult r =
      refine_nonrigid(b.sheet.vertices, b.warped, b.sheet.faces, b.features, b.targets, scan);
  EXPECT_EQ(r.pulled, 0u);
  EXPECT_LT(r.feature_rms, 0.05);
  // Edge lengths come nearer the sheet's spacing than the RBF's space warp leaves them.
  const auto stretch = [&](const std::vector<Vec3f>& v) {
    double sum = 0;
    for (const Tri& t : b.sheet.faces)
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t i = t[k], j = t[(k + 1) % 3];
        sum += std::abs(norm(Vec3d(v[i]) - Vec3d(v[j])) /
                            norm(Vec3d(b.sheet.vertices[i]) - Vec3d(b.sheet.vertices[j])) -
                        1);
      }
    return sum / double(3 * b.sheet.faces.size());
  };
  EXPECT_LT(stretch(r.vertices), 0.5 * stretch(b.warped));
}

TEST(NonrigidRefinement, RefusesMismatchedInputs) {
  const Bent b = bent_sheet();
  const TriangleScene scan(b.scan.vertices, b.scan.faces);
  const std::vector<Vec3f> short_rest(b.sheet.vertices.begin(), b.sheet.vertices.end() - 1);
  EXPECT_THROW(refine_nonrigid(short_rest, b.warped, b.sheet.faces, b.features, b.targets, scan),
               InvalidInput);
  const std::vector<std::uint32_t> out_of_range{std::uint32_t(b.warped.size())};
  const std::vector<Vec3f> one{Vec3f{}};
  EXPECT_THROW(refine_nonrigid(b.sheet.vertices, b.warped, b.sheet.faces, out_of_range, one, scan),
               InvalidInput);
  NonrigidOptions o;
  o.iterations = 0;
  EXPECT_THROW(refine_nonrigid(b.sheet.vertices, b.warped, b.sheet.faces, b.features, b.targets, scan, o),
               InvalidInput);
}

}  // namespace
}  // namespace skinbank
