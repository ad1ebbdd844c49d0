#pragma once
// Vertex colours for a printable mesh, from the surface it was made of. The printable mesh's vertices
// are new (a wall around the surface, its iso-surface meshed), so each takes the colour of the
// surface's vertex nearest to it: on a shell that is the surface point the wall was grown from, half
// a wall thickness away, and on a solid relief the point straight above or beside it.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/errors.h"
#include "core/types.h"

namespace skinbank::print {

using Colour8 = std::array<std::uint8_t, 3>;

//! The colour of the nearest of `source` (its `colours`, one per vertex) for each of `targets`.
//! Exact nearest neighbours over a uniform grid of the sources, in parallel.
//! \throw InvalidInput when colours.size() != source.size() or source is empty.
std::vector<Colour8> nearest_colours(std::span<const Vec3f> source, std::span<const Colour8> colours,
                                     std::span<const Vec3f> targets);

}  // namespace skinbank::print
