# Mesh and landmark file formats (chunked reading and writing), PNG output and file hashes.
# Knows nothing of store/ or of the geometry in compute/; sees only compute/core's vocabulary.
add_library(skinbank_stream STATIC
  detail/byte_source.cpp
  ply_reader.cpp
  obj_reader.cpp
  stl_reader.cpp
  mesh_reader.cpp
  mesh_writer.cpp
  landmarks.cpp
  file_hash.cpp
  png_writer.cpp
  output_guard.cpp
  partial_files.cpp
  message_text.cpp
  scan_extent.cpp)
target_link_libraries(skinbank_stream PUBLIC skinbank_core PRIVATE PNG::PNG PkgConfig::XXHASH)
