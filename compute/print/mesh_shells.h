#pragma once
// The shells of a closed mesh (its connected components, triangles joined by shared edges, as
// print_check.h counts them) and the removal of the small ones: the voxelised wall of a scan carries,
// besides the part, closed bubbles around stray scan fragments and cavities smaller than the wall
// thickness, each a separate shell that a slicer prints as a loose crumb or an enclosed void.
#include <cstdint>
#include <vector>

#include "core/types.h"

namespace skinbank::print {

struct Shell {
  std::uint64_t triangles = 0;
  double volume = 0;  //!< signed enclosed volume (negative for an inward-facing cavity), unit^3
};

//! The shell of every face (`labels`, one per face, 0-based, numbered by their first face) and each
//! shell's size. Faces with a repeated or out-of-range index get the label kNoShell and join none.
struct ShellLabels {
  static constexpr std::uint32_t kNoShell = 0xffffffffu;
  std::vector<std::uint32_t> labels;
  std::vector<Shell> shells;
};
ShellLabels label_shells(const Mesh& mesh);

struct ShellRemoval {
  std::uint64_t kept = 0;     //!< shells left
  std::uint64_t removed = 0;  //!< shells removed
  std::uint64_t triangles_removed = 0;
  double volume_removed = 0;  //!< sum of |volume| of the removed shells, unit^3
};

//! Removes every shell whose |volume| is below `min_fraction` of the largest shell's |volume| (the
//! largest is always kept), then the vertices no face uses any more (the others keep their order).
//! \throw InvalidInput when min_fraction is not in [0, 1].
ShellRemoval remove_small_shells(Mesh& mesh, double min_fraction);

}  // namespace skinbank::print
