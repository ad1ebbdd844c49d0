#pragma once
// The `render` operation: pictures of mesh files or of a bank's subjects, one per (input, view),
// written as one PNG (a labelled sheet when there is more than one picture). Mesh files are read in
// chunks straight into the vectors the Embree scene then owns; a file whose whole-mesh render would
// exceed the memory budget is rendered from chunks of triangles (render::render_chunked).
//
// A bank input draws subjects instead of files: the base model, the scan reconstituted from its skin
// (the bank stores the skin, not the scan positions), the skin's signed offsets d as a heat map, or
// which scan vertices are mapped.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "compute/render/renderer.h"
#include "pipeline/progress.h"

namespace skinbank::pipeline {

//! What the picture of a bank's subject shows.
enum class SubjectPicture {
  Base,        //!< the base model (scan frame, faces after its Loop levels)
  Scan,        //!< the scan as the bank holds it: mapped vertices reconstituted, unmapped ones as stored,
               //!< every stored triangle
  SkinOffset,  //!< the scan coloured by its offset d (NaN, the plain surface colour, where unmapped)
  Mapping,     //!< the scan with mapped vertices at one end of the colour map, unmapped at the other, and
               //!< a legend with their counts
};
//! "base", "scan", "skin-offset" or "mapping". \throw InvalidInput ("`what`: ...") for another name.
SubjectPicture parse_subject_picture(const std::string& text);

//! How the surface of a mesh file is coloured.
enum class SurfaceColour {
  Colour,  //!< its vertex colours or its texture (a PNG the file names) when it has them, lit
  Shaded,  //!< the plain surface colour, lit: the shape alone
};
//! "colour" (or "color") or "shaded". \throw InvalidInput ("`colour`: ...") for another name.
SurfaceColour parse_surface_colour(const std::string& text);

//! Where the heat values of mesh files come from (`heat_file`).
enum class HeatSource {
  None,
  File,             //!< raw little-endian float32 values, one per vertex
  VertexDistance,   //!< |v_i - w_i| to another mesh of the same vertex count and order
  SurfaceDistance,  //!< distance of each vertex to the closest point of another surface
};

//! A close-up: the picture centred on a point or on a named landmark of the landmarks file.
struct Zoom {
  Vec3f center{0, 0, 0};        //!< mesh coordinates (when `landmark` is empty)
  std::string landmark;         //!< centre on this landmark instead
  std::optional<float> radius;  //!< half-width of the picture's shorter side, mesh units
                                //!< (absent: 10% of the mesh's bounding-box diagonal)
};

//! The command line's texts. Each \throw InvalidInput naming the option.
//! "x,y,z[,r]" or "NAME[,r]".
Zoom parse_zoom(const std::string& text);
//! "WxH" (or one number for a square), sides 1..32768; `option` names it in the message.
std::pair<std::uint32_t, std::uint32_t> parse_picture_size(const std::string& text,
                                                           const std::string& option);
//! transparent (or none), white, black, grey (gray), #rrggbb or #rrggbbaa.
render::Rgba8 parse_background(const std::string& text);
//! View names separated by commas, or one direction "x,y,z" to look along.
std::vector<render::View> parse_views(const std::string& text);
//! "min,max", finite, min <= max.
std::pair<float, float> parse_range(const std::string& text);

struct RenderPictureOptions {
  //! Mesh files (.ply, .obj, .stl), or one bank (by its name .h5/.hdf5 or its HDF5 signature).
  std::vector<std::filesystem::path> inputs;
  std::filesystem::path output;                     //!< PNG
  std::vector<render::View> views{render::View{}};  //!< one picture per input and view (default front)
  //! Size, anti-aliasing, camera, background, shading and the heat map's range and label, shared by
  //! every picture; the view, heat values, landmarks and close-up are set per picture.
  render::RenderOptions picture;
  //! Sheet layout (0 x 0: one row per input when there are several views, a few inputs side by side).
  std::uint32_t grid_columns = 0, grid_rows = 0;
  std::vector<std::string> labels;  //!< one per picture, input-major (empty: names when needed)
  //! CSV name,x,y,z, MeshLab .pp, CSV name,vertex or an iBUG-68 file (empty: none). On a bank's
  //! subject the points must be in its scan frame, the frame everything of it is drawn in: points
  //! that are not (a normalized-frame export) are refused.
  std::filesystem::path landmarks;
  bool stored_landmarks = false;  //!< bank input: draw each subject's stored landmarks (its scan frame)
  bool base_overlay = false;      //!< bank input: the subject's base model's edges over the picture
  //! Mesh files drawn whole and a bank's subjects' scans: their colours or texture, or the shape alone.
  //! (Rendered from chunks: the shape alone.)
  SurfaceColour colour = SurfaceColour::Colour;
  std::optional<Zoom> zoom;
  HeatSource heat = HeatSource::None;          //!< mesh files only
  std::filesystem::path heat_file;             //!< the values, mesh or surface `heat` reads
  std::vector<std::string> subjects;           //!< bank input: the subjects drawn (at least one)
  SubjectPicture what = SubjectPicture::Scan;  //!< bank input
  bool absolute = false;                       //!< SkinOffset: |d| instead of d
  //! Mesh files: above this estimate of a whole-mesh render, render from chunks that fit.
  std::uint64_t max_memory = 4ull << 30;
  std::uint64_t chunk_triangles = 0;  //!< mesh files: render from chunks of this many triangles (0 = auto)
};

struct RenderPictureResult {
  std::uint32_t width = 0, height = 0;  //!< of the written PNG
  std::size_t pictures = 0;
  //! The mesh files rendered from chunks, in order.
  struct Chunked {
    std::string name;  //!< file name
    std::uint64_t chunks = 0, chunk_triangles = 0;
  };
  std::vector<Chunked> chunked;
  double seconds = 0;  //!< after the input checks
};

//! Checks what can be checked without reading the inputs (output path, inputs not overwritten,
//! labels and grid against the picture count, options that need a bank or mesh files). \throw InvalidInput.
void validate(const RenderPictureOptions& o);

//! Renders every picture and writes o.output. \throw InvalidInput (see validate(); a memory budget too
//! small, unknown subjects or landmarks), FormatError for a damaged input, StoreError from the bank.
RenderPictureResult render_picture(const RenderPictureOptions& o, Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline
