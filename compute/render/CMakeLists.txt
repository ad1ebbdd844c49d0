# Headless renderer: Embree ray casting into RGBA images, text, colour maps, sheets.
# In-memory meshes only; the CLI reads files and writes PNGs.
add_library(skinbank_render STATIC
  bitmap_font.cpp
  colormap.cpp
  image.cpp
  render_scene.cpp
  renderer.cpp)
target_link_libraries(skinbank_render PUBLIC skinbank_core PRIVATE skinbank_compute embree TBB::tbb)
