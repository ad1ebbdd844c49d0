#include "compute/render/image.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/errors.h"

namespace skinbank::render {
namespace {

float srgb_encode(float v) {
  v = std::clamp(v, 0.f, 1.f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.f / 2.4f) - 0.055f;
}
float srgb_decode(float v) { return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f); }
std::uint8_t to_byte(float v) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.f, 1.f) * 255.f));
}

}  // namespace

Rgba8 to_srgb8(const Rgb& c, float alpha) {
  // Grey pictures (the landmark search's) have three equal channels: one power function, not three.
  const std::uint8_t r = to_byte(srgb_encode(c.r));
  const std::uint8_t g = c.g == c.r ? r : to_byte(srgb_encode(c.g));
  const std::uint8_t b = c.b == c.r ? r : c.b == c.g ? g : to_byte(srgb_encode(c.b));
  return {r, g, b, to_byte(alpha)};
}

Rgb to_linear(const Rgba8& c) {
  return {srgb_decode(c.r / 255.f), srgb_decode(c.g / 255.f), srgb_decode(c.b / 255.f)};
}

Image::Image(std::uint32_t w, std::uint32_t h, Rgba8 fill) : width(w), height(h) {
  constexpr std::uint32_t max_side = 32768;
  if (w == 0 || h == 0 || w > max_side || h > max_side)
    throw InvalidInput("image size " + std::to_string(w) + "x" + std::to_string(h) + " is outside 1..32768");
  rgba.resize(std::size_t(w) * h * 4);
  for (std::size_t i = 0; i < rgba.size(); i += 4) {
    rgba[i] = fill.r;
    rgba[i + 1] = fill.g;
    rgba[i + 2] = fill.b;
    rgba[i + 3] = fill.a;
  }
}

void Image::blend(int x, int y, Rgba8 c, float coverage) {
  if (x < 0 || y < 0 || x >= int(width) || y >= int(height)) return;
  const float sa = std::clamp(coverage, 0.f, 1.f) * c.a / 255.f;
  if (sa <= 0.f) return;
  std::uint8_t* p = &rgba[(std::size_t(y) * width + x) * 4];
  const float da = p[3] / 255.f;
  const float oa = sa + da * (1.f - sa);
  // Straight-alpha "over": colours are weighted by their alphas and renormalized by the result's.
  auto mix = [&](std::uint8_t s, std::uint8_t d) {
    return static_cast<std::uint8_t>(std::lround((s * sa + d * da * (1.f - sa)) / oa));
  };
  p[0] = mix(c.r, p[0]);
  p[1] = mix(c.g, p[1]);
  p[2] = mix(c.b, p[2]);
  p[3] = to_byte(oa);
}

void Image::draw_image(const Image& src, int x0, int y0) {
  for (std::uint32_t y = 0; y < src.height; ++y)
    for (std::uint32_t x = 0; x < src.width; ++x) blend(x0 + int(x), y0 + int(y), src.at(x, y));
}

void Image::fill_rect(int x0, int y0, int w, int h, Rgba8 c) {
  for (int y = std::max(y0, 0); y < std::min(y0 + h, int(height)); ++y)
    for (int x = std::max(x0, 0); x < std::min(x0 + w, int(width)); ++x) blend(x, y, c);
}

void Image::fill_disc(float cx, float cy, float r, Rgba8 c) {
  const int x0 = int(std::floor(cx - r - 1)), x1 = int(std::ceil(cx + r + 1));
  const int y0 = int(std::floor(cy - r - 1)), y1 = int(std::ceil(cy + r + 1));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const float d = std::hypot(x + 0.5f - cx, y + 0.5f - cy);
      blend(x, y, c, r + 0.5f - d);  // one pixel wide linear edge ramp
    }
}

void Image::draw_ring(float cx, float cy, float r, float line_width, Rgba8 c) {
  const float reach = r + line_width;
  const int x0 = int(std::floor(cx - reach - 1)), x1 = int(std::ceil(cx + reach + 1));
  const int y0 = int(std::floor(cy - reach - 1)), y1 = int(std::ceil(cy + reach + 1));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const float d = std::abs(std::hypot(x + 0.5f - cx, y + 0.5f - cy) - r);
      blend(x, y, c, line_width * 0.5f + 0.5f - d);
    }
}

}  // namespace skinbank::render
