// Detail correction (paper 000 section 7.3: RBF networks as in generic model deformation, centers at
// the neighbours of the statically captured points, trained on their old -> new positions; paper 002
// section 2.3.1). The k-d tree with per-node search radii is the classic all-k-nearest-neighbours
// structure (J. L. Bentley, "Multidimensional binary search trees used for associative searching",
// CACM 1975), turned around: the tree holds the few query points and the many data points stream by.
#include "compute/detail_correction.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <string>

#include "core/errors.h"

namespace skinbank {

namespace {

constexpr std::uint32_t kNone = 0xffffffffu;
constexpr std::uint32_t kLeafSize = 8;

float box_distance2(const Box3f& b, const Vec3f& p) {
  float d2 = 0;
  for (int a = 0; a < 3; ++a) {
    const float lo = b.lo[a] - p[a], hi = p[a] - b.hi[a];
    const float d = std::max({lo, hi, 0.f});
    d2 += d * d;
  }
  return d2;
}

}  // namespace

NearestMapped::NearestMapped(std::span<const Vec3f> queries, int k, float radius)
    : k_(k), r2_(radius * radius) {
  if (k < 1 || k > 255)
    throw InvalidInput("neighbour search: k must lie in [1, 255], got " + std::to_string(k));
  if (!(radius > 0) || !std::isfinite(radius))
    throw InvalidInput("neighbour search: radius must be positive");
  for (const Vec3f& q : queries)
    if (!is_finite(q)) throw InvalidInput("neighbour search: a query point is not finite");
  if (queries.size() >= kNone) throw InvalidInput("neighbour search: too many query points");
  const std::uint32_t n = std::uint32_t(queries.size());
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), 0u);
  points_.assign(queries.begin(), queries.end());  // indexed by query until build() has permuted order_
  leaf_of_.assign(n, 0);
  if (n > 0) build(kNone, 0, n);
  std::vector<Vec3f> by_position(n);
  position_of_.resize(n);
  for (std::uint32_t pos = 0; pos < n; ++pos) {
    by_position[pos] = points_[order_[pos]];
    position_of_[order_[pos]] = pos;
  }
  points_ = std::move(by_position);
  heap_d2_.assign(std::size_t(n) * k, 0.f);
  heap_id_.assign(std::size_t(n) * k, 0u);
  count_.assign(n, 0);
}

std::uint32_t NearestMapped::build(std::uint32_t parent, std::uint32_t first, std::uint32_t last) {
  const std::uint32_t index = std::uint32_t(nodes_.size());
  nodes_.push_back({});
  Box3f box;
  for (std::uint32_t i = first; i < last; ++i) box.add(points_[order_[i]]);
  nodes_[index].box = box;
  nodes_[index].max_r2 = r2_;
  nodes_[index].parent = parent;
  nodes_[index].first = first;
  nodes_[index].last = last;
  if (last - first <= kLeafSize) {
    for (std::uint32_t i = first; i < last; ++i) leaf_of_[i] = index;
    return index;
  }
  const Vec3f extent = box.hi - box.lo;
  const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
  const std::uint32_t mid = first + (last - first) / 2;
  std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + last,
                   [&](std::uint32_t a, std::uint32_t b) { return points_[a][axis] < points_[b][axis]; });
  const std::uint32_t left = build(index, first, mid);
  const std::uint32_t right = build(index, mid, last);
  nodes_[index].left = left;
  nodes_[index].right = right;
  return index;
}

float NearestMapped::radius2(std::uint32_t pos) const {
  return count_[pos] == k_ ? heap_d2_[std::size_t(pos) * k_] : r2_;
}

void NearestMapped::refresh(std::uint32_t leaf) {
  Node& node = nodes_[leaf];
  float m = 0;
  for (std::uint32_t pos = node.first; pos < node.last; ++pos) m = std::max(m, radius2(pos));
  node.max_r2 = m;
  for (std::uint32_t parent = node.parent; parent != kNone; parent = nodes_[parent].parent) {
    Node& p = nodes_[parent];
    const float value = std::max(nodes_[p.left].max_r2, nodes_[p.right].max_r2);
    if (value == p.max_r2) break;
    p.max_r2 = value;
  }
}

void NearestMapped::offer(std::uint32_t id, const Vec3f& p) {
  if (nodes_.empty()) return;
  std::uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const std::uint32_t index = stack[--top];
    const Node& node = nodes_[index];
    if (box_distance2(node.box, p) >= node.max_r2) continue;
    if (node.left != 0) {
      // Nearer child last, so it is visited first and shrinks the radii the other one is tested with.
      const bool left_first =
          box_distance2(nodes_[node.left].box, p) <= box_distance2(nodes_[node.right].box, p);
      stack[top++] = left_first ? node.right : node.left;
      stack[top++] = left_first ? node.left : node.right;
      continue;
    }
    bool changed = false;
    for (std::uint32_t pos = node.first; pos < node.last; ++pos) {
      const float d2 = squared_norm(points_[pos] - p);
      if (!(d2 < radius2(pos))) continue;
      float* hd = &heap_d2_[std::size_t(pos) * k_];
      std::uint32_t* hi = &heap_id_[std::size_t(pos) * k_];
      // Max-heap of the k nearest so far: push while not full, else replace the farthest.
      std::size_t i;
      if (count_[pos] < k_) {
        i = count_[pos]++;
        while (i > 0 && hd[(i - 1) / 2] < d2) {
          hd[i] = hd[(i - 1) / 2];
          hi[i] = hi[(i - 1) / 2];
          i = (i - 1) / 2;
        }
      } else {
        i = 0;
        while (true) {
          std::size_t c = 2 * i + 1;
          if (c >= std::size_t(k_)) break;
          if (c + 1 < std::size_t(k_) && hd[c + 1] > hd[c]) ++c;
          if (!(hd[c] > d2)) break;
          hd[i] = hd[c];
          hi[i] = hi[c];
          i = c;
        }
      }
      hd[i] = d2;
      hi[i] = id;
      changed = true;
    }
    if (changed) refresh(index);
  }
}

std::vector<std::uint32_t> NearestMapped::neighbours(std::size_t query) const {
  if (query >= position_of_.size()) throw InvalidInput("neighbour search: query index out of range");
  const std::uint32_t pos = position_of_[query];
  std::vector<std::pair<float, std::uint32_t>> found;
  for (int i = 0; i < count_[pos]; ++i)
    found.emplace_back(heap_d2_[std::size_t(pos) * k_ + i], heap_id_[std::size_t(pos) * k_ + i]);
  std::sort(found.begin(), found.end());
  std::vector<std::uint32_t> ids;
  for (const auto& f : found) ids.push_back(f.second);
  return ids;
}

namespace {

// A displacement field: one RBF network on the distinct (and evenly thinned) centers, or, with too
// few of them or a singular system, their mean displacement.
struct DisplacementField {
  std::optional<RbfInterpolator> rbf;
  Vec3d mean{};
  bool zero = false;  // nothing moved: mean is zero, no network (not a fallback)
  Vec3d at(const Vec3d& p) const { return rbf ? rbf->evaluate(p) : mean; }
};

DisplacementField train(std::span<const Vec3f> from, std::span<const Vec3f> to,
                        const CorrectionOptions& options) {
  if (from.size() != to.size())
    throw InvalidInput("detail correction: " + std::to_string(from.size()) + " centers but " +
                       std::to_string(to.size()) + " targets");
  for (std::size_t i = 0; i < from.size(); ++i)
    if (!is_finite(from[i]) || !is_finite(to[i]))
      throw InvalidInput("detail correction: center " + std::to_string(i) + " is not finite");
  DisplacementField field;
  if (from.empty()) return field;
  // Distinct centers (scans often hold duplicate vertices), displacement averaged over duplicates.
  std::vector<std::uint32_t> order(from.size());
  std::iota(order.begin(), order.end(), 0u);
  const auto key = [&](std::uint32_t i) { return std::array<float, 3>{from[i].x, from[i].y, from[i].z}; };
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return key(a) < key(b); });
  std::vector<Vec3d> centers, moves;
  Vec3d mean{};
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    Vec3d sum{};
    for (; j < order.size() && key(order[j]) == key(order[i]); ++j)
      sum += Vec3d(to[order[j]]) - Vec3d(from[order[j]]);
    centers.push_back(Vec3d(from[order[i]]));
    moves.push_back(sum / double(j - i));
    mean += moves.back();
    i = j;
  }
  field.mean = mean / double(centers.size());
  // No center moved by more than the rounding of float positions (a round trip: the reconstituted
  // centers differ from the stored ones by ~1e-10 of the diagonal): the field is zero, not a network
  // fitted to rounding noise that would cost ~1,000 kernel evaluations per point.
  double scale = 0;
  for (const Vec3d& c : centers) scale = std::max({scale, std::abs(c.x), std::abs(c.y), std::abs(c.z)});
  const double noise = 8 * double(std::numeric_limits<float>::epsilon()) * scale;
  if (std::all_of(moves.begin(), moves.end(), [&](const Vec3d& m) {
        return std::abs(m.x) <= noise && std::abs(m.y) <= noise && std::abs(m.z) <= noise;
      })) {
    field.mean = {};
    field.zero = true;
    return field;
  }
  if (centers.size() > options.max_centers && options.max_centers >= 4) {
    // Evenly thinned; the sort order is spatial along x, so every part of the set keeps centers.
    std::vector<Vec3d> c2, m2;
    for (std::size_t i = 0; i < options.max_centers; ++i) {
      const std::size_t k = i * centers.size() / options.max_centers;
      c2.push_back(centers[k]);
      m2.push_back(moves[k]);
    }
    centers = std::move(c2);
    moves = std::move(m2);
  }
  if (centers.size() < 4) return field;
  RbfOptions rbf;
  if (options.kernel == CorrectionKernel::Multiquadric) {
    rbf.kernel = RbfKernel::Multiquadric;
    rbf.polynomial = RbfOptions::Polynomial::Constant;
  } else {
    rbf.kernel = RbfKernel::Thin_plate;
    rbf.polynomial = RbfOptions::Polynomial::Affine;
  }
  try {
    field.rbf.emplace(centers, moves, rbf);
  } catch (const SolverError&) {
    // Coplanar centers with the affine term, or a system too ill-conditioned to trust: the mean.
  }
  return field;
}

void check_centers(const CorrectionProblem& pr) {
  const std::size_t nc = pr.center_from.size();
  if (pr.center_to.size() != nc) throw InvalidInput("detail correction: center lists differ in size");
  if (pr.base_from.size() != pr.base_to.size())
    throw InvalidInput("detail correction: base models differ in size");
  for (std::uint32_t r : pr.outside_centers)
    if (r >= nc) throw InvalidInput("detail correction: outside center row out of range");
}

}  // namespace

std::vector<Vec3f> displace(std::span<const Vec3f> from, std::span<const Vec3f> to,
                            std::span<const Vec3f> points, const CorrectionOptions& options, bool* fallback) {
  const DisplacementField field = train(from, to, options);
  if (fallback) *fallback = !field.rbf && !field.zero;
  std::vector<Vec3f> out(points.begin(), points.end());
  if (from.empty()) return out;
  tbb::parallel_for(std::size_t(0), out.size(),
                    [&](std::size_t i) { out[i] = Vec3f(Vec3d(out[i]) + field.at(Vec3d(out[i]))); });
  return out;
}

// --- the outside field ------------------------------------------------------------------------------

namespace {

constexpr int kBlockCells = 8;               // cells per block edge
constexpr int kBlockSide = kBlockCells + 1;  // corners per block edge (shared corners repeated)
constexpr int kBlockCorners = kBlockSide * kBlockSide * kBlockSide;
constexpr int kMaxLatticeCells = 512;  // per axis: at most 64^3 block pointers (2 MB)

struct LatticeBlock {
  std::array<Vec3f, kBlockCorners> value{};
  std::array<std::atomic<std::uint8_t>, kBlockCorners> state{};  // 0 empty, 1 being written, 2 set
};

}  // namespace

struct OutsideField::Impl {
  DisplacementField field;
  std::size_t centers = 0;
  bool lattice = false;
  Vec3d origin{};
  double h = 1;
  std::array<int, 3> cells{}, blocks{};
  // Filled lazily by const evaluations (each slot once, atomically): logically constant.
  mutable std::vector<std::atomic<LatticeBlock*>> grid;
  mutable std::atomic<std::size_t> evaluated{0};

  ~Impl() {
    for (auto& b : grid) delete b.load();
  }

  LatticeBlock& block(std::size_t index) const {
    std::atomic<LatticeBlock*>& slot = grid[index];
    LatticeBlock* b = slot.load(std::memory_order_acquire);
    if (b) return *b;
    auto fresh = std::make_unique<LatticeBlock>();
    if (slot.compare_exchange_strong(b, fresh.get(), std::memory_order_acq_rel)) return *fresh.release();
    return *b;  // another thread's block won
  }

  // The field at lattice corner (i, j, k), computed by the first thread that needs it.
  Vec3f corner(LatticeBlock& b, int local, int i, int j, int k) const {
    if (b.state[local].load(std::memory_order_acquire) == 2) return b.value[local];
    const Vec3d pos{origin.x + i * h, origin.y + j * h, origin.z + k * h};
    const Vec3f v(field.rbf->evaluate(pos));
    std::uint8_t expected = 0;
    if (b.state[local].compare_exchange_strong(expected, 1, std::memory_order_acq_rel)) {
      b.value[local] = v;
      b.state[local].store(2, std::memory_order_release);
      evaluated.fetch_add(1, std::memory_order_relaxed);
    }
    return v;
  }
};

OutsideField::OutsideField(const CorrectionProblem& pr, const CorrectionOptions& options, bool lattice)
    : impl_(std::make_unique<Impl>()) {
  check_centers(pr);
  // The mapped vertices along the border of the outside parts (their neighbours) keep the seam closed;
  // the base model's own change carries the face's change to the rest of the head. Base vertices
  // nearer the seam than twice its center spacing are left out: there the seam's displacements rule,
  // and two nearby centers with slightly different displacements would make the network ripple.
  std::vector<Vec3f> from, to;
  const std::size_t seam_budget = options.max_centers > options.max_base_centers
                                      ? options.max_centers - options.max_base_centers
                                      : options.max_centers / 2;
  std::vector<std::uint32_t> seam(pr.outside_centers.begin(), pr.outside_centers.end());
  std::sort(seam.begin(), seam.end());
  seam.erase(std::unique(seam.begin(), seam.end()), seam.end());
  for (std::size_t i = 0; i < std::min(seam.size(), seam_budget); ++i) {
    const std::uint32_t r = seam[i * seam.size() / std::min(seam.size(), seam_budget)];
    from.push_back(pr.center_from[r]);
    to.push_back(pr.center_to[r]);
  }
  double spacing = 0;
  if (from.size() >= 2) {
    for (std::size_t i = 0; i < from.size(); ++i) {
      float best = INFINITY;
      for (std::size_t j = 0; j < from.size(); ++j)
        if (j != i) best = std::min(best, squared_norm(from[i] - from[j]));
      spacing += std::sqrt(double(best));
    }
    spacing /= double(from.size());
  }
  const std::size_t seam_count = from.size();
  const std::size_t nb = pr.base_from.size();
  const std::size_t step = std::max<std::size_t>(
      1, (nb + options.max_base_centers - 1) / std::max<std::size_t>(1, options.max_base_centers));
  const float exclusion2 = float(4 * spacing * spacing);
  for (std::size_t b = 0; b < nb; b += step) {
    bool near = false;
    for (std::size_t j = 0; j < seam_count && !near; ++j)
      near = squared_norm(pr.base_from[b] - from[j]) < exclusion2;
    if (near) continue;
    from.push_back(pr.base_from[b]);
    to.push_back(pr.base_to[b]);
  }
  CorrectionOptions o = options;
  o.max_centers = std::max(options.max_centers, from.size());
  Impl& m = *impl_;
  m.field = train(from, to, o);
  m.centers = from.size();
  if (!lattice || !m.field.rbf) return;

  // The lattice: the centers' box extended by its largest extent on every side (the back of the head
  // lies about one face depth behind the face and its border), cells as large as the seam centers'
  // mean spacing (the scale on which the field varies: the multiquadric's stiffness is the distance
  // to the nearest other center). Measured against the exact field on igea and the 4M input
  // transferred onto f26: at most 2e-4 of the diagonal (a quarter of the spacing gave 7e-5 but
  // evaluated more corners than igea has outside vertices).
  Box3f box;
  for (const Vec3f& p : from) box.add(p);
  Vec3d lo(box.lo), hi(box.hi);
  const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  if (!(extent > 0)) return;
  lo = lo - Vec3d{extent, extent, extent};
  hi = hi + Vec3d{extent, extent, extent};
  const double size = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  m.h = spacing > 0 ? spacing : size / kMaxLatticeCells;
  m.h = std::max(m.h, size / kMaxLatticeCells);
  m.origin = lo;
  std::size_t total = 1;
  for (int a = 0; a < 3; ++a) {
    m.cells[a] = std::max(1, int(std::ceil((hi[a] - lo[a]) / m.h)));
    m.blocks[a] = (m.cells[a] + kBlockCells - 1) / kBlockCells;
    total *= std::size_t(m.blocks[a]);
  }
  m.grid = std::vector<std::atomic<LatticeBlock*>>(total);
  m.lattice = true;
}

OutsideField::~OutsideField() = default;

std::size_t OutsideField::centers() const { return impl_->centers; }

std::size_t OutsideField::corners_evaluated() const { return impl_->evaluated.load(); }

Vec3f OutsideField::move(const Vec3f& p) const {
  const Impl& m = *impl_;
  const Vec3d x(p);
  if (!m.field.rbf) return Vec3f(x + m.field.mean);
  int c[3];
  double t[3];
  bool inside = m.lattice;
  for (int a = 0; a < 3 && inside; ++a) {
    const double g = (x[a] - m.origin[a]) / m.h;
    inside = g >= 0 && g < double(m.cells[a]);
    if (!inside) break;
    c[a] = std::min(int(g), m.cells[a] - 1);
    t[a] = g - c[a];
  }
  if (!inside) return Vec3f(x + m.field.rbf->evaluate(x));
  const std::size_t bi =
      (std::size_t(c[2] / kBlockCells) * std::size_t(m.blocks[1]) + std::size_t(c[1] / kBlockCells)) *
          std::size_t(m.blocks[0]) +
      std::size_t(c[0] / kBlockCells);
  LatticeBlock& b = m.block(bi);
  const int lx = c[0] % kBlockCells, ly = c[1] % kBlockCells, lz = c[2] % kBlockCells;
  Vec3d d{};
  for (int k = 0; k < 8; ++k) {
    const int ox = k & 1, oy = (k >> 1) & 1, oz = k >> 2;
    const int local = ((lz + oz) * kBlockSide + (ly + oy)) * kBlockSide + (lx + ox);
    const double w = (ox ? t[0] : 1 - t[0]) * (oy ? t[1] : 1 - t[1]) * (oz ? t[2] : 1 - t[2]);
    d += Vec3d(m.corner(b, local, c[0] + ox, c[1] + oy, c[2] + oz)) * w;
  }
  return Vec3f(x + d);
}

void OutsideField::move(std::span<Vec3f> points) const {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1024),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i != r.end(); ++i) points[i] = move(points[i]);
                    });
}

CorrectionResult correct_unmapped(const CorrectionProblem& pr, bool follow,
                                  const CorrectionOptions& options) {
  const std::size_t nu = pr.unmapped.size(), nc = pr.center_from.size();
  if (pr.cluster.size() != nu)
    throw InvalidInput("detail correction: cluster list does not match the unmapped vertices");
  check_centers(pr);
  if (pr.cluster_start.empty() || pr.cluster_start.front() != 0 ||
      pr.cluster_start.back() != pr.cluster_centers.size())
    throw InvalidInput("detail correction: cluster offsets do not cover the cluster centers");
  const std::size_t clusters = pr.cluster_start.size() - 1;
  for (std::size_t c = 0; c < clusters; ++c)
    if (pr.cluster_start[c] > pr.cluster_start[c + 1])
      throw InvalidInput("detail correction: cluster offsets decrease");
  for (std::uint32_t r : pr.cluster_centers)
    if (r >= nc) throw InvalidInput("detail correction: cluster center row out of range");

  CorrectionResult result;
  result.positions.assign(pr.unmapped.begin(), pr.unmapped.end());
  // Members of each hole cluster (counting sort), and the outside vertices.
  std::vector<std::uint64_t> start(clusters + 1, 0);
  std::vector<std::uint32_t> outside;
  for (std::size_t i = 0; i < nu; ++i) {
    const std::uint32_t c = pr.cluster[i];
    if (c == CorrectionProblem::kOutside) {
      outside.push_back(std::uint32_t(i));
    } else {
      if (c >= clusters) throw InvalidInput("detail correction: unmapped vertex in cluster out of range");
      ++start[c + 1];
    }
  }
  for (std::size_t c = 0; c < clusters; ++c) start[c + 1] += start[c];
  std::vector<std::uint32_t> members(start.back());
  {
    std::vector<std::uint64_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < nu; ++i)
      if (pr.cluster[i] != CorrectionProblem::kOutside) members[fill[pr.cluster[i]]++] = std::uint32_t(i);
  }
  result.outside = outside.size();

  std::vector<std::uint8_t> fell_back(clusters, 0);
  tbb::parallel_for(std::size_t(0), clusters, [&](std::size_t c) {
    if (start[c] == start[c + 1]) return;
    std::vector<Vec3f> from, to, points;
    for (std::uint64_t k = pr.cluster_start[c]; k < pr.cluster_start[c + 1]; ++k) {
      from.push_back(pr.center_from[pr.cluster_centers[k]]);
      to.push_back(pr.center_to[pr.cluster_centers[k]]);
    }
    for (std::uint64_t k = start[c]; k < start[c + 1]; ++k) points.push_back(pr.unmapped[members[k]]);
    bool fb = false;
    const std::vector<Vec3f> moved = displace(from, to, points, options, &fb);
    fell_back[c] = fb;
    for (std::uint64_t k = start[c]; k < start[c + 1]; ++k)
      result.positions[members[k]] = moved[k - start[c]];
  });
  for (std::size_t c = 0; c < clusters; ++c) {
    result.clusters += start[c] < start[c + 1];
    result.fallbacks += fell_back[c];
  }

  if (follow && !outside.empty()) {
    const OutsideField field(pr, options, outside.size() >= options.lattice_min_points);
    std::vector<Vec3f> points;
    points.reserve(outside.size());
    for (std::uint32_t i : outside) points.push_back(pr.unmapped[i]);
    field.move(points);
    for (std::size_t k = 0; k < outside.size(); ++k) result.positions[outside[k]] = points[k];
  }
  return result;
}

}  // namespace skinbank
