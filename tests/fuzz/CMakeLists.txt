# Fuzz harnesses. Two ways to build them:
# - SKINBANK_FUZZ=ON (clang, build-fuzz/ made by scripts/fuzz): libFuzzer executables fuzz_<name>.
# - the normal and sanitizer builds: replay_<name>, the same harness driven by replay_main.cpp over
#   the seed corpus (made from the shared data by make_fuzz_seeds) and the committed findings in
#   findings/<name>/; that is the regression test of every past finding.
# harness name -> source and the extension of the scratch file it writes.
set(SKINBANK_FUZZ_HARNESSES ply obj stl landmarks_csv landmarks_pp bank bank_attributes bank_structure)
set(fuzz_source_ply fuzz_mesh.cpp)
set(fuzz_ext_ply .ply)
set(fuzz_source_obj fuzz_mesh.cpp)
set(fuzz_ext_obj .obj)
set(fuzz_source_stl fuzz_mesh.cpp)
set(fuzz_ext_stl .stl)
set(fuzz_source_landmarks_csv fuzz_landmarks.cpp)
set(fuzz_ext_landmarks_csv .csv)
set(fuzz_source_landmarks_pp fuzz_landmarks.cpp)
set(fuzz_ext_landmarks_pp .pp)
set(fuzz_source_bank fuzz_bank.cpp)
set(fuzz_ext_bank .h5)
# Structure-aware: the input is a list of edits applied to a bank made by the bank writer.
set(fuzz_source_bank_attributes fuzz_bank_attributes.cpp)
set(fuzz_ext_bank_attributes .h5)
set(fuzz_source_bank_structure fuzz_bank_structure.cpp)
set(fuzz_ext_bank_structure .h5)

add_executable(make_fuzz_seeds make_fuzz_seeds.cpp)
target_link_libraries(make_fuzz_seeds PRIVATE skinbank_stream skinbank_store)
target_compile_definitions(make_fuzz_seeds PRIVATE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")

foreach(h IN LISTS SKINBANK_FUZZ_HARNESSES)
  if(SKINBANK_FUZZ)
    set(target fuzz_${h})
    add_executable(${target} ${fuzz_source_${h}})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    set(target replay_${h})
    add_executable(${target} ${fuzz_source_${h}} replay_main.cpp)
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/findings/${h})
    add_test(NAME fuzz_replay_${h}
             COMMAND ${target} ${CMAKE_CURRENT_BINARY_DIR}/seeds/${h} ${CMAKE_CURRENT_SOURCE_DIR}/findings/${h})
    set_tests_properties(fuzz_replay_${h} PROPERTIES FIXTURES_REQUIRED fuzz_seeds
                         PASS_REGULAR_EXPRESSION "replayed [1-9][0-9]* inputs")
  endif()
  target_compile_definitions(${target} PRIVATE SKINBANK_FUZZ_EXTENSION="${fuzz_ext_${h}}")
  target_link_libraries(${target} PRIVATE skinbank_stream skinbank_store HDF5::HDF5 nlohmann_json::nlohmann_json)
endforeach()

if(NOT SKINBANK_FUZZ)
  # The data folder as every test finds it: $SKINBANK_DATA when set at test time, else the configured one.
  add_test(NAME fuzz_seeds COMMAND make_fuzz_seeds ${CMAKE_CURRENT_BINARY_DIR}/seeds)
  set_tests_properties(fuzz_seeds PROPERTIES FIXTURES_SETUP fuzz_seeds)
endif()
