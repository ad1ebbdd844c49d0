#include "compute/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "compute/core/errors.h"
#include "compute/render/bitmap_font.h"
#include "compute/render/colormap.h"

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

// The colour bar: a vertical viridis gradient with max above and min below, in a strip at the right.
struct ColourBar {
  int strip_width = 0;
  std::string top, bottom, label;
};
ColourBar plan_colour_bar(const HeatMap& heat, std::pair<float, float> range, int scale) {
  ColourBar bar;
  bar.top = format_value(range.second);
  bar.bottom = format_value(range.first);
  bar.label = heat.label;
  const int text =
      std::max({text_width(bar.top, scale), text_width(bar.bottom, scale), text_width(bar.label, scale)});
  bar.strip_width = std::max(12 * scale, text) + 8 * scale;
  return bar;
}
void draw_colour_bar(Image& image, const ColourBar& bar, int scale, Rgba8 background) {
  const int x0 = int(image.width) - bar.strip_width;
  const int bar_w = 6 * scale, bar_h = int(image.height * 0.6f);
  const int bx = x0 + (bar.strip_width - bar_w) / 2;
  const int by = (int(image.height) - bar_h) / 2;
  const TextStyle style = text_style_on(background, scale);
  for (int y = 0; y < bar_h; ++y) {
    const Rgba8 c = to_srgb8(viridis(1.f - float(y) / float(std::max(bar_h - 1, 1))));
    image.fill_rect(bx, by + y, bar_w, 1, c);
  }
  // Thin dark frame so the bar reads on any background.
  image.fill_rect(bx - 1, by - 1, bar_w + 2, 1, style.colour);
  image.fill_rect(bx - 1, by + bar_h, bar_w + 2, 1, style.colour);
  image.fill_rect(bx - 1, by, 1, bar_h, style.colour);
  image.fill_rect(bx + bar_w, by, 1, bar_h, style.colour);
  const int th = text_height(scale);
  auto centred = [&](const std::string& s, int y) {
    draw_text(image, x0 + (bar.strip_width - text_width(s, scale)) / 2, y, s, style);
  };
  centred(bar.top, by - th - 3 * scale);
  centred(bar.bottom, by + bar_h + 3 * scale);
  if (!bar.label.empty()) centred(bar.label, by - 2 * th - 6 * scale);
}

struct Rect {
  int x0, y0, x1, y1;  // half-open
  bool overlaps(const Rect& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
};

// Landmark dots first, then their names, each placed greedily at the first of a few spots around its
// dot (outward side first) that stays inside the picture and clear of every dot and name placed so
// far; crowded names fall back to a smaller font, then to the preferred spot.
// A landmark is hidden when the surface is hit clearly before the point along the eye ray through it.
struct LandmarkRay {
  bool in_view = false;  // false: behind a perspective camera, not drawn
  float px = 0, py = 0;  // where it is drawn
  Vec3f origin, direction;
  float t_far = 0;  // occluders count up to here
};

std::vector<LandmarkRay> landmark_rays(const SceneVertices& scene, const Camera& cam,
                                       const RenderOptions& o) {
  const float diagonal = std::max(scene.bounds().diagonal(), 1e-20f);
  std::vector<LandmarkRay> rays(o.landmarks.size());
  for (std::size_t i = 0; i < o.landmarks.size(); ++i) {
    const Landmark& l = o.landmarks[i];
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

void draw_landmarks(Image& image, std::span<const LandmarkRay> rays, const std::vector<char>& hidden,
                    const Camera& cam, const RenderOptions& o, int scale) {
  const float radius = 3.f * scale;
  const Rgba8 outline{25, 25, 25, 255};
  struct Placed {
    float x, y;
    std::size_t index;
  };
  std::vector<Placed> dots;
  std::vector<Rect> taken;
  for (std::size_t i = 0; i < o.landmarks.size(); ++i) {
    if (!rays[i].in_view) continue;
    const float px = rays[i].px, py = rays[i].py;
    const Rgba8 colour = landmark_colours[i % landmark_colours.size()];
    if (hidden[i]) {
      image.draw_ring(px, py, radius, 1.5f * scale, outline);
      image.draw_ring(px, py, radius, 0.75f * scale, colour);
    } else {
      image.fill_disc(px, py, radius + scale, outline);
      image.fill_disc(px, py, radius, colour);
    }
    const int r = int(std::ceil(radius)) + scale;
    taken.push_back({int(px) - r, int(py) - r, int(px) + r + 1, int(py) + r + 1});
    dots.push_back({px, py, i});
  }
  const Rect picture{0, 0, int(image.width), int(image.height)};
  for (const Placed& d : dots) {
    const std::string& name = o.landmarks[d.index].name;
    if (name.empty()) continue;
    const bool right_half = d.x >= cam.cx;
    // force: no clear spot exists, take the one that overlaps least (clipping counts as overlap).
    auto place = [&](int s, bool force) -> bool {
      const int w = text_width(name, s), h = text_height(s), gap = int(radius) + 3 * s;
      const int x = int(d.x), y = int(d.y);
      const std::array<std::pair<int, int>, 8> spots{{{x + gap, y - h / 2},
                                                      {x - gap - w, y - h / 2},
                                                      {x + gap, y - gap - h / 2},
                                                      {x + gap, y + gap - h / 2},
                                                      {x - gap - w, y - gap - h / 2},
                                                      {x - gap - w, y + gap - h / 2},
                                                      {x - w / 2, y - gap - h},
                                                      {x - w / 2, y + gap}}};
      long best_cost = std::numeric_limits<long>::max();
      Rect best{};
      for (std::size_t k = 0; k < spots.size(); ++k) {
        // Outward first: on the left half of the picture, try the left-hand spots before the right.
        std::size_t j = k;
        if (!right_half && k < 6) j = (k % 2 == 0) ? k + 1 : k - 1;
        const auto [tx, ty] = spots[j];
        const Rect box{tx - s, ty - s, tx + w + s, ty + h + s};
        long cost = 0;
        auto area = [](const Rect& a, const Rect& b) {
          return long(std::max(0, std::min(a.x1, b.x1) - std::max(a.x0, b.x0))) *
                 long(std::max(0, std::min(a.y1, b.y1) - std::max(a.y0, b.y0)));
        };
        cost += long(box.x1 - box.x0) * (box.y1 - box.y0) - area(box, picture);
        for (const Rect& t : taken) cost += area(box, t);
        if (cost < best_cost) {
          best_cost = cost;
          best = box;
        }
        if (cost == 0) break;
      }
      if (best_cost > 0 && !force) return false;
      draw_text(image, best.x0 + s, best.y0 + s, name, {{20, 20, 20, 255}, {255, 255, 255, 255}, s});
      taken.push_back(best);
      return true;
    };
    if (!place(scale, false) && !(scale > 1 && place(scale - 1, false))) place(std::max(scale - 1, 1), true);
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
  int scale = 1;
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
  p.scale = o.text_scale > 0 ? o.text_scale : auto_text_scale(std::min(o.width, o.height));
  p.heat = !o.heat.values.empty();
  if (p.heat) {
    p.range = heat_range(o.heat);
    if (o.heat.colour_bar) p.bar = plan_colour_bar(o.heat, p.range, p.scale);
  }
  if (p.bar.strip_width >= int(o.width) / 2) p.bar.strip_width = 0;  // too narrow a picture for a bar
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

// Tiles of 16x16 pixels: enough work per task, and coherent rays within a task.
template <typename PixelFn>
void for_each_pixel(std::uint32_t height, std::uint32_t width, const PixelFn& fn) {
  tbb::parallel_for(tbb::blocked_range2d<std::uint32_t>(0, height, 16, 0, width, 16),
                    [&](const tbb::blocked_range2d<std::uint32_t>& tile) {
                      for (std::uint32_t y = tile.rows().begin(); y != tile.rows().end(); ++y)
                        for (std::uint32_t x = tile.cols().begin(); x != tile.cols().end(); ++x) fn(x, y);
                    });
}

void finish_picture(Image& image, const Plan& p, const RenderOptions& o, std::span<const LandmarkRay> rays,
                    const std::vector<char>& hidden) {
  if (p.bar.strip_width > 0) draw_colour_bar(image, p.bar, p.scale, o.background);
  if (!o.landmarks.empty()) draw_landmarks(image, rays, hidden, p.cam, o, p.scale);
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
  for_each_pixel(o.height, p.frame_width, [&](std::uint32_t x, std::uint32_t y) {
    PixelSum px;
    for (std::uint32_t j = 0; j < n; ++j)
      for (std::uint32_t i = 0; i < n; ++i) {
        Vec3f origin, direction;
        sample_ray(p.cam, x, y, i, j, n, origin, direction);
        SurfaceHit hit;
        if (scene.intersect(origin, direction, 0.f, INFINITY, hit))
          px.hit(shader.shade(hit, direction));
        else
          px.miss(background, background_alpha);
      }
    px.store(image, x, y, inv_samples);
  });
  const auto rays = landmark_rays(mesh, p.cam, o);
  std::vector<char> hidden(rays.size(), 0);
  occlude_landmarks(scene, rays, hidden);
  finish_picture(image, p, o, rays, hidden);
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
  };
  struct Picture {
    Plan plan;
    std::vector<Sample> samples;
    std::vector<LandmarkRay> rays;
    std::vector<char> hidden;
  };
  std::vector<Picture> pictures;
  pictures.reserve(options.size());
  for (const RenderOptions& o : options) {
    Picture pic{plan_picture(mesh, o), {}, {}, {}};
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
      for_each_pixel(o.height, w, [&](std::uint32_t x, std::uint32_t y) {
        Sample* s = &pic.samples[(std::size_t(y) * w + x) * n * n];
        for (std::uint32_t j = 0; j < n; ++j)
          for (std::uint32_t i = 0; i < n; ++i, ++s) {
            Vec3f origin, direction;
            sample_ray(pic.plan.cam, x, y, i, j, n, origin, direction);
            SurfaceHit hit;
            // Strictly nearer only: at equal depth the earlier chunk keeps the sample.
            if (chunk.intersect(origin, direction, 0.f, s->t, hit) && hit.t < s->t)
              *s = {hit.t, shader.shade(hit, direction)};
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
        if (s->t < INFINITY)
          px.hit(s->colour);
        else
          px.miss(background, background_alpha);
      px.store(image, x, y, inv_samples);
    });
    finish_picture(image, pic.plan, o, pic.rays, pic.hidden);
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
  const int scale = o.text_scale > 0 ? o.text_scale : auto_text_scale(std::min(cell_w, cell_h));
  bool any_label = false;
  for (const auto& l : o.labels) any_label = any_label || !l.empty();
  const std::uint32_t label_h = any_label ? std::uint32_t(text_height(scale) + 6 * scale) : 0;
  const std::uint32_t sp = o.spacing;
  Image sheet(sp + cols * (cell_w + sp), sp + rows * (label_h + cell_h + sp), o.background);
  const TextStyle style = text_style_on(o.background, scale);
  for (std::uint32_t k = 0; k < count; ++k) {
    const int x0 = int(sp + (k % cols) * (cell_w + sp));
    const int y0 = int(sp + (k / cols) * (label_h + cell_h + sp));
    const Image& im = images[k];
    sheet.draw_image(im, x0 + int(cell_w - im.width) / 2, y0 + int(label_h) + int(cell_h - im.height) / 2);
    if (any_label) {
      const std::string& l = o.labels[k];
      draw_text(sheet, x0 + (int(cell_w) - text_width(l, scale)) / 2, y0 + 3 * scale, l, style);
    }
  }
  return sheet;
}

}  // namespace skinbank::render
