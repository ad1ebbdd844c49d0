#include "compute/render/label_layout.h"

#include <algorithm>
#include <cmath>

namespace skinbank::render {
namespace {

using Leader = LabelLayout::Leader;

bool crosses(const Leader& a, const Leader& b) {
  const auto side = [](float ax, float ay, float bx, float by, float cx, float cy) {
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  };
  const float d1 = side(a.x0, a.y0, a.x1, a.y1, b.x0, b.y0), d2 = side(a.x0, a.y0, a.x1, a.y1, b.x1, b.y1);
  const float d3 = side(b.x0, b.y0, b.x1, b.y1, a.x0, a.y0), d4 = side(b.x0, b.y0, b.x1, b.y1, a.x1, a.y1);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

struct Placer {
  std::span<const LabelDot> dots;
  const LabelLayoutOptions& o;
  std::vector<std::size_t> order;  // names nearest the middle first: crowded centres get near spots
  std::vector<PixelBox> dot_boxes;
  std::vector<PixelBox> taken;
  LabelLayout out;

  bool clear(const PixelBox& box) const {
    if (box.x0 < 0 || box.y0 < 0 || box.x1 > o.width || box.y1 > o.height) return false;
    for (const PixelBox& r : taken)
      if (box.overlaps(r)) return false;
    return true;
  }
  // A leader line may cross no name, no other dot and no other leader line.
  bool leader_clear(const Leader& l, const PixelBox& own_box) const {
    const auto own_dot = [&](const PixelBox& r) {
      return float(r.x0) <= l.x0 && l.x0 < float(r.x1) && float(r.y0) <= l.y0 && l.y0 < float(r.y1);
    };
    const float length = std::max(std::hypot(l.x1 - l.x0, l.y1 - l.y0), 1e-6f);
    for (float f = 0; f <= length; f += 2.f) {
      const int x = int(l.x0 + (l.x1 - l.x0) * f / length), y = int(l.y0 + (l.y1 - l.y0) * f / length);
      const PixelBox point{x, y, x + 1, y + 1};
      for (const PixelBox& r : taken)
        if (r.overlaps(point) && !own_dot(r) && !r.overlaps(own_box)) return false;
    }
    for (const Leader& other : out.leaders)
      if (crosses(l, other)) return false;
    return true;
  }

  // Lines per column of a legend of `count` lines of `line_w` pixels: a third of the height, more
  // when the columns would not fit across.
  int lines_per_column(std::size_t count, int line_w) const {
    const int h = o.line_height, unit = o.unit;
    int per_column = std::max(1, (o.height / 3) / h);
    const int most = std::max(1, (o.height - 4 * unit) / h);
    while (per_column < most &&
           ((int(count) + per_column - 1) / per_column) * (line_w + 4 * unit) + 2 * unit > o.width - 4 * unit)
      ++per_column;
    return per_column;
  }
  // The legend's panel in corner 0 lower left, 1 lower right, 2 upper left, 3 upper right.
  PixelBox legend_box(std::size_t count, int line_w, int corner) const {
    const int unit = o.unit, per_column = lines_per_column(count, line_w);
    const int columns = (int(count) + per_column - 1) / per_column;
    const int rows = std::min(int(count), per_column);
    const int w = std::min(columns * (line_w + 4 * unit) + 2 * unit, o.width - 4 * unit);
    const int ht = rows * o.line_height + 4 * unit;
    const int x = corner % 2 ? o.width - w - 2 * unit : 2 * unit;
    const int y = corner < 2 ? o.height - ht - 2 * unit : 2 * unit;
    return {x, y, x + w, y + ht};
  }

  bool place_text(const LabelDot& d, const std::string& text, int rings) {
    const int w = o.text_width(text), h = o.line_height, pad = o.unit;
    const float outward = d.x >= o.cx ? 0.f : float(M_PI);
    const float gap = o.radius + 3.f * float(o.unit);
    for (int ring = 0; ring < rings; ++ring) {
      const float distance =
          ring == 0 ? gap : gap * (1.f + 0.8f * float(ring)) + float(h) * 0.6f * float(ring);
      for (int k = 0; k < 24; ++k) {
        // 0, +1, -1, +2, -2, ... steps of 15 degrees from the outward direction.
        const int step = (k + 1) / 2 * (k % 2 ? 1 : -1);
        const float angle = outward + float(step) * float(M_PI) / 12.f;
        const float ax = d.x + std::cos(angle) * distance, ay = d.y - std::sin(angle) * distance;
        // The box touches the anchor with its side facing the dot.
        const int bx = std::cos(angle) >= 0.f ? int(ax) : int(ax) - w;
        const int by = int(ay) - h / 2;
        const PixelBox box{bx - pad, by - pad, bx + w + pad, by + h + pad};
        if (!clear(box)) continue;
        const Leader leader{d.x, d.y, std::clamp(d.x, float(box.x0), float(box.x1)),
                            std::clamp(d.y, float(box.y0), float(box.y1))};
        if (ring > 0 && !leader_clear(leader, box)) continue;
        taken.push_back(box);
        out.texts.push_back({bx, by, text, box});
        if (ring > 0) out.leaders.push_back(leader);
        return true;
      }
    }
    return false;
  }

  // A number beside the dot, or further out with a leader line as a name would be; where nothing is
  // clear (a dot among others closer than its number is wide), beside it all the same.
  void place_number(const LabelDot& d) {
    const std::string number = std::to_string(out.legend.size() + 1);
    out.legend.push_back(number + " " + d.name);
    if (place_text(d, number, 12)) return;
    const int nw = o.text_width(number), h = o.line_height, pad = o.unit, g = int(o.radius) + 2 * o.unit;
    const int x = int(d.x) + g, y = int(d.y) - h / 2;
    const PixelBox box{x - pad, y - pad, x + nw + pad, y + h + pad};
    taken.push_back(box);
    out.texts.push_back({x, y, number, box});
  }

  // Places every name (the dots in `numbers` as numbers first: they need the near spots most).
  void layout(const std::optional<PixelBox>& reserved, const std::vector<char>& numbers) {
    taken = dot_boxes;
    if (reserved) taken.push_back(*reserved);
    out = {};
    for (std::size_t i : order)
      if (numbers[i] && !dots[i].name.empty()) place_number(dots[i]);
    for (std::size_t i : order) {
      const LabelDot& d = dots[i];
      if (d.name.empty() || numbers[i]) continue;
      if (o.style == LabelStyle::Names && place_text(d, d.name, 7)) continue;
      place_number(d);
    }
  }
};

}  // namespace

LabelLayout layout_labels(std::span<const LabelDot> dots, const LabelLayoutOptions& o) {
  if (o.style == LabelStyle::None || dots.empty()) return {};
  Placer p{dots, o, {}, {}, {}, {}};
  const int r = int(std::ceil(o.radius));
  for (std::size_t i = 0; i < dots.size(); ++i) {
    const LabelDot& d = dots[i];
    p.dot_boxes.push_back({int(d.x) - r, int(d.y) - r, int(d.x) + r + 1, int(d.y) + r + 1});
    p.order.push_back(i);
  }
  std::stable_sort(p.order.begin(), p.order.end(), [&](std::size_t a, std::size_t b) {
    return std::hypot(dots[a].x - o.cx, dots[a].y - o.cy) < std::hypot(dots[b].x - o.cx, dots[b].y - o.cy);
  });
  std::vector<char> numbers(dots.size(), o.style == LabelStyle::Numbers ? 1 : 0);
  p.layout(std::nullopt, numbers);
  if (p.out.legend.empty()) return p.out;
  // Which dots got numbers: by their legend lines, "n name".
  for (const std::string& line : p.out.legend)
    for (std::size_t i = 0; i < dots.size(); ++i)
      if (line.substr(line.find(' ') + 1) == dots[i].name) numbers[i] = 1;
  // Names that found no spot are numbered: their legend's panel goes in the corner with the fewest dots
  // (room for one more line than now), and the names are placed again around it.
  int line_w = 0;
  for (const LabelDot& d : dots) line_w = std::max(line_w, o.text_width("99 " + d.name));
  const std::size_t count = p.out.legend.size() + 1;
  int best = 0;
  std::size_t fewest = dots.size() + 1;
  for (int corner = 0; corner < 4; ++corner) {
    const PixelBox box = p.legend_box(count, line_w, corner);
    std::size_t inside = 0;
    for (const PixelBox& d : p.dot_boxes) inside += box.overlaps(d);
    if (inside < fewest) fewest = inside, best = corner;
  }
  const PixelBox reserved = p.legend_box(count, line_w, best);
  p.layout(reserved, numbers);
  int used_w = 0;
  for (const std::string& line : p.out.legend) used_w = std::max(used_w, o.text_width(line));
  p.out.legend_lines_per_column = p.lines_per_column(p.out.legend.size(), used_w);
  const int columns =
      (int(p.out.legend.size()) + p.out.legend_lines_per_column - 1) / p.out.legend_lines_per_column;
  const int rows = std::min(int(p.out.legend.size()), p.out.legend_lines_per_column);
  const int w = std::min(columns * (used_w + 4 * o.unit) + 2 * o.unit, o.width - 4 * o.unit);
  const int h = rows * o.line_height + 4 * o.unit;
  // In the reserved box, against its outer edges.
  const int x = best % 2 ? reserved.x1 - w : reserved.x0, y = best < 2 ? reserved.y1 - h : reserved.y0;
  p.out.legend_box = PixelBox{x, y, x + w, y + h};
  return p.out;
}

}  // namespace skinbank::render
