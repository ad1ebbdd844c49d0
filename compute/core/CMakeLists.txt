# Header-only vocabulary shared by every library: small vector types, triangles, the error hierarchy.
add_library(skinbank_core INTERFACE)
target_include_directories(skinbank_core INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_features(skinbank_core INTERFACE cxx_std_20)
target_link_libraries(skinbank_core INTERFACE skinbank_warnings)
target_compile_definitions(skinbank_core INTERFACE SKINBANK_VERSION="${PROJECT_VERSION}")
