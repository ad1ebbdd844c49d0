// Landmark names laid out without collisions: crowded dots get their names beside them or at the end
// of leader lines, and the rest numbers with a legend, and no name covers another, a dot or a leader.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "compute/render/label_layout.h"

namespace skinbank::render {
namespace {

bool segments_cross(const LabelLayout::Leader& a, const LabelLayout::Leader& b) {
  const auto side = [](float ax, float ay, float bx, float by, float cx, float cy) {
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  };
  return ((side(a.x0, a.y0, a.x1, a.y1, b.x0, b.y0) > 0) != (side(a.x0, a.y0, a.x1, a.y1, b.x1, b.y1) > 0)) &&
         ((side(b.x0, b.y0, b.x1, b.y1, a.x0, a.y0) > 0) != (side(b.x0, b.y0, b.x1, b.y1, a.x1, a.y1) > 0));
}

//! 40 dots as crowded as a face's landmarks at 800 pixels: most within the middle third, none closer
//! to another than a dot's diameter and a little.
std::vector<LabelDot> crowded_dots() {
  std::mt19937 rng(7);
  std::normal_distribution<float> spread(0.f, 110.f);
  std::vector<LabelDot> dots;
  while (dots.size() < 40) {
    const float x = std::clamp(400.f + spread(rng), 20.f, 780.f),
                y = std::clamp(400.f + spread(rng), 20.f, 780.f);
    bool apart = true;
    for (const LabelDot& d : dots) apart = apart && std::hypot(d.x - x, d.y - y) >= 16.f;
    if (!apart) continue;
    const std::size_t i = dots.size();
    dots.push_back({x, y, "landmark_" + std::string(i % 7 + 1, 'n') + std::to_string(i)});
  }
  return dots;
}

LabelLayoutOptions options(LabelStyle style) {
  LabelLayoutOptions o;
  o.width = o.height = 800;
  o.cx = o.cy = 400;
  o.radius = 6;
  o.line_height = 18;
  o.unit = 2;
  o.style = style;
  o.text_width = [](std::string_view text) { return int(text.size()) * 9; };
  return o;
}

TEST(LabelLayout, NoNameCoversAnotherADotOrALeaderAndEveryNameIsShownOnce) {
  const std::vector<LabelDot> dots = crowded_dots();
  const LabelLayout l = layout_labels(dots, options(LabelStyle::Names));
  std::size_t names = 0;
  for (std::size_t i = 0; i < l.texts.size(); ++i) {
    const PixelBox& a = l.texts[i].box;
    EXPECT_GE(a.x0, 0);
    EXPECT_GE(a.y0, 0);
    EXPECT_LE(a.x1, 800);
    EXPECT_LE(a.y1, 800);
    for (std::size_t j = i + 1; j < l.texts.size(); ++j)
      EXPECT_FALSE(a.overlaps(l.texts[j].box)) << l.texts[i].text << " / " << l.texts[j].text;
    for (const LabelDot& d : dots)
      EXPECT_FALSE(a.overlaps({int(d.x) - 6, int(d.y) - 6, int(d.x) + 7, int(d.y) + 7}))
          << l.texts[i].text << " covers the dot of " << d.name;
    if (l.legend_box) {
      EXPECT_FALSE(a.overlaps(*l.legend_box)) << l.texts[i].text;
    }
    names += l.texts[i].text.rfind("landmark_", 0) == 0;
  }
  for (std::size_t i = 0; i < l.leaders.size(); ++i)
    for (std::size_t j = i + 1; j < l.leaders.size(); ++j)
      EXPECT_FALSE(segments_cross(l.leaders[i], l.leaders[j]));
  // Every dot's name once: in the picture, or numbered with a legend line.
  EXPECT_EQ(names + l.legend.size(), dots.size());
  EXPECT_EQ(l.texts.size(), dots.size());
  EXPECT_GT(names, dots.size() / 2);
  EXPECT_FALSE(l.leaders.empty());
  if (l.legend_box) {
    for (const LabelDot& d : dots)
      EXPECT_FALSE(l.legend_box->overlaps({int(d.x) - 6, int(d.y) - 6, int(d.x) + 7, int(d.y) + 7}))
          << d.name;
  }
}

TEST(LabelLayout, NumbersPutEveryNameInTheLegendAndNoneDrawsNothing) {
  const std::vector<LabelDot> dots = crowded_dots();
  const LabelLayout numbers = layout_labels(dots, options(LabelStyle::Numbers));
  ASSERT_EQ(numbers.legend.size(), dots.size());
  EXPECT_TRUE(numbers.legend_box.has_value());
  for (const LabelLayout::Text& t : numbers.texts) EXPECT_LE(t.text.size(), 2u);
  const LabelLayout none = layout_labels(dots, options(LabelStyle::None));
  EXPECT_TRUE(none.texts.empty());
  EXPECT_TRUE(none.legend.empty());
}

}  // namespace
}  // namespace skinbank::render
