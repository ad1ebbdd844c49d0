#pragma once
// Named regions of the face template (nose, chin, brow, cheeks, mouth, eyes, jaw) for steerable
// exaggeration (paper 000 section 6 exaggerates the whole face by one factor; here each region has its
// own). A region is a set of template vertices grown from the template's feature points: a
// multi-source Dijkstra over the template's edges (edge length = Euclidean length) gives every vertex
// its geodesically nearest feature point, and the vertex joins that point's region when it is within
// the growth radius; the rest of the face is "default". Weights get a smooth falloff at region borders
// by averaging the regions' indicator functions with a compact geodesic kernel, so they form a
// partition of unity (equal weights everywhere give exactly that weight).
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "core/types.h"

namespace skinbank {

//! The name of the vertices outside every region.
inline constexpr const char* kDefaultRegion = "default";

struct FaceRegions {
  std::size_t template_vertices = 0;
  double falloff = 0;              //!< kernel radius of the border falloff, template units (0 = hard borders)
  std::vector<std::string> names;  //!< region names, in order
  std::vector<std::vector<std::uint32_t>> members;  //!< per region, sorted template vertex indices (disjoint)
};

struct RegionSeed {
  std::string region;
  std::vector<std::string> feature_points;  //!< names of template feature points
};

//! nose, chin, brow, cheeks, mouth, eyes, jaw from the feature-point names of
//! shared/data/canonical_face_landmarks.csv.
std::vector<RegionSeed> default_region_seeds();

struct RegionGrowthOptions {
  double radius = 0.12;   //!< largest geodesic distance from a seed, fraction of the template's diagonal
  double falloff = 0.08;  //!< border falloff kernel radius, fraction of the template's diagonal
};

//! Grows the regions on the template. Seeds naming a feature point the template does not have are
//! skipped; a region with no seed left is an error.
//! \throw InvalidInput on a feature vertex out of range, a region without seeds, or a bad option.
FaceRegions grow_face_regions(const Mesh& template_mesh, std::span<const std::string> feature_names,
                              std::span<const std::uint32_t> feature_vertices,
                              std::span<const RegionSeed> seeds, const RegionGrowthOptions& options = {});

//! Checks that regions fit the template (vertex counts, indices, disjointness, finite falloff).
//! \throw InvalidInput naming the problem.
void validate_face_regions(const FaceRegions& regions, std::size_t template_vertices);

//! Geodesic (edge-graph) distances from the sources, up to `limit` (farther vertices get +inf).
std::vector<double> geodesic_distances(const Mesh& mesh, std::span<const std::uint32_t> sources,
                                       double limit = INFINITY);

//! One weight per template vertex: the named regions' weights (unnamed regions and the vertices
//! outside every region take `weights["default"]`, 1 when absent), blended across borders by the
//! falloff kernel. \throw InvalidInput for a weight naming no region or a non-finite weight.
std::vector<double> region_weights(const Mesh& template_mesh, const FaceRegions& regions,
                                   const std::map<std::string, double>& weights);

}  // namespace skinbank
