#pragma once
// Where the names of landmark dots go in a picture, so that no name covers another name or a dot and
// none leaves the picture: beside its dot, or further out along one of 24 directions (outward first)
// with a leader line back to it that crosses no name, dot or other leader; a name with no such spot
// gets a number beside its dot and a line in a legend, whose panel takes the corner of the picture
// with the fewest dots (the names are then placed again around it). Nothing here draws.
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace skinbank::render {

//! How landmarks are named in the picture.
enum class LabelStyle {
  Names,    //!< each name beside its dot, or further out with a leader line; a number and a legend
            //!< line where no clear spot is left
  Numbers,  //!< a number beside every dot, the names in a legend
  None,     //!< dots only
};

//! A rectangle of pixels [x0, x1) x [y0, y1).
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool overlaps(const PixelBox& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

struct LabelDot {
  float x = 0, y = 0;  //!< the dot's centre, pixels
  std::string name;    //!< empty: no label
};

struct LabelLayoutOptions {
  int width = 0, height = 0;  //!< the area names may use (the picture without its colour bar)
  float cx = 0, cy = 0;       //!< the picture's centre: "outward" is away from it
  float radius = 3;           //!< the dots' radius, outline included, pixels
  int line_height = 10;       //!< text height, pixels
  int unit = 1;               //!< spacing unit, pixels (about an eighth of the text height)
  LabelStyle style = LabelStyle::Names;
  std::function<int(std::string_view)> text_width;  //!< pixels of one line of text
};

struct LabelLayout {
  struct Text {
    int x = 0, y = 0;  //!< top left
    std::string text;  //!< a name or a number
    PixelBox box;      //!< what it covers (with a pad of one unit)
  };
  struct Leader {
    float x0, y0, x1, y1;  //!< from the dot's centre to the name's box
  };
  std::vector<Text> texts;
  std::vector<Leader> leaders;
  std::vector<std::string> legend;  //!< "n name", in the numbers' order
  std::optional<PixelBox> legend_box;
  int legend_lines_per_column = 0;
};

//! Places the names of `dots`. \pre options.text_width is set.
LabelLayout layout_labels(std::span<const LabelDot> dots, const LabelLayoutOptions& options);

}  // namespace skinbank::render
