# Headless renderer: Embree ray casting into RGBA images, text, colour maps, sheets.
# In-memory meshes only; the CLI reads files and writes PNGs.
find_package(Freetype REQUIRED)
add_library(skinbank_render
  bitmap_font.cpp
  typeface.cpp
  label_layout.cpp
  colormap.cpp
  image.cpp
  render_scene.cpp
  renderer.cpp)
target_link_libraries(skinbank_render PUBLIC skinbank_core PRIVATE skinbank_compute embree TBB::tbb Freetype::Freetype)
