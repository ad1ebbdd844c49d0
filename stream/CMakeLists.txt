# Mesh and landmark file formats (chunked reading and writing), PNG output and file hashes.
# Knows nothing of store/ or of the geometry in compute/; sees only core's vocabulary.
add_library(skinbank_stream
  detail/byte_source.cpp
  ply_reader.cpp
  obj_reader.cpp
  stl_reader.cpp
  mesh_reader.cpp
  mesh_writer.cpp
  landmarks.cpp
  file_hash.cpp
  png_writer.cpp
  obj_texcoords.cpp
  texture_file.cpp
  ibug68.cpp
  font_file.cpp

  output_guard.cpp
  side_files.cpp
  partial_files.cpp
  message_text.cpp
  csv_line.cpp
  scan_extent.cpp)
target_link_libraries(skinbank_stream PUBLIC skinbank_core PRIVATE PNG::PNG PkgConfig::XXHASH)
# OpenEXR float images (displacement maps), in a library of their own: only `skinbank export` needs them.
if(TARGET OpenEXR::OpenEXR)
  add_library(skinbank_exr exr_image.cpp)
  target_link_libraries(skinbank_exr PUBLIC skinbank_core PRIVATE OpenEXR::OpenEXR)
endif()
# 3MF files (print -o x.3mf), in a library of their own: only printing links lib3mf.
add_library(skinbank_3mf threemf_file.cpp)
target_link_libraries(skinbank_3mf PUBLIC skinbank_core PRIVATE skinbank_stream PkgConfig::LIB3MF)
