# Header-only vocabulary shared by every library: small vector types, triangles, the error hierarchy.
add_library(skinbank_core INTERFACE)
# Installed, the headers keep their folders under include/skinbank (#include "pipeline/add.h").
target_include_directories(skinbank_core INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/skinbank>)
target_compile_features(skinbank_core INTERFACE cxx_std_20)
# The warnings are this project's own; the sanitizers, when on, are needed by whatever links the
# instrumented libraries.
target_link_libraries(skinbank_core INTERFACE $<BUILD_INTERFACE:skinbank_warnings>)
if(SKINBANK_SANITIZE)
  target_link_options(skinbank_core INTERFACE $<INSTALL_INTERFACE:-fsanitize=address,undefined>)
endif()
target_compile_definitions(skinbank_core INTERFACE SKINBANK_VERSION="${PROJECT_VERSION}")
