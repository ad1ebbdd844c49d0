// Vertex clustering with per-cell quadrics (Lindstrom, SIGGRAPH 2000); see vertex_clustering.h for
// the streaming layout and how it departs from the paper's triangle soup.
#include "compute/vertex_clustering.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "core/errors.h"

namespace skinbank {
namespace {

constexpr int kFineBits = 21;                                // per axis, global quantization
constexpr std::uint64_t kFineMax = (1ull << kFineBits) - 1;  // largest fine coordinate
constexpr int kOffsetBits = 10;                              // per axis, inside a cell
constexpr std::uint32_t kOffsetLevels = 1u << kOffsetBits;
constexpr std::uint32_t kEmpty = std::numeric_limits<std::uint32_t>::max();
// Quadric directions with eigenvalue below this fraction of the largest keep the mean (sec. 3.2).
constexpr double kEigenTolerance = 1e-3;
// Triangles per occupied cell of a clustered surface (Euler: F ~ 2V, less at boundaries and where
// triangles collapse).
constexpr double kTrianglesPerCell = 2.0;
// The face pass works in blocks of this many triangles, counted from the first (see the header), and
// gathers one block per core (at least two) before processing them, in parallel over the blocks.
constexpr std::size_t kBlockTriangles = 16384;
std::size_t batch_triangles() {
  static const std::size_t n =
      std::max<std::size_t>(2, std::size_t(std::thread::hardware_concurrency())) * kBlockTriangles;
  return n;
}

std::uint64_t mix(std::uint64_t x) {  // splitmix64 finalizer
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  x ^= x >> 31;
  return x;
}

std::uint64_t pack3(std::uint64_t x, std::uint64_t y, std::uint64_t z) {
  return x | (y << kFineBits) | (z << (2 * kFineBits));
}
std::uint32_t unpack(std::uint64_t key, int axis) {
  return static_cast<std::uint32_t>((key >> (axis * kFineBits)) & kFineMax);
}
//! The key of the cell of multiplier^3 fine steps holding fine coordinates w (32-bit divisions: fast).
std::uint64_t cell_of(std::uint64_t w, std::uint32_t multiplier) {
  return pack3(unpack(w, 0) / multiplier, unpack(w, 1) / multiplier, unpack(w, 2) / multiplier);
}

std::size_t table_size_for(std::uint64_t n) { return std::bit_ceil(std::max<std::uint64_t>(16, 2 * n)); }

//! Insert-only set of 64-bit keys, used to count occupied cells; stops growing at a cap.
class KeySet {
 public:
  explicit KeySet(std::uint64_t expected) : slots_(table_size_for(expected), kFree) {}
  void insert(std::uint64_t key) {
    if (2 * (size_ + 1) > slots_.size()) grow();
    std::size_t mask = slots_.size() - 1;
    for (std::size_t i = mix(key) & mask;; i = (i + 1) & mask) {
      if (slots_[i] == key) return;
      if (slots_[i] == kFree) {
        slots_[i] = key;
        ++size_;
        return;
      }
    }
  }
  std::uint64_t size() const { return size_; }

 private:
  // Cell keys use 63 bits, so all ones never occurs.
  static constexpr std::uint64_t kFree = std::numeric_limits<std::uint64_t>::max();
  void grow() {
    std::vector<std::uint64_t> old(slots_.size() * 2, kFree);
    old.swap(slots_);
    size_ = 0;
    for (std::uint64_t k : old)
      if (k != kFree) insert(k);
  }
  std::vector<std::uint64_t> slots_;
  std::uint64_t size_ = 0;
};

void check_finite_box(const Box3f& b) {
  if (b.empty() || !is_finite(b.lo) || !is_finite(b.hi))
    throw InvalidInput("vertex clustering: the bounds are empty or not finite");
}

}  // namespace

VertexClustering::VertexClustering(const Box3f& bounds, std::uint64_t vertex_count,
                                   std::uint64_t triangle_count, const ClusteringOptions& options)
    : bounds_(bounds), vertex_count_(vertex_count), triangle_count_(triangle_count), options_(options) {
  if (options.target_triangles == 0)
    throw InvalidInput("vertex clustering: target_triangles must be positive");
  if (vertex_count >= kEmpty)
    throw InvalidInput("vertex clustering: " + std::to_string(vertex_count) +
                       " vertices exceed the 32-bit index range");
  if (vertex_count > 0) check_finite_box(bounds);
  passthrough_ = triangle_count <= options.target_triangles;
  if (passthrough_) {
    mesh_.vertices.reserve(vertex_count);
    mesh_.faces.reserve(triangle_count);
    return;
  }
  Vec3f extent = bounds.hi - bounds.lo;
  double largest = std::max({double(extent.x), double(extent.y), double(extent.z)});
  step_ = largest > 0 ? largest / double(kFineMax) : 1.0;
  words_ = std::make_unique<SpilledWords>();
}

VertexClustering::~VertexClustering() = default;

void VertexClustering::add_vertices(std::span<const Vec3f> chunk) {
  if (!vertex_phase_ || extracted_)
    throw InvalidInput("vertex clustering: vertices fed after triangles or extract()");
  std::uint64_t fed = passthrough_ ? mesh_.vertices.size() : words_->size();
  if (fed + chunk.size() > vertex_count_)
    throw InvalidInput("vertex clustering: more than the declared " + std::to_string(vertex_count_) +
                       " vertices fed");
  // A vertex on the boundary after float rounding of the caller's bounds must still be accepted.
  const double tolerance = 1e-5 * std::max(1.0, double(bounds_.diagonal()));
  for (const Vec3f& p : chunk) {
    if (!is_finite(p)) throw InvalidInput("vertex clustering: a vertex is not finite");
    for (int a = 0; a < 3; ++a)
      if (p[a] < bounds_.lo[a] - tolerance || p[a] > bounds_.hi[a] + tolerance)
        throw InvalidInput("vertex clustering: vertex " + std::to_string(fed) + " lies outside the bounds");
    ++fed;
  }
  if (passthrough_) {
    mesh_.vertices.insert(mesh_.vertices.end(), chunk.begin(), chunk.end());
    return;
  }
  const double inv = 1.0 / step_;
  for (const Vec3f& p : chunk) {
    std::uint64_t q[3];
    for (int a = 0; a < 3; ++a) {
      double t = std::floor((double(p[a]) - double(bounds_.lo[a])) * inv);
      q[a] = t <= 0 ? 0 : std::min<std::uint64_t>(static_cast<std::uint64_t>(t), kFineMax);
    }
    words_->push_back(pack3(q[0], q[1], q[2]));
  }
}

std::uint64_t VertexClustering::count_cells(std::uint32_t multiplier, std::uint64_t cap) {
  KeySet set(std::min<std::uint64_t>(cap / 4, words_->size()));
  // Scan vertices come in spatially coherent runs, so most keys repeat the previous one.
  std::uint64_t previous = std::numeric_limits<std::uint64_t>::max();
  words_->for_each([&](std::span<const std::uint64_t> block) {
    if (set.size() >= cap) return;
    for (std::uint64_t w : block) {
      std::uint64_t key = cell_of(w, multiplier);
      if (key == previous) continue;
      previous = key;
      set.insert(key);
      if (set.size() >= cap) break;
    }
  });
  return set.size();
}

void VertexClustering::end_vertex_phase() {
  vertex_phase_ = false;
  if (words_->size() != vertex_count_)
    throw InvalidInput("vertex clustering: " + std::to_string(words_->size()) + " of the declared " +
                       std::to_string(vertex_count_) + " vertices fed before the triangles");
  if (words_->size() == 0) return;

  // Grid: start from the bounds (a surface filling half the box's faces), then correct the cell size
  // with the measured occupied-cell count, which scales as 1/size^2 on a surface.
  const double want = std::max(1.0, double(options_.target_triangles) / kTrianglesPerCell);
  Vec3f e = bounds_.hi - bounds_.lo;
  double area = std::max(double(e.x) * e.y + double(e.y) * e.z + double(e.z) * e.x, step_ * step_);
  double size = std::sqrt(1.5 * area / want);
  const std::uint64_t cap = static_cast<std::uint64_t>(4 * want) + 16;
  std::uint32_t best = 1;
  double best_error = INFINITY, best_n = 0;
  // Occupied cells n(m) ~ m^-exponent: 2 on a smooth surface, less once cells approach the vertex
  // spacing (then n saturates at the vertex count); the exponent is re-estimated from the last two
  // measurements (a secant step in log-log space).
  double exponent = 2, last_m = 0, last_n = 0;
  for (int iteration = 0; iteration < 6; ++iteration) {
    auto m = static_cast<std::uint32_t>(std::clamp(std::round(size / step_), 1.0, double(kFineMax)));
    double n = double(count_cells(m, cap));
    double error = std::abs(std::log(n / want));
    if (error < best_error) best_error = error, best = m, best_n = n;
    if (error < 0.03 || (m == 1 && n < want)) break;
    if (last_m > 0 && double(m) != last_m && n != last_n && n < double(cap))
      exponent = std::clamp(std::log(n / last_n) / std::log(last_m / double(m)), 0.5, 3.0);
    last_m = double(m), last_n = n;
    size = double(m) * step_ * std::clamp(std::pow(n / want, 1 / exponent), 0.25, 4.0);
  }
  multiplier_ = best;
  cell_size_ = double(multiplier_) * step_;

  // Rewrite every word as (dense cell index, offset in the cell) and accumulate the cell means.
  // best_n is the exact count of occupied cells unless it reached the counting cap.
  const auto expected_cells = std::uint64_t(best_n < double(cap) ? best_n : want * 1.3);
  std::vector<std::uint32_t> table(table_size_for(expected_cells), kEmpty);
  cells_.reserve(std::min<std::uint64_t>(words_->size(), expected_cells));
  auto find_or_add = [&](std::uint64_t key) {
    if (2 * (cells_.size() + 1) > table.size()) {
      std::vector<std::uint32_t> bigger(table.size() * 2, kEmpty);
      for (std::uint32_t c = 0; c < cells_.size(); ++c) {
        std::size_t mask = bigger.size() - 1, i = mix(cells_[c].key) & mask;
        while (bigger[i] != kEmpty) i = (i + 1) & mask;
        bigger[i] = c;
      }
      table.swap(bigger);
    }
    std::size_t mask = table.size() - 1, i = mix(key) & mask;
    while (table[i] != kEmpty && cells_[table[i]].key != key) i = (i + 1) & mask;
    if (table[i] == kEmpty) {
      table[i] = static_cast<std::uint32_t>(cells_.size());
      cells_.push_back(Cell{.key = key});
    }
    return table[i];
  };
  const double inv_m = 1.0 / double(multiplier_);
  const std::uint32_t m32 = multiplier_;
  std::uint64_t previous_key = std::numeric_limits<std::uint64_t>::max();
  std::uint32_t previous_index = 0;
  words_->transform([&](std::span<std::uint64_t> block) {
    for (std::uint64_t& w : block) {
      const std::uint32_t q[3] = {unpack(w, 0), unpack(w, 1), unpack(w, 2)};
      const std::uint64_t key = cell_of(w, m32);
      if (key != previous_key) previous_key = key, previous_index = find_or_add(key);
      const std::uint32_t index = previous_index;
      Cell& cell = cells_[index];
      ++cell.count;
      std::uint64_t offset = 0;
      for (int a = 0; a < 3; ++a) {
        // Fine voxel centre, in cell units from the grid origin.
        cell.sum[a] += (double(q[a]) + 0.5) * inv_m;
        // 32-bit arithmetic (fast division): r < m < 2^21, so (2 r + 1) * 1024 < 2^32.
        const std::uint32_t r = q[a] - unpack(key, a) * m32;
        const std::uint32_t o = ((2 * r + 1) * kOffsetLevels) / (2 * m32);
        offset |= std::uint64_t(o) << (a * kOffsetBits);
      }
      w = std::uint64_t(index) | (offset << 32);
    }
  });
  // About two triangles per cell (Euler); both grow if needed.
  triangle_table_.assign(table_size_for(2 * cells_.size()), kEmpty);
  triangles_.reserve(cells_.size() * 9 / 4);
}

void VertexClustering::add_triangles(std::span<const Tri> chunk) {
  if (extracted_) throw InvalidInput("vertex clustering: triangles fed after extract()");
  if (vertex_phase_) {
    if (passthrough_) {
      vertex_phase_ = false;
      if (mesh_.vertices.size() != vertex_count_)
        throw InvalidInput("vertex clustering: " + std::to_string(mesh_.vertices.size()) +
                           " of the declared " + std::to_string(vertex_count_) +
                           " vertices fed before the triangles");
    } else {
      end_vertex_phase();
    }
  }
  if (triangles_fed_ + chunk.size() > triangle_count_)
    throw InvalidInput("vertex clustering: more than the declared " + std::to_string(triangle_count_) +
                       " triangles fed");
  for (const Tri& t : chunk)
    for (std::uint32_t v : t)
      if (v >= vertex_count_)
        throw InvalidInput("vertex clustering: triangle " +
                           std::to_string(triangles_fed_ + (&t - chunk.data())) + " refers to vertex " +
                           std::to_string(v) + " of " + std::to_string(vertex_count_));
  triangles_fed_ += chunk.size();
  if (passthrough_) {
    mesh_.faces.insert(mesh_.faces.end(), chunk.begin(), chunk.end());
    return;
  }

  // Whole batches only, so that every block starts at a multiple of kBlockTriangles.
  for (std::size_t at = 0; at < chunk.size();) {
    const std::size_t take = std::min(chunk.size() - at, batch_triangles() - pending_.size());
    pending_.insert(pending_.end(), chunk.begin() + std::ptrdiff_t(at),
                    chunk.begin() + std::ptrdiff_t(at + take));
    at += take;
    if (pending_.size() == batch_triangles()) process_pending();
  }
}

namespace {

//! One block's share of the face pass: the plane quadrics summed per cell, in order of first touch,
//! and the triangles whose corners lie in three different cells, in order.
struct BlockSums {
  std::vector<std::uint32_t> cells;
  std::vector<std::array<double, 9>> sums;
  std::vector<Tri> triples;
};

//! A thread's map from cell to its row in the block being summed (open addressing, kEmpty = free);
//! the slots used are freed after each block. It starts small (a block of a clustered scan touches a
//! few thousand cells) and doubles when half full (at most 3 cells per triangle of the block).
struct CellRows {
  std::vector<std::uint32_t> table = std::vector<std::uint32_t>(1 << 14, kEmpty);
  std::vector<std::size_t> used;
  std::size_t last = 0;  // row of the last cell looked up

  double* sum_of(BlockSums& out, std::uint32_t c) {
    // Neighbouring triangles share cells: the last cell is checked first.
    if (!out.cells.empty() && out.cells[last] == c) return out.sums[last].data();
    std::size_t mask = table.size() - 1;
    std::size_t i = mix(c) & mask;
    while (table[i] != kEmpty) {
      if (out.cells[table[i]] == c) {
        last = table[i];
        return out.sums[last].data();
      }
      i = (i + 1) & mask;
    }
    if (2 * (out.cells.size() + 1) > table.size()) {
      grow(out);
      mask = table.size() - 1;
      for (i = mix(c) & mask; table[i] != kEmpty;) i = (i + 1) & mask;
    }
    last = out.cells.size();
    table[i] = std::uint32_t(out.cells.size());
    used.push_back(i);
    out.cells.push_back(c);
    out.sums.push_back({});
    return out.sums.back().data();
  }
  void reset() {
    for (std::size_t i : used) table[i] = kEmpty;
    used.clear();
    last = 0;
  }

 private:
  //! Twice the slots, refilled with this block's rows.
  void grow(const BlockSums& out) {
    table.assign(table.size() * 2, kEmpty);
    used.clear();
    const std::size_t mask = table.size() - 1;
    for (std::size_t row = 0; row < out.cells.size(); ++row) {
      std::size_t i = mix(out.cells[row]) & mask;
      while (table[i] != kEmpty) i = (i + 1) & mask;
      table[i] = std::uint32_t(row);
      used.push_back(i);
    }
  }
};

}  // namespace

//! The face pass's buffers, kept from batch to batch.
struct VertexClustering::FaceScratch {
  std::vector<std::uint64_t> corner;  // 3 words per pending triangle
  std::vector<BlockSums> sums;        // per block of the batch
  tbb::enumerable_thread_specific<CellRows> rows;
};

void VertexClustering::process_pending() {
  if (pending_.empty()) return;
  const std::size_t n = pending_.size();
  if (!scratch_) scratch_ = std::make_unique<FaceScratch>();
  // Corner words, gathered in order through the spilled words' cache (serial).
  std::vector<std::uint64_t>& corner = scratch_->corner;
  corner.resize(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) corner[3 * i + std::size_t(k)] = (*words_)[pending_[i][k]];
  const std::size_t blocks = (n + kBlockTriangles - 1) / kBlockTriangles;
  std::vector<BlockSums>& sums = scratch_->sums;
  sums.resize(blocks);
  for (BlockSums& b : sums) b.cells.clear(), b.sums.clear(), b.triples.clear();
  tbb::parallel_for(std::size_t(0), blocks, [&](std::size_t b) {
    BlockSums& out = sums[b];
    CellRows& local = scratch_->rows.local();
    constexpr double kInvLevels = 1.0 / kOffsetLevels;
    const std::size_t end = std::min(n, (b + 1) * kBlockTriangles);
    for (std::size_t i = b * kBlockTriangles; i < end; ++i) {
      std::uint32_t c[3];
      double p[3][3];
      for (int k = 0; k < 3; ++k) {
        const std::uint64_t w = corner[3 * i + std::size_t(k)];
        c[k] = static_cast<std::uint32_t>(w);
        const std::uint64_t key = cells_[c[k]].key;
        for (int a = 0; a < 3; ++a) {
          std::uint64_t o = (w >> (32 + a * kOffsetBits)) & (kOffsetLevels - 1);
          p[k][a] = double(unpack(key, a)) + (double(o) + 0.5) * kInvLevels;
        }
      }
      // Plane quadric of the triangle, weighted by its area (OoCS sec. 3.1), added to each corner's cell.
      double e1[3] = {p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
      double e2[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
      double nrm[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]};
      double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
      if (len > 0) {
        double area = 0.5 * len;
        nrm[0] /= len, nrm[1] /= len, nrm[2] /= len;
        double d = -(nrm[0] * p[0][0] + nrm[1] * p[0][1] + nrm[2] * p[0][2]);
        // The constant term d^2 only shifts the quadric's value, not its minimizer: not kept.
        const double q[9] = {nrm[0] * nrm[0], nrm[0] * nrm[1], nrm[0] * nrm[2],
                             nrm[1] * nrm[1], nrm[1] * nrm[2], nrm[2] * nrm[2],
                             d * nrm[0],      d * nrm[1],      d * nrm[2]};
        if (c[0] == c[1] && c[1] == c[2]) {
          // A triangle inside one cell (most of them, on a scan far finer than the proxy): the same
          // three additions, in the same order, with one look-up.
          double* dst = local.sum_of(out, c[0]);
          for (int m = 0; m < 9; ++m) {
            dst[m] += area * q[m];
            dst[m] += area * q[m];
            dst[m] += area * q[m];
          }
        } else {
          for (int k = 0; k < 3; ++k) {
            double* dst = local.sum_of(out, c[k]);
            for (int m = 0; m < 9; ++m) dst[m] += area * q[m];
          }
        }
      }
      if (c[0] != c[1] && c[1] != c[2] && c[0] != c[2]) out.triples.push_back({c[0], c[1], c[2]});
    }
    local.reset();
  });
  pending_.clear();
  // Block sums into the cells, and the cell triples into the output, in block order (serial).
  for (const BlockSums& block : sums) {
    for (std::size_t j = 0; j < block.cells.size(); ++j) {
      double* dst = cells_[block.cells[j]].quadric;
      for (int m = 0; m < 9; ++m) dst[m] += block.sums[j][std::size_t(m)];
    }
    for (const Tri& c : block.triples) add_cell_triangle(c);
  }
}

void VertexClustering::add_cell_triangle(const Tri& c) {
  // Keep each set of three cells once, with the first triangle's orientation.
  std::uint32_t s[3] = {c[0], c[1], c[2]};
  std::sort(s, s + 3);
  if (2 * (triangles_.size() + 1) > triangle_table_.size()) {
    std::vector<std::uint32_t> bigger(triangle_table_.size() * 2, kEmpty);
    std::size_t mask = bigger.size() - 1;
    for (std::uint32_t i = 0; i < triangles_.size(); ++i) {
      Tri u = triangles_[i];
      std::sort(u.begin(), u.end());
      std::size_t j = mix(u[0] ^ mix(u[1] ^ mix(u[2]))) & mask;
      while (bigger[j] != kEmpty) j = (j + 1) & mask;
      bigger[j] = i;
    }
    triangle_table_.swap(bigger);
  }
  std::size_t mask = triangle_table_.size() - 1;
  std::size_t j = mix(s[0] ^ mix(s[1] ^ mix(s[2]))) & mask;
  bool found = false;
  while (triangle_table_[j] != kEmpty) {
    Tri u = triangles_[triangle_table_[j]];
    std::sort(u.begin(), u.end());
    if (u[0] == s[0] && u[1] == s[1] && u[2] == s[2]) {
      found = true;
      break;
    }
    j = (j + 1) & mask;
  }
  if (!found) {
    triangle_table_[j] = static_cast<std::uint32_t>(triangles_.size());
    triangles_.push_back({c[0], c[1], c[2]});
  }
}

Mesh VertexClustering::extract() {
  if (extracted_) throw InvalidInput("vertex clustering: extract() called twice");
  if (passthrough_) {
    extracted_ = true;
    return std::move(mesh_);
  }
  process_pending();
  // What only the face pass needed goes before the output is built (no input is taken after this).
  extracted_ = true;
  words_.reset();
  scratch_.reset();
  pending_ = std::vector<Tri>();
  triangle_table_ = std::vector<std::uint32_t>();
  Mesh out;
  std::vector<std::uint32_t> remap(cells_.size(), kEmpty);
  for (const Tri& t : triangles_)
    for (std::uint32_t c : t) remap[c] = 0;
  std::uint32_t used = 0;
  for (std::uint32_t& r : remap)
    if (r == 0) r = used++;
  out.vertices.reserve(used);
  for (std::uint32_t ci = 0; ci < cells_.size(); ++ci) {
    if (remap[ci] == kEmpty) continue;
    const Cell& cell = cells_[ci];
    const Eigen::Vector3d mean(cell.sum[0] / cell.count, cell.sum[1] / cell.count, cell.sum[2] / cell.count);
    const double* q = cell.quadric;
    Eigen::Matrix3d a;
    a << q[0], q[1], q[2], q[1], q[3], q[4], q[2], q[4], q[5];
    const Eigen::Vector3d b(q[6], q[7], q[8]);
    // Minimize x^T A x + 2 b.x + c around the mean: x = mean + A^+ (-b - A mean), with the
    // pseudo-inverse truncated at kEigenTolerance of the largest eigenvalue.
    Eigen::Vector3d x = mean;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(a);
    const double largest = eig.eigenvalues()(2);
    if (largest > 0 && std::isfinite(largest)) {
      const Eigen::Vector3d r = -b - a * mean;
      for (int i = 0; i < 3; ++i) {
        double l = eig.eigenvalues()(i);
        if (l > kEigenTolerance * largest)
          x += eig.eigenvectors().col(i) * (eig.eigenvectors().col(i).dot(r) / l);
      }
    }
    bool inside = x.allFinite();
    for (int a_ = 0; a_ < 3 && inside; ++a_) {
      double lo = double(unpack(cell.key, a_));
      inside = x(a_) >= lo && x(a_) <= lo + 1;
    }
    if (!inside) x = mean;
    out.vertices.push_back({static_cast<float>(bounds_.lo.x + x(0) * cell_size_),
                            static_cast<float>(bounds_.lo.y + x(1) * cell_size_),
                            static_cast<float>(bounds_.lo.z + x(2) * cell_size_)});
  }
  out.faces.reserve(triangles_.size());
  for (const Tri& t : triangles_) out.faces.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
  return out;
}

Mesh simplify_by_clustering(const Mesh& mesh, const ClusteringOptions& options) {
  Box3f bounds;
  for (const Vec3f& p : mesh.vertices) bounds.add(p);
  VertexClustering clustering(bounds, mesh.vertices.size(), mesh.faces.size(), options);
  clustering.add_vertices(mesh.vertices);
  clustering.add_triangles(mesh.faces);
  return clustering.extract();
}

}  // namespace skinbank
