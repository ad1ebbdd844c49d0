# skinbank_print: a scanned surface made into a closed, printable mesh (issue 7). OpenVDB is private:
# its headers appear only in printable_mesh.cpp.
add_library(skinbank_print STATIC
  print_units.cpp
  print_check.cpp
  relief_heightmap.cpp
  printable_mesh.cpp)
target_link_libraries(skinbank_print
  PUBLIC skinbank_core
  PRIVATE skinbank_compute
  PRIVATE OpenVDB::openvdb TBB::tbb)
