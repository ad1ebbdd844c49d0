#pragma once
// Text set in a TrueType font, rasterised by FreeType (anti-aliased, with a halo that keeps it
// legible on any background), and the text settings the renderer measures and draws with: the
// typeface at a pixel size, or, without one, the built-in bitmap font at an integer scale. FreeType's
// headers stay in typeface.cpp. The font's bytes come from the caller (stream/font_file.h reads them):
// nothing here opens a file.
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "compute/render/bitmap_font.h"
#include "compute/render/image.h"

namespace skinbank::render {

//! One font face. Measuring and drawing are not thread-safe (FreeType renders into the face's slot):
//! one Typeface per thread that draws text.
class Typeface {
 public:
  //! \throw InvalidInput when FreeType cannot read `font` (the bytes of a .ttf or .otf file).
  explicit Typeface(std::vector<std::uint8_t> font);
  ~Typeface();
  Typeface(Typeface&&) noexcept;
  Typeface& operator=(Typeface&&) noexcept;
  Typeface(const Typeface&) = delete;
  Typeface& operator=(const Typeface&) = delete;

  //! Advance width of one line of `text` (UTF-8 is read byte by byte: ASCII and Latin-1 only) at
  //! `pixels` per em.
  int width(std::string_view text, int pixels) const;
  //! Line height (ascender to descender) at `pixels` per em.
  int line_height(int pixels) const;
  //! Draws one line with the top of its line box at y and its pen at x, in `colour`, over a halo of
  //! `halo_px` pixels in `halo` (alpha 0: none); clipped to the image.
  void draw(Image& image, int x, int y, std::string_view text, int pixels, Rgba8 colour, Rgba8 halo,
            int halo_px) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

//! How the renderer sets text: in `face` at `pixels` per em, or without a face in the bitmap font at
//! `scale`.
struct TextSetting {
  const Typeface* face = nullptr;
  int pixels = 16;
  int scale = 2;

  int width(std::string_view text) const;
  int height() const;
  //! Draws in style.colour over a halo of style.outline (as the bitmap font's outline).
  void draw(Image& image, int x, int y, std::string_view text, const TextStyle& style) const;
};

//! The text setting of a picture whose shorter side is `short_side` pixels: labels about a fortieth
//! of it (and at least 11 pixels) in `face`, or the bitmap font's auto_text_scale without one.
TextSetting text_setting_for(const Typeface* face, std::uint32_t short_side);

}  // namespace skinbank::render
