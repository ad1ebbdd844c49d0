#include "cli/correction_capture.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <numeric>

#include "compute/detail_correction.h"

namespace skinbank::cli {

CorrectionCapture::CorrectionCapture(std::uint64_t vertex_count)
    : vertex_count_(vertex_count), unmapped_(vertex_count, false) {}

void CorrectionCapture::add_unmapped(std::uint32_t vertex, const Vec3f& position, bool covered) {
  if (vertex >= vertex_count_ || (!vertex_.empty() && vertex <= vertex_.back()))
    throw InvalidInput("correction capture: unmapped vertices must come in increasing order");
  unmapped_[vertex] = true;
  vertex_.push_back(vertex);
  position_.push_back(position);
  covered_.push_back(covered ? 1 : 0);
  seam_.push_back(0);
  parent_.push_back(std::uint32_t(parent_.size()));
}

std::uint64_t CorrectionCapture::holes() const {
  return std::uint64_t(std::count(covered_.begin(), covered_.end(), std::uint8_t(1)));
}

std::uint32_t CorrectionCapture::rank(std::uint32_t vertex) const {
  return std::uint32_t(std::lower_bound(vertex_.begin(), vertex_.end(), vertex) - vertex_.begin());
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
    const bool u0 = unmapped_[t[0]], u1 = unmapped_[t[1]], u2 = unmapped_[t[2]];
    if (!u0 && !u1 && !u2) continue;
    const bool any_mapped = !u0 || !u1 || !u2;
    std::uint32_t r[3];
    for (int k = 0; k < 3; ++k) r[k] = unmapped_[t[k]] ? rank(t[k]) : 0xffffffffu;
    for (int k = 0; k < 3; ++k) {
      if (r[k] == 0xffffffffu) continue;
      if (any_mapped && !covered_[r[k]]) seam_[r[k]] = 1;
      const std::uint32_t other = r[(k + 1) % 3];
      if (other == 0xffffffffu || covered_[other] != covered_[r[k]]) continue;
      const std::uint32_t a = find(r[k]), b = find(other);
      if (a != b) parent_[std::max(a, b)] = std::min(a, b);
    }
  }
}

store::CorrectionRecord CorrectionCapture::finish(VertexStream& reader, const std::string& scan_name,
                                                  const PointMapper& mapper, const CorrectionCaptureOptions& options,
                                                  Progress* progress) {
  const std::size_t nu = vertex_.size();
  store::CorrectionRecord record;
  record.neighbours = std::uint32_t(options.neighbours);
  record.unmapped_covered = covered_;
  record.unmapped_cluster.assign(nu, store::CorrectionRecord::kOutside);
  record.cluster_start = {0};
  if (nu == 0) return record;

  // Queries: every hole vertex and the outside vertices on the seam (the rest of the outside parts
  // follow the outside field and need no neighbours of their own).
  std::vector<std::uint32_t> queries;
  std::vector<Vec3f> query_points;
  for (std::uint32_t i = 0; i < nu; ++i)
    if (covered_[i] || seam_[i]) {
      queries.push_back(i);
      query_points.push_back(position_[i]);
    }
  NearestMapped search(query_points, options.neighbours, float(options.radius * mapper.diagonal()));
  if (progress) progress->set_label("finding mapped neighbours of unmapped vertices");
  std::vector<Vec3f> buf(1 << 16);
  reader.rewind();
  std::uint64_t index = 0;
  while (std::size_t n = reader.read(buf)) {
    if (index + n > vertex_count_) throw FormatError(scan_name, "the file changed while it was being read");
    for (std::size_t i = 0; i < n; ++i, ++index)
      if (!unmapped_[index]) search.offer(std::uint32_t(index), buf[i]);
  }
  if (index != vertex_count_) throw FormatError(scan_name, "the file changed while it was being read");

  // The centers: every chosen neighbour once, in increasing vertex order.
  std::vector<std::vector<std::uint32_t>> found(queries.size());
  std::vector<std::uint32_t> ids;
  for (std::size_t q = 0; q < queries.size(); ++q) {
    found[q] = search.neighbours(q);
    ids.insert(ids.end(), found[q].begin(), found[q].end());
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::vector<Vec3f> positions(ids.size());
  reader.rewind();
  index = 0;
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
  std::vector<std::uint32_t> row(ids.size(), 0xffffffffu);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (!ok[i]) continue;
    row[i] = std::uint32_t(record.center_vertex.size());
    record.center_vertex.push_back(ids[i]);
    record.center_position.push_back(positions[i]);
    record.center_tuple.push_back(tuples[i]);
  }
  const auto row_of = [&](std::uint32_t id) {
    return row[std::size_t(std::lower_bound(ids.begin(), ids.end(), id) - ids.begin())];
  };

  // Hole clusters numbered by their first vertex; each one's centers are its members' neighbours.
  std::vector<std::uint32_t> cluster_of_root(nu, store::CorrectionRecord::kOutside);
  std::uint32_t clusters = 0;
  for (std::uint32_t i = 0; i < nu; ++i) {
    if (!covered_[i]) continue;
    const std::uint32_t root = find(i);
    if (cluster_of_root[root] == store::CorrectionRecord::kOutside) cluster_of_root[root] = clusters++;
    record.unmapped_cluster[i] = cluster_of_root[root];
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;  // (cluster, center row)
  for (std::size_t q = 0; q < queries.size(); ++q) {
    const std::uint32_t i = queries[q];
    for (std::uint32_t id : found[q]) {
      const std::uint32_t r = row_of(id);
      if (r == 0xffffffffu) continue;
      if (covered_[i])
        pairs.emplace_back(record.unmapped_cluster[i], r);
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
  return record;
}

}  // namespace skinbank::cli
