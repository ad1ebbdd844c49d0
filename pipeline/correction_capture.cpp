#include "pipeline/detail/correction_capture.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <memory>
#include <numeric>

#include "compute/detail_correction.h"

namespace skinbank::pipeline {

CorrectionCapture::CorrectionCapture(std::uint64_t vertex_count)
    : vertex_count_(vertex_count),
      unmapped_(vertex_count, false),
      covered_(vertex_count, false),
      seam_(vertex_count, false) {}

void CorrectionCapture::add_unmapped(std::uint32_t vertex, bool covered) {
  if (vertex >= vertex_count_ || (any_ && vertex <= last_))
    throw InvalidInput("correction capture: unmapped vertices must come in increasing order");
  any_ = true;
  last_ = vertex;
  unmapped_[vertex] = true;
  if (covered) {
    covered_[vertex] = true;
    parent_.push_back(std::uint32_t(hole_vertex_.size()));
    hole_vertex_.push_back(vertex);
  } else {
    ++outside_;
  }
}

std::uint32_t CorrectionCapture::hole_rank(std::uint32_t vertex) const {
  return std::uint32_t(std::lower_bound(hole_vertex_.begin(), hole_vertex_.end(), vertex) -
                       hole_vertex_.begin());
}

std::uint32_t CorrectionCapture::find(std::uint32_t i) {
  while (parent_[i] != i) {
    parent_[i] = parent_[parent_[i]];  // path halving
    i = parent_[i];
  }
  return i;
}

void CorrectionCapture::add_faces(std::span<const Tri> faces) {
  for (const Tri& t : faces) {
    for (std::uint32_t v : t)
      if (v >= vertex_count_) throw InvalidInput("correction capture: face index out of range");
    const bool u0 = unmapped_[t[0]], u1 = unmapped_[t[1]], u2 = unmapped_[t[2]];
    if (!u0 && !u1 && !u2) continue;
    const bool any_mapped = !u0 || !u1 || !u2;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      if (!unmapped_[a]) continue;
      if (!covered_[a]) {
        if (any_mapped) seam_[a] = true;
        continue;
      }
      // Holes that share an edge join one cluster (outside vertices need no clusters).
      if (!covered_[b]) continue;
      const std::uint32_t ra = find(hole_rank(a)), rb = find(hole_rank(b));
      if (ra != rb) parent_[std::max(ra, rb)] = std::min(ra, rb);
    }
  }
}

struct CorrectionCapture::Search {
  static constexpr std::uint32_t kNoRow = 0xffffffffu;
  std::vector<std::uint32_t> queries;             // scan vertex ids, increasing
  std::vector<std::vector<std::uint32_t>> found;  // per query, its mapped neighbours
  std::vector<std::uint32_t> ids;                 // every neighbour once, increasing
  std::vector<std::uint32_t> row;                 // per id, its center row (kNoRow: it maps nowhere)
  std::uint32_t row_of(std::uint32_t id) const {
    return row[std::size_t(std::lower_bound(ids.begin(), ids.end(), id) - ids.begin())];
  }
};

namespace {

//! Calls use(vertex, position) for every vertex of the scan, from its start. \throw FormatError when
//! the scan has not the vertices it had.
template <class Use>
void each_scan_vertex(VertexStream& reader, const std::string& scan_name, std::uint64_t vertex_count,
                      std::vector<Vec3f>& buf, const Use& use) {
  reader.rewind();
  std::uint64_t index = 0;
  while (std::size_t n = reader.read(buf)) {
    if (index + n > vertex_count) throw FormatError(scan_name, "the file changed while it was being read");
    for (std::size_t i = 0; i < n; ++i, ++index) use(index, buf[i]);
  }
  if (index != vertex_count) throw FormatError(scan_name, "the file changed while it was being read");
}

}  // namespace

void CorrectionCapture::find_neighbours(VertexStream& reader, const std::string& scan_name, float radius,
                                        const CorrectionCaptureOptions& options, Progress* progress,
                                        Search& s) const {
  // Queries: every hole vertex and the outside vertices on the seam (the rest of the outside parts
  // follow the outside field and need no neighbours of their own), in vertex order.
  std::vector<Vec3f> query_points;
  std::vector<Vec3f> buf(1 << 14);
  each_scan_vertex(reader, scan_name, vertex_count_, buf, [&](std::uint64_t v, const Vec3f& p) {
    if (covered_[v] || seam_[v]) {
      s.queries.push_back(std::uint32_t(v));
      query_points.push_back(p);
    }
  });
  NearestMapped search(query_points, options.neighbours, radius);
  query_points = std::vector<Vec3f>();  // released (`= {}` would keep the capacity)
  if (progress) progress->set_label("finding mapped neighbours of unmapped vertices");
  each_scan_vertex(reader, scan_name, vertex_count_, buf, [&](std::uint64_t v, const Vec3f& p) {
    if (!unmapped_[v]) search.offer(std::uint32_t(v), p);
  });
  s.found.resize(s.queries.size());
  for (std::size_t q = 0; q < s.queries.size(); ++q) {
    s.found[q] = search.neighbours(q);
    s.ids.insert(s.ids.end(), s.found[q].begin(), s.found[q].end());
  }
  std::sort(s.ids.begin(), s.ids.end());
  s.ids.erase(std::unique(s.ids.begin(), s.ids.end()), s.ids.end());
}

void CorrectionCapture::add_centers(VertexStream& reader, const std::string& scan_name,
                                    const PointMapper& mapper, Search& s,
                                    store::CorrectionRecord& record) const {
  // The centers: every chosen neighbour once, in increasing vertex order.
  const std::vector<std::uint32_t>& ids = s.ids;
  std::vector<Vec3f> positions(ids.size());
  std::vector<Vec3f> buf(1 << 14);
  reader.rewind();
  std::uint64_t index = 0;
  std::size_t next = 0;
  while (std::size_t n = reader.read(buf)) {
    for (std::size_t i = 0; i < n && next < ids.size(); ++i, ++index)
      if (ids[next] == index) positions[next++] = buf[i];
    if (next == ids.size()) break;
  }
  if (next != ids.size()) throw FormatError(scan_name, "the file changed while it was being read");

  // Tuples again from the same mapper: map() is deterministic, so these are the stored tuples.
  std::vector<SkinTuple> tuples(ids.size());
  std::vector<std::uint8_t> ok(ids.size(), 0);
  tbb::parallel_for(std::size_t(0), ids.size(), [&](std::size_t i) {
    thread_local std::vector<std::uint32_t> scratch;
    SkinTupleD t;
    if (mapper.map(positions[i], t, scratch)) {
      tuples[i] = {t.triangle, float(t.u), float(t.v), float(t.d)};
      ok[i] = 1;
    }
  });
  s.row.assign(ids.size(), Search::kNoRow);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (!ok[i]) continue;
    s.row[i] = std::uint32_t(record.center_vertex.size());
    record.center_vertex.push_back(ids[i]);
    record.center_position.push_back(positions[i]);
    record.center_tuple.push_back(tuples[i]);
  }
}

std::vector<std::uint32_t> CorrectionCapture::hole_clusters() {
  std::vector<std::uint32_t> cluster_of_hole(hole_vertex_.size());
  std::vector<std::uint32_t> cluster_of_root(hole_vertex_.size(), store::CorrectionRecord::kOutside);
  std::uint32_t clusters = 0;
  for (std::uint32_t h = 0; h < hole_vertex_.size(); ++h) {
    const std::uint32_t root = find(h);
    if (cluster_of_root[root] == store::CorrectionRecord::kOutside) cluster_of_root[root] = clusters++;
    cluster_of_hole[h] = cluster_of_root[root];
  }
  return cluster_of_hole;
}

void CorrectionCapture::set_unmapped_rows(std::vector<std::uint32_t> cluster_of_hole,
                                          store::CorrectionRows rows, store::CorrectionRecord& record) const {
  // In unmapped (= vertex) order, made from the per-vertex bits.
  struct Cursor {
    std::uint64_t vertex = 0, hole = 0, row = 0;
  };
  auto cursor = std::make_shared<Cursor>();
  auto holes_cluster = std::make_shared<std::vector<std::uint32_t>>(std::move(cluster_of_hole));
  const auto fill = [this, cursor, holes_cluster](std::uint64_t first, std::span<std::uint8_t> covered,
                                                  std::span<std::uint32_t> cluster) {
    if (first != cursor->row)
      throw InvalidInput("correction capture: unmapped rows must be asked for in order");
    for (std::size_t i = 0; i < covered.size(); ++i, ++cursor->vertex) {
      while (cursor->vertex < vertex_count_ && !unmapped_[cursor->vertex]) ++cursor->vertex;
      if (cursor->vertex >= vertex_count_)
        throw InvalidInput("correction capture: more unmapped rows asked for than exist");
      const bool hole = covered_[cursor->vertex];
      covered[i] = hole ? 1 : 0;
      cluster[i] = hole ? (*holes_cluster)[cursor->hole++] : store::CorrectionRecord::kOutside;
    }
    cursor->row += covered.size();
  };
  if (rows == store::CorrectionRows::Deferred) {
    record.unmapped_rows = fill;
  } else {
    const std::uint64_t nu = hole_vertex_.size() + outside_;
    record.unmapped_covered.resize(nu);
    record.unmapped_cluster.resize(nu);
    fill(0, record.unmapped_covered, record.unmapped_cluster);
  }
}

void CorrectionCapture::link_centers(const Search& s, const std::vector<std::uint32_t>& cluster_of_hole,
                                     store::CorrectionRecord& record) const {
  const std::uint32_t clusters =
      cluster_of_hole.empty() ? 0 : 1 + *std::max_element(cluster_of_hole.begin(), cluster_of_hole.end());
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // (cluster, center row)
  for (std::size_t q = 0; q < s.queries.size(); ++q) {
    const std::uint32_t v = s.queries[q];
    const bool hole = covered_[v];
    const std::uint32_t cluster = hole ? cluster_of_hole[hole_rank(v)] : 0;
    for (std::uint32_t id : s.found[q]) {
      const std::uint32_t r = s.row_of(id);
      if (r == Search::kNoRow) continue;
      if (hole)
        pairs.emplace_back(cluster, r);
      else
        record.outside_centers.push_back(r);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  record.cluster_start.assign(std::size_t(clusters) + 1, 0);
  for (const auto& p : pairs) {
    ++record.cluster_start[std::size_t(p.first) + 1];
    record.cluster_centers.push_back(p.second);
  }
  for (std::size_t c = 0; c < clusters; ++c) record.cluster_start[c + 1] += record.cluster_start[c];
  std::sort(record.outside_centers.begin(), record.outside_centers.end());
  record.outside_centers.erase(std::unique(record.outside_centers.begin(), record.outside_centers.end()),
                               record.outside_centers.end());
}

store::CorrectionRecord CorrectionCapture::finish(VertexStream& reader, const std::string& scan_name,
                                                  const PointMapper& mapper,
                                                  const CorrectionCaptureOptions& options, Progress* progress,
                                                  store::CorrectionRows rows) {
  store::CorrectionRecord record;
  record.neighbours = std::uint32_t(options.neighbours);
  record.cluster_start = {0};
  if (hole_vertex_.size() + outside_ == 0) return record;
  Search s;
  find_neighbours(reader, scan_name, float(options.radius * mapper.diagonal()), options, progress, s);
  add_centers(reader, scan_name, mapper, s, record);
  const std::vector<std::uint32_t> cluster_of_hole = hole_clusters();
  set_unmapped_rows(cluster_of_hole, rows, record);
  link_centers(s, cluster_of_hole, record);
  return record;
}

}  // namespace skinbank::pipeline
