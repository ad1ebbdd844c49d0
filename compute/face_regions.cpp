#include "compute/face_regions.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <set>

#include "core/errors.h"

namespace skinbank {
namespace {

struct Adjacency {
  std::vector<std::uint32_t> offsets, neighbours;
  std::vector<double> lengths;
};

Adjacency adjacency(const Mesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  std::vector<std::vector<std::uint32_t>> lists(n);
  for (const Tri& t : mesh.faces)
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = t[e], b = t[(e + 1) % 3];
      if (a >= n || b >= n) throw InvalidInput("face regions: template face index out of range");
      lists[a].push_back(b);
      lists[b].push_back(a);
    }
  Adjacency adj;
  adj.offsets.push_back(0);
  for (std::size_t v = 0; v < n; ++v) {
    std::sort(lists[v].begin(), lists[v].end());
    lists[v].erase(std::unique(lists[v].begin(), lists[v].end()), lists[v].end());
    for (std::uint32_t u : lists[v]) {
      adj.neighbours.push_back(u);
      adj.lengths.push_back(norm(Vec3d(mesh.vertices[u]) - Vec3d(mesh.vertices[v])));
    }
    adj.offsets.push_back(std::uint32_t(adj.neighbours.size()));
  }
  return adj;
}

//! Multi-source Dijkstra; `label[s]` of each source spreads to the vertices it reaches first.
void dijkstra(const Adjacency& adj, std::span<const std::uint32_t> sources,
              std::span<const int> source_labels, double limit, std::vector<double>& dist,
              std::vector<int>& label) {
  const std::size_t n = adj.offsets.size() - 1;
  dist.assign(n, INFINITY);
  label.assign(n, -1);
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const std::uint32_t s = sources[i];
    if (s >= n) throw InvalidInput("geodesic distances: source vertex out of range");
    if (dist[s] == 0) continue;  // the first source listed wins a shared vertex
    dist[s] = 0;
    label[s] = source_labels.empty() ? 0 : source_labels[i];
    heap.push({0.0, s});
  }
  while (!heap.empty()) {
    const auto [d, v] = heap.top();
    heap.pop();
    if (d > dist[v]) continue;
    for (std::uint32_t k = adj.offsets[v]; k < adj.offsets[v + 1]; ++k) {
      const std::uint32_t u = adj.neighbours[k];
      const double du = d + adj.lengths[k];
      if (du < dist[u] && du <= limit) {
        dist[u] = du;
        label[u] = label[v];
        heap.push({du, u});
      }
    }
  }
}

double diagonal(const Mesh& mesh) {
  Box3f box;
  for (const Vec3f& p : mesh.vertices) box.add(p);
  return box.diagonal();
}

}  // namespace

std::vector<RegionSeed> default_region_seeds() {
  return {
      {"nose", {"nasion", "nose_tip", "pronasale_low", "subnasale", "alar_right", "alar_left"}},
      {"chin", {"chin", "chin_right", "chin_left", "mentolabial"}},
      {"brow",
       {"glabella", "brow_outer_right", "brow_mid_right", "brow_inner_right", "brow_inner_left",
        "brow_mid_left", "brow_outer_left"}},
      {"cheeks", {"cheek_right", "cheek_left"}},
      {"mouth",
       {"mouth_corner_right", "mouth_corner_left", "lip_upper_outer", "lip_upper_inner", "lip_lower_inner",
        "lip_lower_outer"}},
      {"eyes",
       {"eye_outer_right", "eye_inner_right", "eye_upper_right", "eye_lower_right", "eye_inner_left",
        "eye_outer_left", "eye_upper_left", "eye_lower_left"}},
      {"jaw", {"jaw_right", "jaw_left", "jaw_mid_right", "jaw_mid_left"}},
  };
}

std::vector<double> geodesic_distances(const Mesh& mesh, std::span<const std::uint32_t> sources,
                                       double limit) {
  std::vector<double> dist;
  std::vector<int> label;
  dijkstra(adjacency(mesh), sources, {}, limit, dist, label);
  return dist;
}

FaceRegions grow_face_regions(const Mesh& template_mesh, std::span<const std::string> feature_names,
                              std::span<const std::uint32_t> feature_vertices,
                              std::span<const RegionSeed> seeds, const RegionGrowthOptions& options) {
  if (feature_names.size() != feature_vertices.size())
    throw InvalidInput("face regions: feature point names and vertices differ in count");
  if (!(options.radius > 0) || !std::isfinite(options.radius) || !(options.falloff >= 0) ||
      !std::isfinite(options.falloff))
    throw InvalidInput("face regions: radius must be > 0 and falloff >= 0");
  const std::size_t n = template_mesh.vertices.size();
  FaceRegions out;
  out.template_vertices = n;
  const double diag = diagonal(template_mesh);
  out.falloff = options.falloff * diag;
  std::vector<std::uint32_t> sources;
  std::vector<int> labels;
  std::set<std::string> seen;
  for (const RegionSeed& seed : seeds) {
    if (seed.region == kDefaultRegion || !seen.insert(seed.region).second)
      throw InvalidInput("face regions: region name '" + seed.region + "' is reserved or repeated");
    const int label = int(out.names.size());
    std::size_t found = 0;
    for (const std::string& name : seed.feature_points) {
      const auto it = std::find(feature_names.begin(), feature_names.end(), name);
      if (it == feature_names.end()) continue;
      const std::uint32_t v = feature_vertices[std::size_t(it - feature_names.begin())];
      if (v >= n) throw InvalidInput("face regions: feature point '" + name + "' is out of range");
      sources.push_back(v);
      labels.push_back(label);
      ++found;
    }
    if (found == 0)
      throw InvalidInput("face regions: no feature point of region '" + seed.region + "' is in the template");
    out.names.push_back(seed.region);
  }
  std::vector<double> dist;
  std::vector<int> label;
  dijkstra(adjacency(template_mesh), sources, labels, options.radius * diag, dist, label);
  out.members.resize(out.names.size());
  for (std::uint32_t v = 0; v < n; ++v)
    if (label[v] >= 0) out.members[std::size_t(label[v])].push_back(v);
  return out;
}

void validate_face_regions(const FaceRegions& regions, std::size_t template_vertices) {
  if (regions.template_vertices != template_vertices)
    throw InvalidInput("regions are for a template of " + std::to_string(regions.template_vertices) +
                       " vertices, this one has " + std::to_string(template_vertices));
  if (!std::isfinite(regions.falloff) || regions.falloff < 0)
    throw InvalidInput("regions: falloff must be finite and >= 0");
  if (regions.names.size() != regions.members.size())
    throw InvalidInput("regions: names and vertex sets differ in count");
  std::vector<char> taken(template_vertices, 0);
  std::set<std::string> names;
  for (std::size_t r = 0; r < regions.names.size(); ++r) {
    if (regions.names[r].empty() || regions.names[r] == kDefaultRegion ||
        !names.insert(regions.names[r]).second)
      throw InvalidInput("regions: region name '" + regions.names[r] + "' is empty, reserved or repeated");
    for (std::uint32_t v : regions.members[r]) {
      if (v >= template_vertices)
        throw InvalidInput("regions: region '" + regions.names[r] + "' names vertex " + std::to_string(v) +
                           " of a template of " + std::to_string(template_vertices));
      if (taken[v]++) throw InvalidInput("regions: vertex " + std::to_string(v) + " is in two regions");
    }
  }
}

std::vector<double> region_weights(const Mesh& template_mesh, const FaceRegions& regions,
                                   const std::map<std::string, double>& weights) {
  const std::size_t n = template_mesh.vertices.size();
  validate_face_regions(regions, n);
  double fallback = 1;
  for (const auto& [name, w] : weights) {
    if (!std::isfinite(w)) throw InvalidInput("weight of '" + name + "' is not finite");
    if (name == kDefaultRegion) {
      fallback = w;
      continue;
    }
    if (std::find(regions.names.begin(), regions.names.end(), name) == regions.names.end()) {
      std::string known;
      for (const std::string& r : regions.names) known += r + ", ";
      throw InvalidInput("no region named '" + name + "' (regions: " + known + kDefaultRegion + ")");
    }
  }
  std::vector<double> hard(n, fallback);
  for (std::size_t r = 0; r < regions.names.size(); ++r)
    if (const auto it = weights.find(regions.names[r]); it != weights.end())
      for (std::uint32_t v : regions.members[r]) hard[v] = it->second;
  if (regions.falloff == 0) return hard;

  // Lumped vertex areas (a third of each incident triangle) make the average independent of how
  // densely the template is meshed at a border.
  std::vector<double> area(n, 0);
  for (const Tri& t : template_mesh.faces) {
    const Vec3d a(template_mesh.vertices[t[0]]), b(template_mesh.vertices[t[1]]),
        c(template_mesh.vertices[t[2]]);
    const double third = norm(cross(b - a, c - a)) / 6;
    for (std::uint32_t v : t) area[v] += third;
  }
  const Adjacency adj = adjacency(template_mesh);
  const double h = regions.falloff;
  std::vector<double> out(n), dist;
  std::vector<int> label;
  for (std::uint32_t v = 0; v < n; ++v) {
    const std::uint32_t source[1] = {v};
    dijkstra(adj, source, {}, h, dist, label);
    double sum = 0, weighted = 0;
    for (std::uint32_t u = 0; u < n; ++u) {
      if (!(dist[u] < h)) continue;
      const double t = dist[u] / h, k = (1 - t * t) * (1 - t * t) * area[u];
      sum += k;
      weighted += k * hard[u];
    }
    out[v] = sum > 0 ? weighted / sum : hard[v];
  }
  return out;
}

}  // namespace skinbank
