#pragma once
// An AttributeLayout in one expression, for the tests of scan attributes.
#include <string>
#include <utility>

#include "core/mesh_attributes.h"

namespace skinbank::testing {

inline AttributeLayout layout_of(ColourType colour, int channels, bool normals, TexCoordKind texcoords,
                                 std::string texture = {}) {
  AttributeLayout l;
  l.colour = colour;
  l.colour_channels = channels;
  l.normals = normals;
  l.texcoords = texcoords;
  l.texture = std::move(texture);
  return l;
}

}  // namespace skinbank::testing
