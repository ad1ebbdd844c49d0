# skinbank_print: a scanned surface made into a closed, printable mesh. OpenVDB is private:
# its headers appear only in printable_mesh.cpp.
# skinbank_print_core: the parts without OpenVDB (print units, the printability check, relief height
# maps), which other commands use too. Only what links skinbank_print loads libopenvdb, whose start-up
# alone touches many pages of resident memory (docs/design-notes.md); `skinbank` itself does not link
# it (cli/CMakeLists.txt: `print` runs in skinbank-print).
add_library(skinbank_print_core
  print_units.cpp
  print_check.cpp
  mesh_shells.cpp
  relief_heightmap.cpp)
target_link_libraries(skinbank_print_core
  PUBLIC skinbank_core
  PRIVATE skinbank_compute TBB::tbb)
add_library(skinbank_print
  printable_mesh.cpp
  print_decimation.cpp
  print_colours.cpp)
target_link_libraries(skinbank_print
  PUBLIC skinbank_core skinbank_print_core
  PRIVATE skinbank_compute
  PRIVATE OpenVDB::openvdb TBB::tbb meshoptimizer::meshoptimizer)
