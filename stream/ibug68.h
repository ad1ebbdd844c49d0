#pragma once
// iBUG 68-point landmark files: the Multi-PIE / iBUG 300-W scheme, numbered as dlib's 68-point shape
// model numbers it (0-16 jaw line, 17-26 brows, 27-35 nose, 36-47 eyes, 48-67 mouth). 68 rows, each a
// point's number (or a name ending in it: `17`, `ibug_17`, `p17`) and either its position (CSV
// `point,x,y,z`, or MeshLab .pp) or the index of the vertex it marks in the mesh it annotates (CSV
// `point,vertex`, as ICT-FaceKit gives its ground truth).
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>

#include "core/errors.h"
#include "core/types.h"

namespace skinbank::stream {

inline constexpr int kIbugPoints = 68;

struct Ibug68 {
  bool by_vertex = false;                             //!< rows give vertex indices, not positions
  std::array<Vec3f, kIbugPoints> positions{};         //!< by point number (when !by_vertex)
  std::array<std::uint32_t, kIbugPoints> vertices{};  //!< by point number (when by_vertex)
};

//! The landmark file at `path` as iBUG-68 when every row of it is numbered; nothing when its rows are
//! named otherwise (template feature-point names: stream/landmarks.h reads those). A header line
//! (`point,vertex`, `name,x,y,z`) is skipped.
//! \throw FormatError naming the file (and line) when it is numbered but is not 68 rows numbered 0-67
//!        once each (a file numbered 1-68 included: dlib's numbering starts at 0), when its rows mix
//!        vertex indices and positions, or on a malformed, non-finite or negative value.
std::optional<Ibug68> read_ibug68(const std::filesystem::path& path);

}  // namespace skinbank::stream
