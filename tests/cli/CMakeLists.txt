# End-to-end tests of the skinbank command on the real data.
skinbank_add_test(cli_pipeline_test SOURCES cli_pipeline_test.cpp LIBS skinbank_stream skinbank_store nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(cli_pipeline_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(cli_pipeline_test skinbank)
skinbank_add_test(complete_reconstruction_test SOURCES complete_reconstruction_test.cpp
                  LIBS skinbank_stream skinbank_store nlohmann_json::nlohmann_json HDF5::HDF5 LABELS e2e)
target_compile_definitions(complete_reconstruction_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(complete_reconstruction_test skinbank)

# augment, center, regions and steered exaggeration; the low-quality input comes from the
# benchmark degrader.
if(SKINBANK_BUILD_BENCHMARKS)
  skinbank_add_test(augment_test SOURCES augment_test.cpp
                    LIBS skinbank_generators skinbank_compute skinbank_stream skinbank_store nlohmann_json::nlohmann_json LABELS e2e)
  target_compile_definitions(augment_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
  add_dependencies(augment_test skinbank)
endif()
if(SKINBANK_BUILD_BENCHMARKS)
  skinbank_add_test(augment_identity_test SOURCES augment_identity_test.cpp
                    LIBS skinbank_generators skinbank_compute skinbank_stream LABELS large)
  target_compile_definitions(augment_identity_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
  add_dependencies(augment_identity_test skinbank)
endif()
# Kills and full disks at a fixed sample of points in the default suite; at every point of the sweep in
# BankReliabilityFullSweep (large).
skinbank_add_test(bank_reliability_test SOURCES bank_reliability_test.cpp
                  LIBS skinbank_store HDF5::HDF5 nlohmann_json::nlohmann_json LABELS e2e
                  LARGE_TESTS "BankReliabilityFullSweep.*")
target_compile_definitions(bank_reliability_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(bank_reliability_test skinbank)
# The 13-subject shared bank exaggerated by 1 (about a minute: 13 fits and captures).
skinbank_add_test(exaggeration_safety_test SOURCES exaggeration_safety_test.cpp
                  LIBS skinbank_compute skinbank_store nlohmann_json::nlohmann_json LABELS large)
target_compile_definitions(exaggeration_safety_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(exaggeration_safety_test skinbank)
# Hostile and mistaken input end to end: outputs naming inputs, non-regular inputs, absurd values,
# edited banks, deep JSON, file size limits, interrupts and the error contract.
skinbank_add_test(hostile_input_test SOURCES hostile_input_test.cpp LIBS HDF5::HDF5 LABELS e2e)
target_compile_definitions(hostile_input_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(hostile_input_test skinbank skinbank-print)
# Automatic correspondence: image landmarks, the fit-quality gate, landmarks kept with the subject.
skinbank_add_test(correspondence_test SOURCES correspondence_test.cpp
                  LIBS skinbank_stream nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(correspondence_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(correspondence_test skinbank)
skinbank_add_test(print_shells_test SOURCES print_shells_test.cpp LIBS skinbank_print_core skinbank_stream skinbank_3mf LABELS e2e)
target_compile_definitions(print_shells_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(print_shells_test skinbank)
skinbank_add_test(export_test SOURCES export_test.cpp
                  LIBS skinbank_pipeline skinbank_stream skinbank_exr skinbank_store nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(export_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(export_test skinbank)
# build --manifest: failed rows, resumption, the summary, adds at once.
skinbank_add_test(build_test SOURCES build_test.cpp LIBS skinbank_store nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(build_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(build_test skinbank)
# Scan attributes (colours, normals, texture coordinates) through add, reconstitute and transfer.
skinbank_add_test(scan_attributes_test SOURCES scan_attributes_test.cpp LIBS skinbank_compute skinbank_stream LABELS e2e)
target_compile_definitions(scan_attributes_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(scan_attributes_test skinbank)
# A coloured, textured OBJ: colours, shared texture coordinates and the image beside every output.
skinbank_add_test(texture_output_test SOURCES texture_output_test.cpp LIBS skinbank_stream LABELS e2e)
target_compile_definitions(texture_output_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(texture_output_test skinbank)
# Landmark files: iBUG-68 input, landmarks found and exported, drawn in the picture's frame.
skinbank_add_test(landmark_files_test SOURCES landmark_files_test.cpp
                  LIBS skinbank_stream skinbank_store nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(landmark_files_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(landmark_files_test skinbank)
# skinbank report, read back through headless Chromium (skipped without it).
skinbank_add_test(report_test SOURCES report_test.cpp LIBS nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(report_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(report_test skinbank)
# Open3D opens what skinbank writes (colours, normals, the texture): python3-open3d, skipped without it.
if(SKINBANK_PYTHON_EXECUTABLE)
  add_test(NAME open3d_check COMMAND ${SKINBANK_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/open3d_check.py)
  set_tests_properties(open3d_check PROPERTIES
                       ENVIRONMENT "SKINBANK_EXE=$<TARGET_FILE:skinbank>;SKINBANK_DEFAULT_DATA=${SKINBANK_DEFAULT_DATA}"
                       SKIP_RETURN_CODE 77 LABELS e2e TIMEOUT 600)
endif()
# build --shard K/N and merge into an index bank, on the 13 shared scans.
skinbank_add_test(sharded_build_test SOURCES sharded_build_test.cpp LIBS skinbank_store HDF5::HDF5 LABELS e2e)
target_compile_definitions(sharded_build_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(sharded_build_test skinbank)
# skinbank-mpi build under mpirun (3 ranks, then 2), a rank killed mid-run (the test sets mpirun's
# environment itself: OpenMPI refuses to run as root, as CI does, without OMPI_ALLOW_RUN_AS_ROOT*, and
# LeakSanitizer reports OpenMPI's own never-freed allocations inside libmpi, so the ranks alone run
# without leak checking).
if(TARGET skinbank-mpi)
  find_program(SKINBANK_MPIRUN mpirun)
  if(SKINBANK_MPIRUN)
    skinbank_add_test(mpi_build_test SOURCES mpi_build_test.cpp LIBS skinbank_pipeline skinbank_store HDF5::HDF5 LABELS e2e)
    target_compile_definitions(mpi_build_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>"
                                                      SKINBANK_MPI_EXE="$<TARGET_FILE:skinbank-mpi>"
                                                      SKINBANK_MPIRUN="${SKINBANK_MPIRUN}")
    add_dependencies(mpi_build_test skinbank skinbank-mpi)
  endif()
endif()
# Reliability round 3 end to end: one lock per file (links, hard links), index banks through links,
# outputs against shards and templates, bounded side files, the shard deal, ids that are folders.
skinbank_add_test(bank_identity_test SOURCES bank_identity_test.cpp LIBS skinbank_pipeline skinbank_store HDF5::HDF5 nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(bank_identity_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(bank_identity_test skinbank)
# Fault injection: the k-th write/pwrite/fsync/ftruncate/close/open/rename on the bank's files fails
# with EIO, ENOSPC or EFBIG (tests/fault/fault_shim.c, preloaded); a sample of k per edit command here,
# every k in scripts/fault-sweep.
add_library(skinbank_fault_shim MODULE ${PROJECT_SOURCE_DIR}/tests/fault/fault_shim.c)
target_link_libraries(skinbank_fault_shim PRIVATE ${CMAKE_DL_LIBS})
skinbank_add_test(fault_injection_test SOURCES fault_injection_test.cpp LIBS skinbank_store nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(fault_injection_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>"
                                                        SKINBANK_FAULT_SHIM="$<TARGET_FILE:skinbank_fault_shim>")
add_dependencies(fault_injection_test skinbank skinbank_fault_shim)
# Usage errors, suggestions, JSON errors and old flag names; the commands on a bank read the f26 bank
# of the hostile-input tests, made once per ctest run (hence e2e: the fixtures' folder).
skinbank_add_test(command_line_test SOURCES command_line_test.cpp LIBS nlohmann_json::nlohmann_json LABELS e2e)
target_compile_definitions(command_line_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>"
                                                      SKINBANK_COMPLETION="${PROJECT_SOURCE_DIR}/share/skinbank-completion.bash")
add_dependencies(command_line_test skinbank skinbank-print)
