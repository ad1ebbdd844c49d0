#include "compute/render/colormap.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace skinbank::render {

Rgb viridis(float t) {
  // matplotlib's viridis at i/9, i = 0..9 (#440154 ... #fde725).
  static constexpr std::array<std::array<std::uint8_t, 3>, 10> stops{{{0x44, 0x01, 0x54},
                                                                      {0x48, 0x28, 0x78},
                                                                      {0x3e, 0x4a, 0x89},
                                                                      {0x31, 0x68, 0x8e},
                                                                      {0x26, 0x82, 0x8e},
                                                                      {0x1f, 0x9e, 0x89},
                                                                      {0x35, 0xb7, 0x79},
                                                                      {0x6d, 0xcd, 0x59},
                                                                      {0xb4, 0xde, 0x2c},
                                                                      {0xfd, 0xe7, 0x25}}};
  if (!std::isfinite(t)) t = 0.f;
  const float x = std::clamp(t, 0.f, 1.f) * float(stops.size() - 1);
  const std::size_t i = std::min(std::size_t(x), stops.size() - 2);
  const float f = x - float(i);
  auto channel = [&](int c) { return ((1.f - f) * stops[i][c] + f * stops[i + 1][c]) / 255.f; };
  const Rgba8 srgb{static_cast<std::uint8_t>(std::lround(channel(0) * 255.f)),
                   static_cast<std::uint8_t>(std::lround(channel(1) * 255.f)),
                   static_cast<std::uint8_t>(std::lround(channel(2) * 255.f)), 255};
  return to_linear(srgb);
}

}  // namespace skinbank::render
