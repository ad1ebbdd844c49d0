#pragma once
// The mouth's corners read again on the surface, where the groove between the lips ends.
//
// The detector keeps a mouth near the middle of the face: a mouth drawn to one side (a one-sided
// smile, mouthLeft or mouthRight) is read with its corners short of the side it went to, or beyond
// the other side's corner, 4 to 8 mm off on ICT-FaceKit faces. The fit follows the corners (they give
// feature points), so the point check cannot see it. The surface can: between closed lips runs a
// groove, about as deep from the middle of the mouth to near its corners, and it ends at the corners.
//
// The surface is sampled as heights towards the face's front over the mouth, on a grid of a hundredth
// of the eye-mouth distance; a cell's groove depth is how far it lies below the mean of the cells
// above and below it, at 2, 4 and 6 cells (the deepest of the three). The groove is traced from the
// middle of the inner lips outwards, column by column, each cell within 2 rows of the last, and ends
// where its depth stays under 0.3 of its depth at the middle (the median within 0.15 eye-mouth
// distances) for 3 columns. A corner is read again only where the groove says so plainly:
// - inside the lips: the groove runs on at least 0.04 eye-mouth distances beyond the read corner, and
//   over the first 0.04 beyond it is on average at least 0.6 as deep as at the middle;
// - beyond them: the groove ends at least 0.04 short of the read corner and has less than 0.1 of its
//   middle's depth under it; it ends short of the inner corner too (between parted lips the groove is
//   the opening, which ends at the inner corners), but not more than 0.1 short of it (a pucker or a
//   funnel rounds the lips: their groove is short and says nothing of their corners).
// Either way the groove at the middle is at least 0.025 eye-mouth distances deep (pressed lips' is
// shallower, and a dimple beside them reads deeper: no more than 1.5 times the middle's depth counts
// beyond the corner), and at least 8 times the surface's roughness (the upper quartile of every
// cell's depth: a noisy scan is full of small grooves, and the trace follows them).
// The corner is then taken to the groove's end, the inner corner (60 or 64) is moved with it, and the
// lips' other points by a share of its move: for a corner read short (a mouth drawn out on that side,
// read drawn in) the share of the corner's distance from the middle they lie at; for a corner read
// beyond (a mouth moved sideways, read nearer the face's middle as a whole) their share of the way
// from the other corner.
// On the shared faces (igea, the 12 facefuns composites) and the ten ICT identities neutral, smiling
// and puckered, no corner is moved.
#include <array>
#include <cstdint>
#include <functional>
#include <span>

#include "compute/landmarks/image_landmarks.h"
#include "core/types.h"

namespace skinbank::landmarks::detail {

//! For each origin, the distance along `direction` (a unit vector) to the surface within `reach`,
//! or NaN where the ray misses.
using HeightRays = std::function<void(std::span<const Vec3f> origins, const Vec3f& direction, float reach,
                                      std::span<float> t)>;

struct CornerReread {
  int point = -1;      //!< 48 (the subject's right corner) or 54
  bool moved = false;  //!< taken to the groove's end
  //! How far the groove ends beyond the read corner, eye-mouth distances (< 0: short of it).
  float end_offset = 0;
  float depth_at = 0;      //!< the groove's depth under the read corner, / its depth at the middle
  float depth_beyond = 0;  //!< its mean depth over the 0.04 eye-mouth distances beyond the corner, likewise
  float distance = 0;      //!< how far the corner was moved, eye-mouth distances
};

struct LipsGroove {
  bool measured = false;  //!< false: points missing, or no groove at the middle of the mouth
  float roughness = 0;    //!< the upper quartile of the grid's groove depths, eye-mouth distances
  std::array<CornerReread, 2> corners{};
};

//! Reads the corners 48 and 54 again (and moves 60 and 64 with them) as above. `points` and `hit`
//! are the 68 points on the surface and whether each met it; `frame` the face's (face_frame()).
LipsGroove reread_mouth_corners(std::array<Vec3f, kPoints>& points, std::span<const std::uint8_t> hit,
                                const FaceFrame& frame, const HeightRays& rays);

}  // namespace skinbank::landmarks::detail
