#include "pipeline/scan_landmarks.h"

#include <algorithm>
#include <string>

#include "compute/landmarks/image_landmarks.h"
#include "stream/ibug68.h"
#include "stream/mesh_reader.h"

namespace skinbank::pipeline {

std::vector<stream::NamedPoint> ibug68_features(const std::array<Vec3f, 68>& points) {
  std::vector<stream::NamedPoint> out;
  for (const landmarks::ImageFeature& f : landmarks::image_features())
    out.push_back(
        {std::string(f.name), (points[std::size_t(f.first)] + points[std::size_t(f.second)]) * 0.5f});
  return out;
}

namespace {

//! The positions of the scan vertices `vertices`, in one pass over the scan.
std::array<Vec3f, 68> vertex_positions(const std::filesystem::path& landmarks,
                                       const std::filesystem::path& scan,
                                       const std::array<std::uint32_t, 68>& vertices) {
  auto reader = stream::MeshReader::open(scan);
  const std::uint64_t count = reader->info().vertex_count;
  for (std::size_t i = 0; i < vertices.size(); ++i)
    if (vertices[i] >= count)
      throw FormatError(landmarks.string(), "point " + std::to_string(i) + " names vertex " +
                                                std::to_string(vertices[i]) + " of " + scan.string() +
                                                ", which has " + std::to_string(count) + " vertices");
  std::array<Vec3f, 68> out{};
  std::vector<Vec3f> chunk(1 << 16);
  std::uint64_t first = 0;
  for (std::size_t n; (n = reader->read_vertices(chunk)) > 0; first += n)
    for (std::size_t i = 0; i < vertices.size(); ++i)
      if (vertices[i] >= first && vertices[i] < first + n) out[i] = chunk[vertices[i] - first];
  return out;
}

}  // namespace

std::vector<stream::NamedPoint> read_scan_landmarks(const std::filesystem::path& landmarks,
                                                    const std::filesystem::path& scan) {
  const std::optional<stream::Ibug68> ibug = stream::read_ibug68(landmarks);
  if (!ibug) return stream::read_landmarks(landmarks);
  return ibug68_features(ibug->by_vertex ? vertex_positions(landmarks, scan, ibug->vertices)
                                         : ibug->positions);
}

}  // namespace skinbank::pipeline
