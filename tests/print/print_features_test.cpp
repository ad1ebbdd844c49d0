// The smallest feature a print keeps. A 12 x 6 mm relief carries ridges and grooves 0.2 mm
// high/deep of widths 0.05 to 0.8 mm; it is printed as a solid relief and as a 1.5 mm shell at a
// 0.05 mm voxel, and the height of every feature is measured on the printed surface. The figures are
// printed (they are the "smallest feature kept" of the closing report) and asserted:
//  - solid: the top of the print is the surface itself at voxel resolution, so ridges and grooves of
//    4 voxels (0.2 mm) and wider keep at least 70% of their height;
//  - shell: the outer wall is the surface offset by half the thickness (0.75 mm): ridges survive (an
//    offset keeps a bump's height), grooves narrower than the offset are bridged on the outside (the
//    inner wall keeps them, mirrored).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "compute/print/print_check.h"
#include "compute/print/printable_mesh.h"

namespace skinbank::print {
namespace {

constexpr double kPi = 3.14159265358979;
constexpr double kHeight = 0.2;  // mm
const std::vector<double> kWidths{0.05, 0.1, 0.2, 0.4, 0.8};

// Ridge k at x = 1 + 1.1 k (mm), groove k at x = 6.5 + 1.1 k; raised-cosine profiles of full width w.
double ridge_x(std::size_t k) { return 1.0 + 1.1 * double(k); }
double groove_x(std::size_t k) { return 6.5 + 1.1 * double(k); }

double relief(double x) {
  double z = 0;
  for (std::size_t k = 0; k < kWidths.size(); ++k) {
    const double w = kWidths[k];
    const double dr = std::abs(x - ridge_x(k)), dg = std::abs(x - groove_x(k));
    if (dr < w / 2) z += kHeight * 0.5 * (1 + std::cos(2 * kPi * dr / w));
    if (dg < w / 2) z -= kHeight * 0.5 * (1 + std::cos(2 * kPi * dg / w));
  }
  return z;
}

// A 12 x 6 mm height field sampled every 0.01 mm across x (the features) and 0.1 mm along y.
Mesh relief_mesh() {
  Mesh m;
  const int nx = 1200, ny = 60;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = 12.0 * i / nx, y = 6.0 * j / ny;
      m.vertices.push_back({float(x), float(y), float(relief(x))});
    }
  const auto at = [&](int i, int j) { return std::uint32_t(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      m.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return m;
}

// Height of each feature on the printed top surface: the extreme z of top vertices within half a
// feature width (at least a voxel) of its centre, against the median z of the flat parts, over the
// middle of the relief (away from the rims).
struct Kept {
  std::vector<double> ridge, groove;  // fraction of kHeight kept
};

Kept measure(const Mesh& printed, double top_threshold, double voxel) {
  std::vector<float> flat;
  for (const Vec3f& p : printed.vertices) {
    if (p.z < top_threshold || p.y < 2 || p.y > 4) continue;
    bool near_feature = false;
    for (std::size_t k = 0; k < kWidths.size(); ++k)
      near_feature = near_feature || std::abs(p.x - ridge_x(k)) < 0.5 || std::abs(p.x - groove_x(k)) < 0.5;
    if (!near_feature && p.x > 0.5 && p.x < 11.5) flat.push_back(p.z);
  }
  EXPECT_GT(flat.size(), 100u);
  std::nth_element(flat.begin(), flat.begin() + std::ptrdiff_t(flat.size() / 2), flat.end());
  const double base = flat[flat.size() / 2];
  Kept kept;
  for (std::size_t k = 0; k < kWidths.size(); ++k) {
    const double reach = std::max(kWidths[k] / 2, voxel);
    double hi = base, lo = base;
    for (const Vec3f& p : printed.vertices) {
      if (p.z < top_threshold || p.y < 2 || p.y > 4) continue;
      if (std::abs(p.x - ridge_x(k)) <= reach) hi = std::max(hi, double(p.z));
      if (std::abs(p.x - groove_x(k)) <= reach) lo = std::min(lo, double(p.z));
    }
    kept.ridge.push_back((hi - base) / kHeight);
    kept.groove.push_back((base - lo) / kHeight);
  }
  return kept;
}

void expect_printable(const Mesh& m) {
  const PrintCheck c = check_printable(m);
  EXPECT_TRUE(c.printable()) << "boundary " << c.boundary_edges << " nonmanifold " << c.nonmanifold_edges
                             << " misoriented " << c.misoriented_edges << " degenerate "
                             << c.degenerate_triangles << " self-intersecting " << c.self_intersections
                             << " volume " << c.volume;
}

void report(const char* mode, const Kept& k) {
  std::printf("%s: feature width (mm) / ridge height kept / groove depth kept\n", mode);
  for (std::size_t i = 0; i < kWidths.size(); ++i)
    std::printf("  %.2f  %3.0f%%  %3.0f%%\n", kWidths[i], 100 * k.ridge[i], 100 * k.groove[i]);
}

TEST(PrintFeatures, SolidKeepsFeaturesOfFourVoxelsAndWider) {
  PrintOptions o;
  o.mode = PrintMode::Solid;
  o.voxel_mm = 0.05;
  o.base_plate_mm = 1.0;
  const PrintResult r = make_printable(relief_mesh(), o);
  expect_printable(r.mesh);
  const Kept k = measure(r.mesh, -0.5f, o.voxel_mm);  // the top: everything above the plate's middle
  report("solid, voxel 0.05 mm", k);
  for (std::size_t i = 0; i < kWidths.size(); ++i) {
    if (kWidths[i] < 4 * o.voxel_mm) continue;
    EXPECT_GE(k.ridge[i], 0.7) << "ridge " << kWidths[i];
    EXPECT_GE(k.groove[i], 0.7) << "groove " << kWidths[i];
    EXPECT_LE(k.ridge[i], 1.2) << "ridge " << kWidths[i];
  }
}

TEST(PrintFeatures, ShellKeepsRidgesAndBridgesGroovesNarrowerThanItsThickness) {
  PrintOptions o;
  o.mode = PrintMode::Shell;
  o.voxel_mm = 0.05;
  o.shell_mm = 1.5;
  const PrintResult r = make_printable(relief_mesh(), o);
  expect_printable(r.mesh);
  const Kept k = measure(r.mesh, 0.3f, o.voxel_mm);  // the outer wall, 0.75 mm above the surface
  report("shell 1.5 mm, voxel 0.05 mm (outer wall)", k);
  for (std::size_t i = 0; i < kWidths.size(); ++i) {
    if (kWidths[i] >= 4 * o.voxel_mm) {
      EXPECT_GE(k.ridge[i], 0.7) << "ridge " << kWidths[i];
    }
    // A groove narrower than the wall's half-thickness (the offset) is bridged: little of its depth
    // shows outside.
    if (kWidths[i] < 0.5 * o.shell_mm) {
      EXPECT_LT(k.groove[i], 0.5) << "groove " << kWidths[i];
    }
  }
}

}  // namespace
}  // namespace skinbank::print
