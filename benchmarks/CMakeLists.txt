# Benchmark inputs and measurements.
# skinbank_generators: deterministic generators of benchmark scans (in-memory, no file I/O), tested
# from tests/benchmarks_tools. make_dense and degrade_scan: command-line tools around them.
add_library(skinbank_generators STATIC relief_noise.cpp dense_scan.cpp scan_degradation.cpp)
target_link_libraries(skinbank_generators PUBLIC skinbank_core PRIVATE TBB::tbb meshoptimizer::meshoptimizer)

# The tools read and write meshes through skinbank_stream.
add_executable(make_dense make_dense.cpp)
target_link_libraries(make_dense PRIVATE skinbank_generators skinbank_stream CLI11::CLI11 TBB::tbb)
add_executable(degrade_scan degrade_scan.cpp)
target_link_libraries(degrade_scan PRIVATE skinbank_generators skinbank_stream CLI11::CLI11)

# A bank of many subjects (copies of a real bank's), in one file and as an index over shards; it
# writes through the store's internal HDF5 helpers, so it links HDF5 itself.
add_executable(make_bank make_bank.cpp)
target_link_libraries(make_bank PRIVATE skinbank_store HDF5::HDF5 CLI11::CLI11)
# The time the library takes to open a bank, list it and read one subject's attributes.
add_executable(bank_open bank_open.cpp)
target_link_libraries(bank_open PRIVATE skinbank_store nlohmann_json::nlohmann_json)

# Google Benchmark microbenchmarks of the per-vertex kernels and PLY parsing; run by hand, not by ctest.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(skinbank_microbenchmarks skin_benchmark.cpp ply_benchmark.cpp)
  target_link_libraries(skinbank_microbenchmarks PRIVATE skinbank_compute skinbank_stream benchmark::benchmark
                                                         benchmark::benchmark_main)
  target_compile_definitions(skinbank_microbenchmarks PRIVATE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")
endif()

# The evidence figures of complete reconstruction: counts, errors, worst edge ratio.
add_executable(reconstruction_check reconstruction_check.cpp)
target_link_libraries(reconstruction_check PRIVATE skinbank_store skinbank_stream nlohmann_json::nlohmann_json)
# The numbers of a resolution augmentation of a degraded face against its clean face.
add_executable(augment_report augment_report.cpp)
target_link_libraries(augment_report PRIVATE skinbank_generators skinbank_compute skinbank_stream CLI11::CLI11)
# What a low-quality scan's ripples, spikes and holes leave in the base model.
add_executable(fit_robustness fit_robustness.cpp)
target_link_libraries(fit_robustness PRIVATE skinbank_generators skinbank_compute skinbank_stream CLI11::CLI11)
target_compile_definitions(fit_robustness PRIVATE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")
# Self-intersections of a bank's base models: unexaggerated, and the largest safe exaggeration.
add_executable(exaggeration_safety exaggeration_safety.cpp)
target_link_libraries(exaggeration_safety PRIVATE skinbank_pipeline CLI11::CLI11 nlohmann_json::nlohmann_json)
# How close the image landmarks come to the ICT-FaceKit identities' annotated points, and how long
# finding them takes.
add_executable(landmark_accuracy landmark_accuracy.cpp)
target_link_libraries(landmark_accuracy PRIVATE skinbank_landmarks skinbank_stream CLI11::CLI11
                                                nlohmann_json::nlohmann_json)
target_compile_definitions(landmark_accuracy PRIVATE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")
# Displacement maps against 3D skin: reconstruction errors of maps of several sizes.
add_executable(displacement_vs_skin displacement_vs_skin.cpp)
target_link_libraries(displacement_vs_skin PRIVATE skinbank_pipeline skinbank_store skinbank_stream
                                                   CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb)
# Landmarks and dense correspondence of the ICT-FaceKit identities composed with expressions.
add_executable(expression_correspondence expression_correspondence.cpp)
target_link_libraries(expression_correspondence PRIVATE skinbank_pipeline skinbank_landmarks skinbank_stream
                                                        CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(expression_correspondence PRIVATE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")
