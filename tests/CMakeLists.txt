# Test executables: tests/<folder>/<unit>_test.cpp, one executable per unit, registered with ctest
# through gtest_discover_tests. Slow or large tests carry the CTest label "large" and are opt-in
# (ctest -L large); the default suite (ctest -LE large) stays fast on 2 cores.
include(GoogleTest)

add_library(skinbank_test_support INTERFACE)
target_include_directories(skinbank_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_definitions(skinbank_test_support INTERFACE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")
target_link_libraries(skinbank_test_support INTERFACE GTest::gtest GTest::gtest_main skinbank_core)

#! skinbank_add_test(<name> SOURCES <files...> LIBS <targets...> [LABELS <labels...>])
function(skinbank_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE skinbank_test_support ${ARG_LIBS})
  set(props "")
  if(ARG_LABELS)
    set(props PROPERTIES LABELS "${ARG_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${props})
endfunction()

add_subdirectory(stream)
add_subdirectory(store)
add_subdirectory(compute)
add_subdirectory(render)
add_subdirectory(print)
add_subdirectory(landmarks)
add_subdirectory(cli)
add_subdirectory(benchmarks_tools)
add_subdirectory(fuzz)
