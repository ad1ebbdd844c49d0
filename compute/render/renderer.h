#pragma once
// Headless ray-cast pictures of one mesh: orthographic or perspective camera from a named
// view, framed on the mesh, Lambert + Blinn-Phong shading from interpolated area-weighted vertex
// normals, back faces tinted, N x N stratified jittered samples per pixel, tiles in parallel (TBB).
// Optional per-vertex heat map (viridis) with a colour bar, and landmarks drawn as named dots.
// No file I/O here: the CLI reads meshes and writes PNGs.
#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "compute/render/image.h"
#include "compute/render/label_layout.h"
#include "compute/render/render_scene.h"
#include "core/types.h"

namespace skinbank::render {

//! Where the camera looks from. `direction` is the direction the camera looks along (from the eye
//! into the scene); `up` is the picture's up, projected to be orthogonal to direction.
struct View {
  std::string name = "front";
  Vec3f direction{0, 0, -1};
  Vec3f up{0, 1, 0};
};

//! Named views for meshes with +y up and the face toward +z:
//!   front (looks along -z, +x to the right), back (along +z, so +x appears on the left),
//!   left (eye at -x, looks along +x), right (eye at +x, looks along -x),
//!   top (eye at +y, looks down, +z toward the bottom of the picture), bottom (eye at -y),
//!   three-quarter (eye at +x,+y,+z: front, 45 degrees toward +x, a little from above).
//! \throw InvalidInput for any other name (the message lists the names).
View named_view(std::string_view name);
//! A view along an explicit direction (need not be unit); up is +y unless the direction is (nearly)
//! vertical, then -z. \throw InvalidInput for a zero or non-finite direction.
View view_along(const Vec3f& direction);

enum class Projection { Orthographic, Perspective };
enum class Shading {
  Lit,    //!< Lambert + Blinn-Phong from two lights fixed to the camera
  Unlit,  //!< the surface (or heat) colour as is: exact colours, e.g. for reading a heat map
};

//! A close-up: the picture is centred on `center` (mesh units) and its shorter side spans
//! 2 * radius (orthographic) or the camera is 2*radius/fov away (perspective).
struct Focus {
  Vec3f center;
  float radius = 0;
};

struct Landmark {
  std::string name;
  Vec3f position;
};

//! Per-vertex scalars shown as colours; empty `values` = no heat map.
struct HeatMap {
  std::span<const float> values;  //!< one per scene vertex; NaN = no value (drawn in surface colour)
  std::optional<float> min, max;  //!< colour range; absent = finite min / max of values
  std::string label;              //!< printed above the colour bar (may be empty)
  bool colour_bar = true;         //!< a bar with its min and max printed at the right of the picture
};

//! A picture laid on the surface by texture coordinates (OBJ's convention: v = 0 at the image's bottom
//! row, coordinates outside [0, 1] repeat), sampled bilinearly.
struct Texture {
  const Image* image = nullptr;  //!< sRGB; null = no texture
  //! Per scene face, in the scene's face order: u0 v0 u1 v1 u2 v2 of its corners.
  std::span<const std::array<float, 6>> corners;
};

class Typeface;

//! What the picture does with back faces (the inside of a surface, seen through a hole or past its
//! border, or flipped triangles).
enum class BackFaces {
  Tinted,  //!< drawn in back_face, with a legend when any shows
  Hidden,  //!< not drawn: what lies behind them shows
};

struct RenderOptions {
  std::uint32_t width = 800, height = 800;  //!< pixels, 1..32768
  std::uint32_t samples = 2;                //!< anti-aliasing: samples x samples rays per pixel, 1..16
  View view;
  Projection projection = Projection::Orthographic;
  float field_of_view = 30.f;         //!< degrees across the shorter side (perspective only)
  std::optional<Focus> focus;         //!< absent = frame the whole mesh
  float margin = 0.05f;               //!< fraction of the shorter side kept free around the mesh
  Rgba8 background{0, 0, 0, 0};       //!< sRGB; alpha 0 = transparent
  Rgba8 surface{200, 196, 188, 255};  //!< sRGB colour of front faces
  Rgba8 back_face{200, 70, 60, 255};  //!< sRGB colour of back faces (reddish: holes, flipped faces)
  Shading shading = Shading::Lit;
  bool smooth = true;      //!< interpolated vertex normals (false = flat faces)
  float ambient = 0.12f;   //!< light from everywhere, relative to the key light
  float specular = 0.18f;  //!< Blinn-Phong highlight strength (0 = matte)
  float shininess = 40.f;  //!< Blinn-Phong exponent
  HeatMap heat;
  //! The surface's own colours on front faces instead of `surface` (a heat map wins over both): the
  //! texture when it has an image, else one sRGB colour per scene vertex (empty: none), interpolated.
  std::span<const Rgba8> vertex_colours;
  Texture texture;
  //! Line segments drawn over the picture where the surface does not hide them (their midpoint is
  //! not behind it by more than a hundredth of the mesh's diagonal): a base model's edges over its scan.
  struct Overlay {
    std::vector<std::pair<Vec3f, Vec3f>> segments;
    Rgba8 colour{20, 100, 220, 110};
    float width = 0.8f;  //!< pixels
  } overlay;
  std::vector<Landmark> landmarks;  //!< dots (hollow when hidden behind the surface) with names
  LabelStyle label_style = LabelStyle::Names;
  float marker_radius = 0;  //!< landmark dots' radius in pixels; 0 = from the text size
  BackFaces back_faces = BackFaces::Tinted;
  bool back_face_legend = true;  //!< with Tinted: say what the tint is when back faces show
  //! Labels, names and numbers in this font, sized to the picture (null: the bitmap font).
  const Typeface* typeface = nullptr;
  int text_scale = 0;  //!< font magnification; 0 = from the picture size
};

//! The colour range a heat map uses: given bounds, else the finite min / max of the values; a
//! degenerate range is widened to [v - 0.5, v + 0.5] around its value.
//! \throw InvalidInput when no value is finite and no range is given, or min > max.
std::pair<float, float> heat_range(const HeatMap& heat);

//! Renders the scene. \throw InvalidInput on options outside their documented ranges, a heat map
//! whose size differs from the scene's vertex count, or a non-finite view or focus.
Image render(const RenderScene& scene, const RenderOptions& options);

//! A mesh too large to hold with all its faces and one BVH, given as chunks: `chunks(visit)` calls
//! visit(scene) once for each chunk, a RenderScene over some of the faces on `mesh` (finished, see
//! render_scene.h), and may drop each chunk when visit returns. Every picture of `options` (e.g. several
//! views) is traced through every chunk in that one pass, keeping per sample ray the nearest hit's
//! depth and shaded colour (chunked_render_bytes() per picture), so memory is the mesh's vertices, one
//! chunk with its BVH and these buffers. The pictures equal render()'s of the whole mesh up to the rare
//! sample whose nearest hits in two chunks are at exactly the same depth.
//! \throw InvalidInput as render(), when a chunk is on other vertices, or when `chunks` gives none.
using ChunkVisitor = std::function<void(const RenderScene&)>;
using ChunkSource = std::function<void(const ChunkVisitor&)>;
std::vector<Image> render_chunked(const SceneVertices& mesh, const ChunkSource& chunks,
                                  std::span<const RenderOptions> options);
//! Bytes of the per-sample buffer render_chunked() keeps for one picture.
std::uint64_t chunked_render_bytes(const RenderOptions& options);

//! Several pictures in a grid, row by row, each cell as large as the largest picture, with an
//! optional label centred above each cell.
struct SheetOptions {
  std::uint32_t columns = 0;        //!< 0 = ceil(sqrt(count)) (with rows == 0)
  std::uint32_t rows = 0;           //!< 0 = as many as the columns need
  std::vector<std::string> labels;  //!< empty, or one per picture
  Rgba8 background{0, 0, 0, 0};
  std::uint32_t spacing = 8;           //!< pixels between cells and around the sheet
  const Typeface* typeface = nullptr;  //!< labels in this font (null: the bitmap font)
  int text_scale = 0;                  //!< 0 = from the cell size
};
//! \throw InvalidInput when there are no images, more images than columns*rows, or labels are given
//! with a count different from the images.
Image compose_sheet(std::span<const Image> images, const SheetOptions& options);

}  // namespace skinbank::render
