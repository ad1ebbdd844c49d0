#pragma once
// Named 3D points: the template's feature points (CSV `name,vertex`), and scan landmarks given as CSV
// `name,x,y,z` or MeshLab PickedPoints (.pp XML). Lines starting with '#' and a header line are skipped.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/types.h"

namespace skinbank::stream {

struct NamedVertex {
  std::string name;
  std::uint32_t vertex = 0;
};
struct NamedPoint {
  std::string name;
  Vec3f position;
};

//! Template feature points (`name,vertex`). \throw FormatError (file, line) on a malformed line,
//! a duplicate name or a negative index.
std::vector<NamedVertex> read_template_landmarks(const std::filesystem::path& path);

//! Scan landmarks by extension: .pp (MeshLab PickedPoints; points with active="0" are skipped) or
//! anything else as CSV `name,x,y,z`. \throw FormatError (file, line) on malformed input, NaN or a
//! duplicate name.
std::vector<NamedPoint> read_landmarks(const std::filesystem::path& path);

//! Writes CSV `name,x,y,z` with a header line (shortest exact float text), through a .partial file.
//! \throw InvalidInput for a name either format cannot carry, a duplicate or a non-finite point;
//! FormatError when the file cannot be written.
void write_landmarks_csv(const std::filesystem::path& path, const std::vector<NamedPoint>& points);
//! Writes MeshLab PickedPoints XML (every point active), which read_landmarks() reads back exactly.
void write_picked_points(const std::filesystem::path& path, const std::vector<NamedPoint>& points);
//! By extension, as read_landmarks() reads: .pp as PickedPoints, anything else as CSV.
void write_landmarks(const std::filesystem::path& path, const std::vector<NamedPoint>& points);

}  // namespace skinbank::stream
