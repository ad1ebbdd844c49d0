#include "compute/render/typeface.h"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace skinbank::render {

struct Typeface::Impl {
  std::vector<std::uint8_t> bytes;  // FreeType reads the face from here for its lifetime
  FT_Library library = nullptr;
  FT_Face face = nullptr;
  ~Impl() {
    if (face) FT_Done_Face(face);
    if (library) FT_Done_FreeType(library);
  }
  void size(int pixels) const { FT_Set_Pixel_Sizes(face, 0, FT_UInt(std::max(pixels, 1))); }
};

Typeface::Typeface(std::vector<std::uint8_t> font) : impl_(std::make_unique<Impl>()) {
  impl_->bytes = std::move(font);
  if (FT_Init_FreeType(&impl_->library) != 0) throw InvalidInput("font: FreeType cannot start");
  if (impl_->bytes.empty() || FT_New_Memory_Face(impl_->library, impl_->bytes.data(),
                                                 FT_Long(impl_->bytes.size()), 0, &impl_->face) != 0)
    throw InvalidInput("font: not a font FreeType can read");
}
Typeface::~Typeface() = default;
Typeface::Typeface(Typeface&&) noexcept = default;
Typeface& Typeface::operator=(Typeface&&) noexcept = default;

int Typeface::width(std::string_view text, int pixels) const {
  impl_->size(pixels);
  long advance = 0;
  for (unsigned char c : text)
    if (FT_Load_Char(impl_->face, c, FT_LOAD_DEFAULT) == 0) advance += impl_->face->glyph->advance.x;
  return int((advance + 63) / 64);
}

int Typeface::line_height(int pixels) const {
  impl_->size(pixels);
  const FT_Size_Metrics& m = impl_->face->size->metrics;
  return int((m.ascender - m.descender + 63) / 64);
}

void Typeface::draw(Image& image, int x, int y, std::string_view text, int pixels, Rgba8 colour, Rgba8 halo,
                    int halo_px) const {
  impl_->size(pixels);
  const FT_Face face = impl_->face;
  const int baseline = y + int((face->size->metrics.ascender + 63) / 64);
  // Two passes: every glyph's halo (its coverage spread by halo_px), then every glyph, so a halo never
  // covers a neighbouring glyph.
  for (int pass = halo.a > 0 && halo_px > 0 ? 0 : 1; pass < 2; ++pass) {
    long pen = long(x) * 64;
    for (unsigned char c : text) {
      if (FT_Load_Char(face, c, FT_LOAD_RENDER) != 0) continue;
      const FT_GlyphSlot g = face->glyph;
      const FT_Bitmap& b = g->bitmap;
      const int gx = int(pen / 64) + g->bitmap_left, gy = baseline - g->bitmap_top;
      for (unsigned row = 0; row < b.rows; ++row)
        for (unsigned col = 0; col < b.width; ++col) {
          const float coverage = b.buffer[row * unsigned(std::abs(b.pitch)) + col] / 255.f;
          if (coverage <= 0.f) continue;
          if (pass == 1) {
            image.blend(gx + int(col), gy + int(row), colour, coverage);
            continue;
          }
          for (int dy = -halo_px; dy <= halo_px; ++dy)
            for (int dx = -halo_px; dx <= halo_px; ++dx)
              if (dx * dx + dy * dy <= halo_px * halo_px)
                image.blend(gx + int(col) + dx, gy + int(row) + dy, halo, coverage * 0.35f);
        }
      pen += g->advance.x;
    }
  }
}

int TextSetting::width(std::string_view text) const {
  return face ? face->width(text, pixels) : text_width(text, scale);
}
int TextSetting::height() const { return face ? face->line_height(pixels) : text_height(scale); }
void TextSetting::draw(Image& image, int x, int y, std::string_view text, const TextStyle& style) const {
  if (!face) return draw_text(image, x, y, text, style);
  face->draw(image, x, y, text, pixels, style.colour, style.outline, std::max(1, pixels / 9));
}

TextSetting text_setting_for(const Typeface* face, std::uint32_t short_side) {
  TextSetting t;
  t.face = face;
  t.scale = auto_text_scale(short_side);
  t.pixels = std::max(11, int(std::lround(double(short_side) / 40.0)));
  return t;
}

}  // namespace skinbank::render
