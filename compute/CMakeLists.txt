# Geometry on in-memory meshes: subdivision, normals, alignment, deformation, mapping, reconstruction.
add_library(skinbank_compute
  loop_subdivision.cpp
  vertex_normals.cpp
  similarity.cpp
  rbf_deformation.cpp
  embree_scene.cpp
  point_to_surface.cpp
  domain.cpp
  base_fitting.cpp
  auto_landmarks.cpp
  reconstitution.cpp
  detail_correction.cpp
  simplified_model.cpp
  vertex_clustering.cpp
  spilled_words.cpp
  triangle_intersection.cpp
  self_intersection.cpp
  face_regions.cpp
  template_fairing.cpp
  mouth_closure.cpp
  displacement_map.cpp
)
target_link_libraries(skinbank_compute PUBLIC skinbank_core Eigen3::Eigen TBB::tbb)
# Embree stays private: only embree_scene.cpp includes its headers.
target_link_libraries(skinbank_compute PRIVATE embree meshoptimizer::meshoptimizer)
