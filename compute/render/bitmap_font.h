#pragma once
// A built-in 5x8 bitmap font for printable ASCII (32..126), so pictures can carry labels, landmark
// names and colour-bar numbers without a font library. Glyphs are 5 columns by 8 rows (rows 0..6 the
// body, row 7 descenders) in a 6x10 cell; drawing scales them by an integer factor.
#include <cstdint>
#include <string_view>

#include "compute/render/image.h"

namespace skinbank::render {

constexpr int glyph_width = 5, glyph_height = 8;
constexpr int cell_width = 6, cell_height = 10;  //!< advance and line height, unscaled

//! True when row `row` (0 = top) of column `column` of the glyph of `c` is set; characters outside
//! 32..126 are drawn as '?'.
bool glyph_pixel(char c, int column, int row);

//! Width and height in pixels of `text` drawn at `scale` (one line; no trailing spacing column).
int text_width(std::string_view text, int scale);
inline int text_height(int scale) { return glyph_height * scale; }

struct TextStyle {
  Rgba8 colour{20, 20, 20, 255};
  //! Drawn one scaled pixel around every glyph pixel first (keeps text legible on any background);
  //! alpha 0 = no outline. Overlapping outline squares blend repeatedly, so use an opaque outline.
  Rgba8 outline{255, 255, 255, 0};
  int scale = 2;  //!< integer magnification of the 5x8 glyphs, >= 1
};

//! Draws one line of text with its top-left corner at (x, y); clipped to the image.
void draw_text(Image& image, int x, int y, std::string_view text, const TextStyle& style);

//! A readable integer text scale for a picture whose shorter side is `short_side` pixels (1 for
//! thumbnails, 2 at ~800 px, more for posters).
int auto_text_scale(std::uint32_t short_side);

}  // namespace skinbank::render
