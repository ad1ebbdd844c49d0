#include "compute/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "compute/render/bitmap_font.h"
#include "compute/render/colormap.h"
#include "compute/render/label_layout.h"
#include "compute/render/typeface.h"
#include "core/errors.h"

namespace skinbank::render {
namespace {

constexpr float pi = 3.14159265358979f;

Vec3f unit_or_throw(const Vec3f& v, const char* what) {
  if (!is_finite(v) || squared_norm(v) == 0.f)
    throw InvalidInput(std::string("render: ") + what + " is zero or not finite");
  return normalized(v);
}

// An orthonormal camera frame: right, up, forward (the viewing direction).
struct Frame {
  Vec3f right, up, forward;
};
Frame make_frame(const View& view) {
  Frame f;
  f.forward = unit_or_throw(view.direction, "the view direction");
  Vec3f up = view.up;
  if (!is_finite(up) || norm(cross(f.forward, normalized(up))) < 1e-3f)
    up = std::abs(f.forward.y) > 0.9f ? Vec3f{0, 0, -1} : Vec3f{0, 1, 0};
  f.right = normalized(cross(f.forward, up));
  f.up = cross(f.right, f.forward);
  return f;
}

// Small integer hash (PCG output permutation) for reproducible per-pixel jitter.
std::uint32_t hash(std::uint32_t v) {
  std::uint32_t state = v * 747796405u + 2891336453u;
  std::uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}
float unit_float(std::uint32_t h) { return float(h >> 8) * (1.f / 16777216.f); }

std::string format_value(float v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", double(v));
  return buffer;
}

// Dark text with a white outline, or light text with a dark outline on a dark opaque background.
TextStyle text_style_on(Rgba8 background, int scale) {
  const float luminance = 0.2126f * background.r + 0.7152f * background.g + 0.0722f * background.b;
  if (background.a > 127 && luminance < 110.f) return {{235, 235, 235, 255}, {20, 20, 20, 255}, scale};
  return {{20, 20, 20, 255}, {255, 255, 255, 255}, scale};
}

// Distinct saturated colours for landmark dots (Okabe-Ito palette, readable for colour-blind viewers).
constexpr std::array<Rgba8, 7> landmark_colours{{{230, 159, 0, 255},
                                                 {86, 180, 233, 255},
                                                 {0, 158, 115, 255},
                                                 {240, 228, 66, 255},
                                                 {0, 114, 178, 255},
                                                 {213, 94, 0, 255},
                                                 {204, 121, 167, 255}}};

// Maps the scene to the picture: a world point to pixel coordinates, and a pixel position to a ray.
struct Camera {
  Frame frame;
  Projection projection = Projection::Orthographic;
  Vec3f center;          // orthographic: centre of the picture plane through the scene; perspective: target
  Vec3f eye;             // perspective only
  float pixel_size = 0;  // orthographic: world units per pixel
  float tan_per_pixel = 0;  // perspective: tan(angle) per pixel at the centre
  float cx = 0, cy = 0;     // picture centre in pixels
  float depth = 0;          // orthographic: how far behind the scene the rays start

  void ray(float px, float py, Vec3f& origin, Vec3f& direction) const {
    const float x = (px - cx), y = (cy - py);
    if (projection == Projection::Orthographic) {
      origin = center + frame.right * (x * pixel_size) + frame.up * (y * pixel_size) - frame.forward * depth;
      direction = frame.forward;
    } else {
      origin = eye;
      direction =
          normalized(frame.forward + frame.right * (x * tan_per_pixel) + frame.up * (y * tan_per_pixel));
    }
  }
  //! Pixel coordinates of p; false when p is behind a perspective camera.
  bool project(const Vec3f& p, float& px, float& py) const {
    if (projection == Projection::Orthographic) {
      const Vec3f d = p - center;
      px = cx + dot(d, frame.right) / pixel_size;
      py = cy - dot(d, frame.up) / pixel_size;
      return true;
    }
    const Vec3f d = p - eye;
    const float z = dot(d, frame.forward);
    if (z <= 0.f) return false;
    px = cx + dot(d, frame.right) / (z * tan_per_pixel);
    py = cy - dot(d, frame.up) / (z * tan_per_pixel);
    return true;
  }
};

// Extent of the mesh seen along the frame: min / max of its vertices' right and up coordinates.
struct Extent {
  float x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  void add(const Extent& o) {
    x0 = std::min(x0, o.x0);
    x1 = std::max(x1, o.x1);
    y0 = std::min(y0, o.y0);
    y1 = std::max(y1, o.y1);
  }
};
Extent projected_extent(const SceneVertices& scene, const Frame& frame) {
  const auto vertices = scene.positions();
  const auto referenced = scene.referenced();
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, vertices.size(), 1 << 16), Extent{},
      [&](const tbb::blocked_range<std::size_t>& r, Extent e) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          if (!referenced[i]) continue;
          const float x = dot(vertices[i], frame.right), y = dot(vertices[i], frame.up);
          e.x0 = std::min(e.x0, x);
          e.x1 = std::max(e.x1, x);
          e.y0 = std::min(e.y0, y);
          e.y1 = std::max(e.y1, y);
        }
        return e;
      },
      [](Extent a, const Extent& b) {
        a.add(b);
        return a;
      });
}

Camera make_camera(const SceneVertices& scene, const RenderOptions& o, std::uint32_t frame_width) {
  Camera cam;
  cam.frame = make_frame(o.view);
  cam.projection = o.projection;
  cam.cx = frame_width * 0.5f;
  cam.cy = o.height * 0.5f;
  const Box3f& box = scene.bounds();
  const float diagonal = std::max(box.diagonal(), 1e-20f);
  const float usable = std::max(1.f - 2.f * o.margin, 0.05f);
  const float short_side = float(std::min(frame_width, o.height));
  if (o.projection == Projection::Orthographic) {
    cam.depth = 2.f * diagonal;
    if (o.focus) {
      cam.center = o.focus->center;
      cam.pixel_size = 2.f * o.focus->radius / short_side;
      // Rays start behind the whole mesh, not just behind the focus point.
      cam.depth = 2.f * diagonal + norm(o.focus->center - box.center());
    } else {
      const Extent e = projected_extent(scene, cam.frame);
      const Vec3f c = box.center();
      const float along = dot(c, cam.frame.forward);
      cam.center = cam.frame.right * (0.5f * (e.x0 + e.x1)) + cam.frame.up * (0.5f * (e.y0 + e.y1)) +
                   cam.frame.forward * along;
      cam.pixel_size = std::max(
          {(e.x1 - e.x0) / (frame_width * usable), (e.y1 - e.y0) / (o.height * usable), diagonal * 1e-6f});
    }
  } else {
    const float half_angle = o.field_of_view * 0.5f * pi / 180.f;
    cam.tan_per_pixel = 2.f * std::tan(half_angle) / short_side;
    if (o.focus) {
      cam.center = o.focus->center;
      cam.eye = cam.center - cam.frame.forward * (o.focus->radius / std::tan(half_angle));
    } else {
      // Aim at the middle of the mesh's extent across the view, then back off just far enough that
      // every vertex falls inside the usable part of the picture: for a vertex at (x, y) across and z
      // along the view from the aim point, the eye distance d needs |x| / (d + z) <= tan_x.
      const Extent e = projected_extent(scene, cam.frame);
      cam.center = cam.frame.right * (0.5f * (e.x0 + e.x1)) + cam.frame.up * (0.5f * (e.y0 + e.y1)) +
                   cam.frame.forward * dot(box.center(), cam.frame.forward);
      const float tan_x = cam.tan_per_pixel * 0.5f * frame_width * usable;
      const float tan_y = cam.tan_per_pixel * 0.5f * o.height * usable;
      const auto vertices = scene.positions();
      const auto referenced = scene.referenced();
      const Frame frame = cam.frame;
      const Vec3f c = cam.center;
      const float distance = tbb::parallel_reduce(
          tbb::blocked_range<std::size_t>(0, vertices.size(), 1 << 16), 0.01f * diagonal,
          [&](const tbb::blocked_range<std::size_t>& r, float d) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
              if (!referenced[i]) continue;
              const Vec3f p = vertices[i] - c;
              const float z = dot(p, frame.forward);
              const float need =
                  std::max(std::abs(dot(p, frame.right)) / tan_x, std::abs(dot(p, frame.up)) / tan_y);
              d = std::max({d, need - z, 0.01f * diagonal - z});
            }
            return d;
          },
          [](float a, float b) { return std::max(a, b); });
      cam.eye = cam.center - cam.frame.forward * distance;
    }
  }
  return cam;
}

struct Light {
  Vec3f to_light;  // unit, toward the light
  float intensity;
};

// The texture's linear colour at (u, v): bilinear between the four nearest texels, repeating outside
// [0, 1], v upward.
Rgb texel(const Image& image, float u, float v) {
  if (!std::isfinite(u) || !std::isfinite(v)) return {};
  const float x = (u - std::floor(u)) * float(image.width) - 0.5f;
  const float y = (1.f - (v - std::floor(v))) * float(image.height) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float ax = x - fx, ay = y - fy;
  const auto wrap = [](long i, std::uint32_t n) {
    return std::uint32_t(((i % long(n)) + long(n)) % long(n));
  };
  Rgb sum{};
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const float weight = (dx ? ax : 1.f - ax) * (dy ? ay : 1.f - ay);
      const Rgb c = to_linear(image.at(wrap(long(fx) + dx, image.width), wrap(long(fy) + dy, image.height)));
      sum = {sum.r + c.r * weight, sum.g + c.g * weight, sum.b + c.b * weight};
    }
  return sum;
}

// Shades hits of `chunk` (the whole mesh or one chunk of it): faces from the chunk, positions,
// normals and heat values from the shared per-vertex data.
struct Shader {
  const SceneVertices& mesh;
  const RenderScene* chunk;
  const RenderOptions& o;
  std::array<Light, 2> lights;
  Rgb surface, back_face;
  bool heat = false;
  float heat_lo = 0, heat_scale = 0;

  bool is_back(const SurfaceHit& hit, const Vec3f& direction) const {
    const Tri& t = chunk->faces()[hit.triangle];
    const auto vertices = mesh.positions();
    const Vec3f& a = vertices[t[0]];
    return dot(cross(vertices[t[1]] - a, vertices[t[2]] - a), direction) > 0.f;
  }

  Rgb shade(const SurfaceHit& hit, const Vec3f& direction) const {
    const Tri& t = chunk->faces()[hit.triangle];
    const auto vertices = mesh.positions();
    const Vec3f& a = vertices[t[0]];
    Vec3f ng = normalized(cross(vertices[t[1]] - a, vertices[t[2]] - a));
    const float w = 1.f - hit.u - hit.v;
    Vec3f n = ng;
    if (o.smooth) {
      const auto normals = mesh.normals();
      const Vec3f s = normals[t[0]] * w + normals[t[1]] * hit.u + normals[t[2]] * hit.v;
      if (squared_norm(s) > 1e-12f) n = normalized(s);
    }
    const bool back = dot(ng, direction) > 0.f;
    if (back) {
      ng = -ng;
      n = -n;
    }
    const Vec3f view = -direction;
    // Interpolated normals can turn away from the eye near silhouettes; fall back to the face normal.
    if (dot(n, view) < 0.f) n = ng;

    Rgb base = back ? back_face : surface;
    if (!back && o.texture.image) {
      const std::array<float, 6>& c = o.texture.corners[hit.triangle];
      base = texel(*o.texture.image, c[0] * w + c[2] * hit.u + c[4] * hit.v,
                   c[1] * w + c[3] * hit.u + c[5] * hit.v);
    } else if (!back && !o.vertex_colours.empty()) {
      const Rgb c0 = to_linear(o.vertex_colours[t[0]]), c1 = to_linear(o.vertex_colours[t[1]]),
                c2 = to_linear(o.vertex_colours[t[2]]);
      base = {c0.r * w + c1.r * hit.u + c2.r * hit.v, c0.g * w + c1.g * hit.u + c2.g * hit.v,
              c0.b * w + c1.b * hit.u + c2.b * hit.v};
    }
    if (heat && !back) {
      const auto values = o.heat.values;
      const float s = values[t[0]] * w + values[t[1]] * hit.u + values[t[2]] * hit.v;
      if (std::isfinite(s)) base = viridis((s - heat_lo) * heat_scale);
    }
    if (o.shading == Shading::Unlit) return base;
    float diffuse = o.ambient, highlight = 0.f;
    for (const Light& l : lights) {
      diffuse += l.intensity * std::max(0.f, dot(n, l.to_light));
      const Vec3f h = normalized(l.to_light + view);
      highlight += l.intensity * std::pow(std::max(0.f, dot(n, h)), o.shininess);
    }
    highlight *= o.specular;
    return {base.r * diffuse + highlight, base.g * diffuse + highlight, base.b * diffuse + highlight};
  }
};

void validate(const SceneVertices& scene, const RenderOptions& o) {
  constexpr std::uint32_t max_side = 32768;
  if (o.width == 0 || o.height == 0 || o.width > max_side || o.height > max_side)
    throw InvalidInput("render: picture size must be 1..32768 pixels per side");
  if (o.samples < 1 || o.samples > 16) throw InvalidInput("render: samples per pixel side must be 1..16");
  if (!(o.field_of_view > 0.f && o.field_of_view < 179.f))
    throw InvalidInput("render: field of view must be in (0, 179) degrees");
  if (!(o.margin >= 0.f && o.margin < 0.5f)) throw InvalidInput("render: margin must be in [0, 0.5)");
  if (o.focus && (!is_finite(o.focus->center) || !(o.focus->radius > 0.f) || !std::isfinite(o.focus->radius)))
    throw InvalidInput("render: the zoom centre must be finite and its radius positive");
  if (!o.heat.values.empty() && o.heat.values.size() != scene.vertex_count())
    throw InvalidInput("render: the heat map has " + std::to_string(o.heat.values.size()) +
                       " values but the mesh has " + std::to_string(scene.vertex_count()) + " vertices");
  for (const Landmark& l : o.landmarks)
    if (!is_finite(l.position)) throw InvalidInput("render: landmark '" + l.name + "' is not finite");
  if (!o.vertex_colours.empty() && o.vertex_colours.size() != scene.vertex_count())
    throw InvalidInput("render: " + std::to_string(o.vertex_colours.size()) + " vertex colours for " +
                       std::to_string(scene.vertex_count()) + " vertices");
  if (o.texture.image && (o.texture.image->width == 0 || o.texture.image->height == 0))
    throw InvalidInput("render: an empty texture image");
}

// The colour bar: a vertical viridis gradient with max above and min below, in a strip at the right
// as wide as its numbers need. Its label goes above in lines that fit the strip (at word breaks; a
// word too long for it is shortened with "..."), so a long label never crowds the bar out.
struct ColourBar {
  int strip_width = 0;
  std::string top, bottom;
  std::vector<std::string> label;  // lines
};

//! `text` shortened to fit `width` with "..." at its end.
std::string shortened(const std::string& text, int width, const TextSetting& t) {
  if (t.width(text) <= width) return text;
  std::string s = text;
  while (!s.empty() && t.width(s + "...") > width) s.pop_back();
  return s + "...";
}

//! `text` in lines of at most `width` pixels, broken at spaces, at most `max_lines` of them (the last
//! shortened when more would be needed).
std::vector<std::string> wrapped(const std::string& text, int width, const TextSetting& t,
                                 std::size_t max_lines) {
  std::vector<std::string> lines;
  std::string line, rest = text;
  std::istringstream words(text);
  for (std::string word; words >> word;) {
    const std::string joined = line.empty() ? word : line + " " + word;
    if (t.width(joined) <= width || line.empty()) {
      line = joined;
      continue;
    }
    lines.push_back(line);
    line = word;
  }
  if (!line.empty()) lines.push_back(line);
  if (lines.size() > max_lines) {
    std::string last;
    for (std::size_t i = max_lines - 1; i < lines.size(); ++i) last += (last.empty() ? "" : " ") + lines[i];
    lines.resize(max_lines - 1);
    lines.push_back(last);
  }
  for (std::string& l : lines) l = shortened(l, width, t);
  return lines;
}

ColourBar plan_colour_bar(const HeatMap& heat, std::pair<float, float> range, const TextSetting& t,
                          std::uint32_t picture_width) {
  ColourBar bar;
  bar.top = format_value(range.second);
  bar.bottom = format_value(range.first);
  const int numbers = std::max(t.width(bar.top), t.width(bar.bottom));
  const int unit = std::max(1, t.height() / 8);
  // At most a third of the picture, and at least what the numbers need.
  const int widest = std::max(numbers + 8 * unit, int(picture_width) / 3);
  bar.strip_width = std::max(12 * unit, numbers) + 8 * unit;
  // A label wider than the numbers widens the strip up to a third of the picture, then wraps.
  if (!heat.label.empty()) {
    bar.strip_width =
        std::clamp(t.width(heat.label) + 6 * unit, bar.strip_width, std::max(bar.strip_width, widest));
    bar.label = wrapped(heat.label, bar.strip_width - 4 * unit, t, 3);
  }
  return bar;
}
void draw_colour_bar(Image& image, const ColourBar& bar, const TextSetting& t, Rgba8 background) {
  const int unit = std::max(1, t.height() / 8);
  const int x0 = int(image.width) - bar.strip_width;
  const int th = t.height();
  const int label_h = int(bar.label.size()) * th;
  const int bar_w = 6 * unit, bar_h = std::max(8, int(image.height * 0.6f) - label_h);
  const int bx = x0 + (bar.strip_width - bar_w) / 2;
  const int by = (int(image.height) - bar_h + label_h) / 2;
  const TextStyle style = text_style_on(background, t.scale);
  for (int y = 0; y < bar_h; ++y) {
    const Rgba8 c = to_srgb8(viridis(1.f - float(y) / float(std::max(bar_h - 1, 1))));
    image.fill_rect(bx, by + y, bar_w, 1, c);
  }
  // Thin dark frame so the bar reads on any background.
  image.fill_rect(bx - 1, by - 1, bar_w + 2, 1, style.colour);
  image.fill_rect(bx - 1, by + bar_h, bar_w + 2, 1, style.colour);
  image.fill_rect(bx - 1, by, 1, bar_h, style.colour);
  image.fill_rect(bx + bar_w, by, 1, bar_h, style.colour);
  auto centred = [&](const std::string& s, int y) {
    t.draw(image, x0 + (bar.strip_width - t.width(s)) / 2, y, s, style);
  };
  centred(bar.top, by - th - 2 * unit);
  centred(bar.bottom, by + bar_h + 2 * unit);
  for (std::size_t i = 0; i < bar.label.size(); ++i)
    centred(bar.label[i], by - th - 4 * unit - label_h + int(i) * th);
}

// Landmark dots first (hollow when hidden: the surface is hit clearly before the point along the eye
// ray through it), then their names where label_layout.h puts them.
struct LandmarkRay {
  bool in_view = false;  // false: behind a perspective camera, not drawn
  float px = 0, py = 0;  // where it is drawn
  Vec3f origin, direction;
  float t_far = 0;  // occluders count up to here
};

// The eye rays of the landmarks, then of the midpoints of the overlay's segments.
std::vector<LandmarkRay> landmark_rays(const SceneVertices& scene, const Camera& cam,
                                       const RenderOptions& o) {
  const float diagonal = std::max(scene.bounds().diagonal(), 1e-20f);
  std::vector<Vec3f> points;
  for (const Landmark& l : o.landmarks) points.push_back(l.position);
  for (const auto& [a, b] : o.overlay.segments) points.push_back((a + b) * 0.5f);
  std::vector<LandmarkRay> rays(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Landmark l{{}, points[i]};
    LandmarkRay& r = rays[i];
    r.in_view = cam.project(l.position, r.px, r.py);
    if (!r.in_view) continue;
    float t_point;
    if (cam.projection == Projection::Orthographic) {
      r.direction = cam.frame.forward;
      t_point = cam.depth + diagonal;
      r.origin = l.position - r.direction * t_point;
    } else {
      r.origin = cam.eye;
      t_point = norm(l.position - cam.eye);
      r.direction = (l.position - cam.eye) / t_point;
    }
    r.t_far = t_point - 0.01f * diagonal;
  }
  return rays;
}

// Marks in `hidden` the landmarks that `chunk` occludes (called once per chunk; hidden starts false).
void occlude_landmarks(const RenderScene& chunk, std::span<const LandmarkRay> rays,
                       std::vector<char>& hidden) {
  for (std::size_t i = 0; i < rays.size(); ++i)
    if (rays[i].in_view && !hidden[i])
      hidden[i] = chunk.occluded(rays[i].origin, rays[i].direction, 0.f, rays[i].t_far);
}

// The dots, then the names, numbers, leader lines and legend of their layout (label_layout.h).
void draw_landmarks(Image& image, std::span<const LandmarkRay> rays, const std::vector<char>& hidden,
                    const Camera& cam, const RenderOptions& o, const TextSetting& t, int frame_width) {
  const int unit = std::max(1, t.height() / 8);
  const float radius = o.marker_radius > 0.f ? o.marker_radius : 2.5f * float(unit);
  const Rgba8 outline{25, 25, 25, 255};
  const TextStyle style{{20, 20, 20, 255}, {255, 255, 255, 255}, t.scale};
  struct Placed {
    float x, y;
    std::size_t index;
  };
  std::vector<Placed> dots;
  for (std::size_t i = 0; i < o.landmarks.size(); ++i) {
    if (!rays[i].in_view) continue;
    const float px = rays[i].px, py = rays[i].py;
    const Rgba8 colour = landmark_colours[i % landmark_colours.size()];
    const float line = std::max(1.f, radius / 3.f);
    if (hidden[i]) {
      image.draw_ring(px, py, radius, line * 1.5f, outline);
      image.draw_ring(px, py, radius, line * 0.75f, colour);
    } else {
      image.fill_disc(px, py, radius + line * 0.7f, outline);
      image.fill_disc(px, py, radius, colour);
    }
    dots.push_back({px, py, i});
  }
  if (o.label_style == LabelStyle::None) return;
  std::vector<LabelDot> named;
  for (const Placed& d : dots) named.push_back({d.x, d.y, o.landmarks[d.index].name});
  // Names in the picture's text size, or (in a real font) a little smaller when most would otherwise be
  // numbered; a legend that would hide more than a third of the picture is left out, and the
  // picture then says how many points it shows instead of naming them.
  TextSetting text = t;
  LabelLayout layout;
  for (const float shrink : {1.f, 0.8f, 0.65f}) {
    text.pixels = std::max(8, int(std::lround(float(t.pixels) * shrink)));
    LabelLayoutOptions lo;
    lo.width = frame_width;  // names stay clear of the colour bar
    lo.height = int(image.height);
    lo.cx = cam.cx;
    lo.cy = cam.cy;
    lo.radius = radius + std::max(1.f, radius / 3.f);
    lo.line_height = text.height();
    lo.unit = unit;
    lo.style = o.label_style;
    lo.text_width = [&](std::string_view s) { return text.width(s); };
    layout = layout_labels(named, lo);
    if (!t.face || o.label_style == LabelStyle::Numbers || layout.legend.size() * 4 <= named.size()) break;
  }
  if (layout.legend_box) {
    const PixelBox& b = *layout.legend_box;
    if (3 * std::int64_t(b.x1 - b.x0) * (b.y1 - b.y0) > std::int64_t(frame_width) * image.height) {
      const std::string note = std::to_string(named.size()) + " landmarks: too many to name at this size";
      t.draw(image, 2 * unit, int(image.height) - t.height() - 2 * unit,
             shortened(note, frame_width - 4 * unit, t), style);
      return;
    }
  }
  // Leader lines under the names: a dark line with a light edge.
  for (const LabelLayout::Leader& l : layout.leaders) {
    const float length = std::hypot(l.x1 - l.x0, l.y1 - l.y0);
    const int steps = int(length * 2) + 1;
    for (int pass = 0; pass < 2; ++pass)
      for (int k = 0; k <= steps; ++k) {
        const float f = float(k) / float(steps);
        const float x = l.x0 + (l.x1 - l.x0) * f, y = l.y0 + (l.y1 - l.y0) * f;
        if (std::hypot(x - l.x0, y - l.y0) < radius) continue;
        if (pass == 0)
          image.fill_disc(x, y, std::max(1.f, float(unit) * 0.9f), {255, 255, 255, 200});
        else
          image.fill_disc(x, y, std::max(0.6f, float(unit) * 0.45f), {40, 40, 40, 255});
      }
  }
  for (const LabelLayout::Text& l : layout.texts) text.draw(image, l.x, l.y, l.text, style);
  if (!layout.legend_box) return;
  // The legend: its lines on a light panel, in columns; a line too long for its column is shortened.
  const PixelBox& panel = *layout.legend_box;
  image.fill_rect(panel.x0, panel.y0, panel.x1 - panel.x0, panel.y1 - panel.y0, {255, 255, 255, 210});
  const int per_column = layout.legend_lines_per_column;
  const int columns = (int(layout.legend.size()) + per_column - 1) / per_column;
  const int column_w = (panel.x1 - panel.x0 - 2 * unit) / columns;
  for (std::size_t i = 0; i < layout.legend.size(); ++i) {
    const int c = int(i) / per_column, r = int(i) % per_column;
    text.draw(image, panel.x0 + 2 * unit + c * column_w, panel.y0 + 2 * unit + r * text.height(),
              shortened(layout.legend[i], column_w - 4 * unit, text), style);
  }
}

}  // namespace

View named_view(std::string_view name) {
  const float s = 1.f / std::sqrt(2.f);
  if (name == "front") return {"front", {0, 0, -1}, {0, 1, 0}};
  if (name == "back") return {"back", {0, 0, 1}, {0, 1, 0}};
  if (name == "left") return {"left", {1, 0, 0}, {0, 1, 0}};
  if (name == "right") return {"right", {-1, 0, 0}, {0, 1, 0}};
  if (name == "top") return {"top", {0, -1, 0}, {0, 0, -1}};
  if (name == "bottom") return {"bottom", {0, 1, 0}, {0, 0, 1}};
  if (name == "three-quarter") return {"three-quarter", normalized(Vec3f{-s, -0.35f, -s}), {0, 1, 0}};
  throw InvalidInput("unknown view '" + std::string(name) +
                     "' (use front, back, left, right, top, bottom, three-quarter or a direction x,y,z)");
}

View view_along(const Vec3f& direction) {
  const Vec3f d = unit_or_throw(direction, "the view direction");
  View v;
  v.name = "custom";
  v.direction = d;
  v.up = std::abs(d.y) > 0.99f ? Vec3f{0, 0, d.y > 0 ? 1.f : -1.f} : Vec3f{0, 1, 0};
  return v;
}

std::pair<float, float> heat_range(const HeatMap& heat) {
  float lo = INFINITY, hi = -INFINITY;
  if (!heat.min || !heat.max) {
    for (float v : heat.values)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  }
  if (heat.min) lo = *heat.min;
  if (heat.max) hi = *heat.max;
  if (!std::isfinite(lo) || !std::isfinite(hi))
    throw InvalidInput("render: the heat map has no finite value and no range was given");
  if (lo > hi) throw InvalidInput("render: heat map range min > max");
  if (lo == hi) {
    lo -= 0.5f;
    hi += 0.5f;
  }
  return {lo, hi};
}

namespace {

// Everything one picture needs before tracing: text scale, colour bar, camera and lights.
struct Plan {
  TextSetting text;
  bool heat = false;
  std::pair<float, float> range{0.f, 1.f};
  ColourBar bar;
  std::uint32_t frame_width = 0;  // the picture without the colour-bar strip
  Camera cam;
  std::array<Light, 2> lights;
};

Plan plan_picture(const SceneVertices& mesh, const RenderOptions& o) {
  validate(mesh, o);
  Plan p;
  p.text = text_setting_for(o.typeface, std::min(o.width, o.height));
  if (o.text_scale > 0) {
    p.text.scale = o.text_scale;
    p.text.pixels = std::max(11, 8 * o.text_scale);
  }
  p.heat = !o.heat.values.empty();
  if (p.heat) {
    p.range = heat_range(o.heat);
    if (o.heat.colour_bar) p.bar = plan_colour_bar(o.heat, p.range, p.text, o.width);
  }
  if (p.bar.strip_width >= int(o.width) / 2) p.bar.strip_width = 0;  // a picture too narrow for a bar
  p.frame_width = o.width - std::uint32_t(p.bar.strip_width);
  p.cam = make_camera(mesh, o, p.frame_width);
  // Key light from the upper left in front of the subject, a weaker fill from the lower right, both
  // fixed to the camera so every view is lit alike.
  const Frame& f = p.cam.frame;
  p.lights = {Light{normalized(f.right * -0.45f + f.up * 0.55f - f.forward), 0.85f},
              Light{normalized(f.right * 0.6f - f.up * 0.2f - f.forward), 0.3f}};
  return p;
}

Shader make_shader(const Plan& p, const SceneVertices& mesh, const RenderScene* chunk,
                   const RenderOptions& o) {
  return Shader{mesh,
                chunk,
                o,
                p.lights,
                to_linear(o.surface),
                to_linear(o.back_face),
                p.heat,
                p.range.first,
                1.f / (p.range.second - p.range.first)};
}

// The nearest hit the picture draws along the ray, up to t_far, given `hit`, the ray's first hit:
// with hidden back faces the ray goes on through them (a bounded number of times: past that the
// sample is left empty). `back` is set when the hit drawn is a back face.
bool drawn_hit_from(const RenderScene& scene, const Shader& shader, const RenderOptions& o,
                    const Vec3f& origin, const Vec3f& direction, float t_far, SurfaceHit& hit, bool& back) {
  for (int k = 1;; ++k) {
    back = shader.is_back(hit, direction);
    if (!back || o.back_faces == BackFaces::Tinted) return true;
    if (k == 16) return false;
    const float t_near = std::nextafter(hit.t, INFINITY) + hit.t * 1e-6f;
    if (!scene.intersect(origin, direction, t_near, t_far, hit)) return false;
  }
}

// The ray of sample (i, j) of the n x n stratified, jittered samples of pixel (x, y); the jitter is a
// hash of the pixel and sample, so every path through the renderer traces the same rays.
void sample_ray(const Camera& cam, std::uint32_t x, std::uint32_t y, std::uint32_t i, std::uint32_t j,
                std::uint32_t n, Vec3f& origin, Vec3f& direction) {
  const float inv_n = 1.f / float(n);
  const std::uint32_t seed = hash(x * 73856093u ^ hash(y * 19349663u));
  const std::uint32_t h = hash(seed + (j * n + i) * 2654435761u);
  const float sx = x + (i + unit_float(h)) * inv_n;
  const float sy = y + (j + unit_float(hash(h))) * inv_n;
  cam.ray(sx, sy, origin, direction);
}

// Premultiplied accumulation of a pixel's samples, so the background colour does not bleed into edge
// colours of a transparent picture.
struct PixelSum {
  Rgb sum{};
  float alpha = 0.f;
  void hit(const Rgb& c) {
    sum = {sum.r + c.r, sum.g + c.g, sum.b + c.b};
    alpha += 1.f;
  }
  void miss(const Rgb& background, float background_alpha) {
    if (background_alpha <= 0.f) return;
    sum = {sum.r + background.r * background_alpha, sum.g + background.g * background_alpha,
           sum.b + background.b * background_alpha};
    alpha += background_alpha;
  }
  void store(Image& image, std::uint32_t x, std::uint32_t y, float inv_samples) const {
    if (alpha <= 0.f) return;  // stays the (transparent) background
    image.set(x, y, to_srgb8({sum.r / alpha, sum.g / alpha, sum.b / alpha}, alpha * inv_samples));
  }
};

// The picture in parallel tiles of 16x16 pixels (enough work per task, and coherent rays within a
// task): fn(rows, cols) for each tile, its pixels' ranges of y and x.
template <typename TileFn>
void for_each_tile(std::uint32_t height, std::uint32_t width, const TileFn& fn) {
  using Range = tbb::blocked_range2d<std::uint32_t>;
  tbb::parallel_for(Range(0, height, 16, 0, width, 16),
                    [&](const Range& tile) { fn(tile.rows(), tile.cols()); });
}

template <typename PixelFn>
void for_each_pixel(std::uint32_t height, std::uint32_t width, const PixelFn& fn) {
  for_each_tile(height, width, [&](const auto& rows, const auto& cols) {
    for (std::uint32_t y = rows.begin(); y != rows.end(); ++y)
      for (std::uint32_t x = cols.begin(); x != cols.end(); ++x) fn(x, y);
  });
}

// What a sample ray draws: its hit (when `drawn`), whether that is a back face, and the ray's direction.
struct Traced {
  bool drawn = false, back = false;
  SurfaceHit hit;
  Vec3f direction;
};

// Traces every sample ray of the picture in the parallel tiles of for_each_tile and calls
// fn(x, y, samples) for each pixel (x, y) with its n * n samples (sample j * n + i). t_far(x, y, q)
// bounds the ray of sample q. A tile's rays are cast together in blocks of 4x4 pixels, a pixel's
// samples side by side, so that a ray packet holds neighbouring, parallel (orthographic) or nearly
// parallel (perspective) rays.
template <typename FarFn, typename PixelFn>
void trace_samples(const RenderScene& scene, const Shader& shader, const RenderOptions& o, const Camera& cam,
                   std::uint32_t width, const FarFn& t_far, const PixelFn& fn) {
  const std::uint32_t n = o.samples, nn = n * n;
  for_each_tile(o.height, width, [&](const auto& rows, const auto& cols) {
    constexpr std::uint32_t block = 4;
    // The tile's pixels in the order their rays are cast.
    auto for_each = [&](const auto& visit) {
      for (std::uint32_t by = rows.begin(); by < rows.end(); by += block)
        for (std::uint32_t bx = cols.begin(); bx < cols.end(); bx += block)
          for (std::uint32_t y = by; y < std::min(by + block, rows.end()); ++y)
            for (std::uint32_t x = bx; x < std::min(bx + block, cols.end()); ++x) visit(x, y);
    };
    std::vector<Ray> rays;
    rays.reserve(std::size_t(rows.size()) * cols.size() * nn);
    for_each([&](std::uint32_t x, std::uint32_t y) {
      for (std::uint32_t q = 0; q < nn; ++q) {
        Ray r;
        sample_ray(cam, x, y, q % n, q / n, n, r.origin, r.direction);
        r.t_far = t_far(x, y, q);
        rays.push_back(r);
      }
    });
    std::vector<SurfaceHit> hits(rays.size());
    std::vector<std::uint8_t> met(rays.size());
    scene.intersect(rays, hits, met, o.projection == Projection::Orthographic);
    std::vector<Traced> samples(nn);
    std::size_t k = 0;
    for_each([&](std::uint32_t x, std::uint32_t y) {
      for (Traced& t : samples) {
        const Ray& r = rays[k];
        t = {};
        t.direction = r.direction;
        t.hit = hits[k];
        t.drawn = met[k] && drawn_hit_from(scene, shader, o, r.origin, r.direction, r.t_far, t.hit, t.back);
        ++k;
      }
      fn(x, y, std::span<const Traced>(samples));
    });
  });
}

// The overlay's segments whose midpoint the surface does not hide, as thin anti-aliased lines.
void draw_overlay(Image& image, std::span<const LandmarkRay> rays, const std::vector<char>& hidden,
                  const RenderOptions& o, const Plan& p) {
  const std::size_t first = o.landmarks.size();
  for (std::size_t k = 0; k < o.overlay.segments.size(); ++k) {
    if (!rays[k].in_view || hidden[first + k]) continue;
    float x0, y0, x1, y1;
    if (!p.cam.project(o.overlay.segments[k].first, x0, y0) ||
        !p.cam.project(o.overlay.segments[k].second, x1, y1))
      continue;
    const int steps = int(std::hypot(x1 - x0, y1 - y0) * 2) + 1;
    for (int i = 0; i <= steps; ++i) {
      const float f = float(i) / float(steps);
      image.fill_disc(x0 + (x1 - x0) * f, y0 + (y1 - y0) * f, o.overlay.width * 0.5f, o.overlay.colour);
    }
  }
}

// "back face" with a swatch of its colour in the lower right corner of the picture (left of the colour
// bar): the tint is otherwise easily taken for the surface's own colour.
void draw_back_face_legend(Image& image, const Plan& p, const RenderOptions& o) {
  const TextSetting& t = p.text;
  const int unit = std::max(1, t.height() / 8), h = t.height();
  const std::string text = "back faces (holes, flipped faces)";
  const int w = t.width(text) + h + 4 * unit;
  const int x = int(p.frame_width) - w - 2 * unit, y = int(image.height) - h - 3 * unit;
  if (x < 0) return;
  const Rgba8 frame = text_style_on(o.background, t.scale).colour;
  image.fill_rect(x - 1, y - 1, h - 2 * unit + 2, h - 2 * unit + 2, frame);
  image.fill_rect(x, y, h - 2 * unit, h - 2 * unit, o.back_face);
  t.draw(image, x + h, y - unit, text, text_style_on(o.background, t.scale));
}

void finish_picture(Image& image, const Plan& p, const RenderOptions& o, std::span<const LandmarkRay> rays,
                    const std::vector<char>& hidden, std::uint64_t back_samples) {
  if (p.bar.strip_width > 0) draw_colour_bar(image, p.bar, p.text, o.background);
  // A closed surface shows a few back faces at its silhouette, where the triangles meet the eye ray
  // edge-on: the legend is for the back faces one can see (more than a thousandth of the picture).
  const std::uint64_t samples = std::uint64_t(p.frame_width) * o.height * o.samples * o.samples;
  if (back_samples * 1000 > samples && o.back_faces == BackFaces::Tinted && o.back_face_legend)
    draw_back_face_legend(image, p, o);
  if (!o.overlay.segments.empty()) draw_overlay(image, rays.subspan(o.landmarks.size()), hidden, o, p);
  if (!o.landmarks.empty()) draw_landmarks(image, rays, hidden, p.cam, o, p.text, int(p.frame_width));
}

}  // namespace

Image render(const RenderScene& scene, const RenderOptions& o) {
  if (o.texture.image && o.texture.corners.size() != scene.face_count())
    throw InvalidInput("render: texture coordinates for " + std::to_string(o.texture.corners.size()) +
                       " faces, the mesh has " + std::to_string(scene.face_count()));
  const SceneVertices& mesh = scene.shared_vertices();
  const Plan p = plan_picture(mesh, o);
  const Shader shader = make_shader(p, mesh, &scene, o);
  Image image(o.width, o.height, o.background);
  const Rgb background = to_linear(o.background);
  const float background_alpha = o.background.a / 255.f;
  const std::uint32_t n = o.samples;
  const float inv_samples = 1.f / float(n * n);
  std::atomic<std::uint64_t> back_samples{0};
  trace_samples(
      scene, shader, o, p.cam, p.frame_width,
      [](std::uint32_t, std::uint32_t, std::uint32_t) { return INFINITY; },
      [&](std::uint32_t x, std::uint32_t y, std::span<const Traced> samples) {
        PixelSum px;
        for (const Traced& t : samples)
          if (t.drawn) {
            px.hit(shader.shade(t.hit, t.direction));
            if (t.back) back_samples.fetch_add(1, std::memory_order_relaxed);
          } else {
            px.miss(background, background_alpha);
          }
        px.store(image, x, y, inv_samples);
      });
  const auto rays = landmark_rays(mesh, p.cam, o);
  std::vector<char> hidden(rays.size(), 0);
  occlude_landmarks(scene, rays, hidden);
  finish_picture(image, p, o, rays, hidden, back_samples);
  return image;
}

std::uint64_t chunked_render_bytes(const RenderOptions& o) {
  return std::uint64_t(o.width) * o.height * o.samples * o.samples * sizeof(float) * 4;
}

std::vector<Image> render_chunked(const SceneVertices& mesh, const ChunkSource& chunks,
                                  std::span<const RenderOptions> options) {
  if (!mesh.finished()) throw InvalidInput("render: the mesh's vertices are not finished");
  if (options.empty()) return {};
  for (const RenderOptions& o : options)
    if (o.texture.image)
      throw InvalidInput("render: a texture is drawn on a whole mesh only (its faces in one scene)");
  // The nearest hit so far of every sample ray of every picture: its distance and shaded colour.
  struct Sample {
    float t = INFINITY;
    Rgb colour;
    bool back = false;
  };
  struct Picture {
    Plan plan;
    std::vector<Sample> samples;
    std::vector<LandmarkRay> rays;
    std::vector<char> hidden;
    std::unique_ptr<std::atomic<std::uint64_t>> back_samples =
        std::make_unique<std::atomic<std::uint64_t>>(0);
  };
  std::vector<Picture> pictures;
  pictures.reserve(options.size());
  for (const RenderOptions& o : options) {
    Picture pic;
    pic.plan = plan_picture(mesh, o);
    pic.samples.resize(std::size_t(pic.plan.frame_width) * o.height * o.samples * o.samples);
    pic.rays = landmark_rays(mesh, pic.plan.cam, o);
    pic.hidden.assign(pic.rays.size(), 0);
    pictures.push_back(std::move(pic));
  }
  std::uint64_t chunk_count = 0;
  chunks([&](const RenderScene& chunk) {
    if (&chunk.shared_vertices() != &mesh)
      throw InvalidInput("render: a chunk does not share the mesh's vertices");
    ++chunk_count;
    for (std::size_t k = 0; k < options.size(); ++k) {
      const RenderOptions& o = options[k];
      Picture& pic = pictures[k];
      const Shader shader = make_shader(pic.plan, mesh, &chunk, o);
      const std::uint32_t n = o.samples, w = pic.plan.frame_width;
      trace_samples(
          chunk, shader, o, pic.plan.cam, w,
          [&](std::uint32_t x, std::uint32_t y, std::uint32_t q) {
            return pic.samples[(std::size_t(y) * w + x) * n * n + q].t;
          },
          [&](std::uint32_t x, std::uint32_t y, std::span<const Traced> traced) {
            Sample* s = &pic.samples[(std::size_t(y) * w + x) * n * n];
            for (const Traced& t : traced) {
              // Strictly nearer only: at equal depth the earlier chunk keeps the sample.
              if (t.drawn && t.hit.t < s->t) *s = {t.hit.t, shader.shade(t.hit, t.direction), t.back};
              ++s;
            }
          });
      occlude_landmarks(chunk, pic.rays, pic.hidden);
    }
  });
  if (chunk_count == 0 && mesh.face_count() > 0) throw InvalidInput("render: no chunk was given");
  std::vector<Image> images;
  images.reserve(options.size());
  for (std::size_t k = 0; k < options.size(); ++k) {
    const RenderOptions& o = options[k];
    const Picture& pic = pictures[k];
    Image image(o.width, o.height, o.background);
    const Rgb background = to_linear(o.background);
    const float background_alpha = o.background.a / 255.f;
    const std::uint32_t n = o.samples, w = pic.plan.frame_width;
    const float inv_samples = 1.f / float(n * n);
    for_each_pixel(o.height, w, [&](std::uint32_t x, std::uint32_t y) {
      PixelSum px;
      const Sample* s = &pic.samples[(std::size_t(y) * w + x) * n * n];
      for (std::uint32_t q = 0; q < n * n; ++q, ++s)
        if (s->t < INFINITY) {
          px.hit(s->colour);
          if (s->back) pic.back_samples->fetch_add(1, std::memory_order_relaxed);
        } else {
          px.miss(background, background_alpha);
        }
      px.store(image, x, y, inv_samples);
    });
    finish_picture(image, pic.plan, o, pic.rays, pic.hidden, *pic.back_samples);
    images.push_back(std::move(image));
  }
  return images;
}

Image compose_sheet(std::span<const Image> images, const SheetOptions& o) {
  if (images.empty()) throw InvalidInput("sheet: no pictures");
  const std::uint32_t count = std::uint32_t(images.size());
  std::uint32_t cols = o.columns, rows = o.rows;
  if (cols == 0 && rows == 0) cols = std::uint32_t(std::ceil(std::sqrt(double(count))));
  if (cols == 0) cols = (count + rows - 1) / rows;
  if (rows == 0) rows = (count + cols - 1) / cols;
  if (std::uint64_t(cols) * rows < count)
    throw InvalidInput("sheet: " + std::to_string(count) + " pictures do not fit a " + std::to_string(cols) +
                       "x" + std::to_string(rows) + " grid");
  if (!o.labels.empty() && o.labels.size() != images.size())
    throw InvalidInput("sheet: " + std::to_string(o.labels.size()) + " labels for " + std::to_string(count) +
                       " pictures");
  std::uint32_t cell_w = 0, cell_h = 0;
  for (const Image& im : images) {
    cell_w = std::max(cell_w, im.width);
    cell_h = std::max(cell_h, im.height);
  }
  TextSetting t = text_setting_for(o.typeface, std::min(cell_w, cell_h));
  if (o.text_scale > 0) {
    t.scale = o.text_scale;
    t.pixels = std::max(11, 8 * o.text_scale);
  }
  const int scale = std::max(1, t.height() / 8);
  bool any_label = false;
  for (const auto& l : o.labels) any_label = any_label || !l.empty();
  const std::uint32_t label_h = any_label ? std::uint32_t(t.height() + 6 * scale) : 0;
  const std::uint32_t sp = o.spacing;
  Image sheet(sp + cols * (cell_w + sp), sp + rows * (label_h + cell_h + sp), o.background);
  const TextStyle style = text_style_on(o.background, scale);
  for (std::uint32_t k = 0; k < count; ++k) {
    const int x0 = int(sp + (k % cols) * (cell_w + sp));
    const int y0 = int(sp + (k / cols) * (label_h + cell_h + sp));
    const Image& im = images[k];
    sheet.draw_image(im, x0 + int(cell_w - im.width) / 2, y0 + int(label_h) + int(cell_h - im.height) / 2);
    if (any_label) {
      const std::string l = shortened(o.labels[k], int(cell_w), t);
      t.draw(sheet, x0 + (int(cell_w) - t.width(l)) / 2, y0 + 3 * scale, l, style);
    }
  }
  return sheet;
}

}  // namespace skinbank::render
