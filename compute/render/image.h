#pragma once
// An 8-bit RGBA picture (straight, not premultiplied, alpha; rows top to bottom) and the few drawing
// operations the renderer needs: "over" compositing of single pixels and discs. The layout is exactly
// what stream/png_writer.h expects, so a rendered Image is written with write_png(w, h, image.rgba).
#include <cstdint>
#include <vector>

namespace skinbank::render {

struct Rgba8 {
  std::uint8_t r = 0, g = 0, b = 0, a = 0;
  friend constexpr bool operator==(const Rgba8&, const Rgba8&) = default;
};

//! Linear colour with components in [0, 1].
struct Rgb {
  float r = 0, g = 0, b = 0;
};

//! The 8-bit, gamma-encoded (sRGB transfer curve) colour of a linear colour, opaque.
Rgba8 to_srgb8(const Rgb& linear, float alpha = 1.f);
//! The linear colour of an sRGB-encoded 8-bit colour (alpha ignored).
Rgb to_linear(const Rgba8& srgb);

struct Image {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  //!< 4*width*height bytes

  Image() = default;
  //! \throw InvalidInput when width or height is 0 or above 32768.
  Image(std::uint32_t w, std::uint32_t h, Rgba8 fill = {});

  Rgba8 at(std::uint32_t x, std::uint32_t y) const {
    const std::uint8_t* p = &rgba[(std::size_t(y) * width + x) * 4];
    return {p[0], p[1], p[2], p[3]};
  }
  void set(std::uint32_t x, std::uint32_t y, Rgba8 c) {
    std::uint8_t* p = &rgba[(std::size_t(y) * width + x) * 4];
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
    p[3] = c.a;
  }
  //! Composites c over the pixel with coverage in [0, 1] (Porter-Duff "over", straight alpha); pixels
  //! outside the image are ignored, so callers may draw partly off-image shapes.
  void blend(int x, int y, Rgba8 c, float coverage = 1.f);
  //! Copies src with its top-left corner at (x, y) using "over"; the part outside is clipped.
  void draw_image(const Image& src, int x, int y);
  //! Fills the rectangle [x, x+w) x [y, y+h), clipped.
  void fill_rect(int x, int y, int w, int h, Rgba8 c);
  //! An anti-aliased disc of radius r (pixels) centred at (cx, cy) in pixel coordinates (pixel
  //! centres at +0.5).
  void fill_disc(float cx, float cy, float r, Rgba8 c);
  //! An anti-aliased ring (circle outline) of the given line width.
  void draw_ring(float cx, float cy, float r, float line_width, Rgba8 c);
};

}  // namespace skinbank::render
