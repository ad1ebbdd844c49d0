# Test executables: tests/<folder>/<unit>_test.cpp, one executable per unit, registered with ctest
# through gtest_discover_tests. Slow or large tests carry the CTest label "large" and are opt-in
# (ctest -L large); the default suite (ctest -LE large) stays fast on 2 cores.
include(GoogleTest)

add_library(skinbank_test_support INTERFACE)
target_include_directories(skinbank_test_support INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_definitions(skinbank_test_support INTERFACE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")
target_link_libraries(skinbank_test_support INTERFACE GTest::gtest GTest::gtest_main skinbank_core TBB::tbb)

# Banks and other files that several end-to-end test processes need are made once per ctest run
# into this folder (tests/common/shared_fixture.h); the setup test empties it at the start of every
# run, so no run sees an older build's files, and the cleanup test removes it at the end.
set(SKINBANK_TEST_FIXTURES ${CMAKE_BINARY_DIR}/test-fixtures)
add_test(NAME test_fixtures_clear COMMAND ${CMAKE_COMMAND} -E rm -rf ${SKINBANK_TEST_FIXTURES})
add_test(NAME test_fixtures_remove COMMAND ${CMAKE_COMMAND} -E rm -rf ${SKINBANK_TEST_FIXTURES})
set_tests_properties(test_fixtures_clear PROPERTIES FIXTURES_SETUP skinbank_test_fixtures)
set_tests_properties(test_fixtures_remove PROPERTIES FIXTURES_CLEANUP skinbank_test_fixtures)

# skinbank_add_test(name SOURCES ... [LIBS ...] [LABELS ...] [LARGE_TESTS filter]): a gtest executable
# whose tests ctest runs one process each. Tests labelled e2e may share fixtures made once per run (see
# above). LARGE_TESTS is a gtest filter (e.g. "Suite.*") of the executable's tests that also carry the
# label "large": the full sweeps whose sampled versions are in the default suite.
function(skinbank_add_test name)
  cmake_parse_arguments(ARG "" "LARGE_TESTS" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE skinbank_test_support ${ARG_LIBS})
  set(props "")
  if("e2e" IN_LIST ARG_LABELS)
    list(APPEND props ENVIRONMENT "SKINBANK_TEST_FIXTURES=${SKINBANK_TEST_FIXTURES}" FIXTURES_REQUIRED skinbank_test_fixtures)
  endif()
  if(ARG_LARGE_TESTS)
    # Only "large": gtest_discover_tests passes a property's value on split at its ";", so a list of
    # labels would not arrive as one. (e2e selects no tests; it only gives them the fixtures above.)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "${ARG_LARGE_TESTS}"
                         PROPERTIES LABELS large ${props})
    set(filter TEST_FILTER "-${ARG_LARGE_TESTS}")
  else()
    set(filter "")
  endif()
  if(ARG_LABELS)
    list(APPEND props LABELS "${ARG_LABELS}")
  endif()
  if(props)
    set(props PROPERTIES ${props})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${filter} ${props})
endfunction()

add_subdirectory(stream)
add_subdirectory(store)
add_subdirectory(compute)
add_subdirectory(render)
add_subdirectory(print)
add_subdirectory(landmarks)
add_subdirectory(pipeline)
add_subdirectory(cli)
add_subdirectory(benchmarks_tools)
add_subdirectory(python)
add_subdirectory(install)
add_subdirectory(fuzz)
