# The skinbank command: wires stream/ (files), store/ (bank) and compute/ (geometry) together.
add_library(skinbank_cli_support STATIC
  common.cpp
  fit_job.cpp
  subject_frames.cpp
  correction_capture.cpp
  two_stage.cpp
  exaggeration_job.cpp
)
target_link_libraries(skinbank_cli_support PUBLIC skinbank_compute skinbank_landmarks skinbank_stream skinbank_store CLI11::CLI11
                                                  nlohmann_json::nlohmann_json TBB::tbb)
target_compile_definitions(skinbank_cli_support PUBLIC SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")

add_executable(skinbank
  main.cpp
  cmd_add.cpp
  cmd_list_info.cpp
  cmd_fit.cpp
  cmd_reconstitute.cpp
  cmd_render.cpp
  cmd_augment.cpp
  cmd_center.cpp
  cmd_verify.cpp
  cmd_landmarks.cpp
)
target_link_libraries(skinbank PRIVATE skinbank_cli_support skinbank_print_core skinbank_render)

# `skinbank print` runs this sibling executable (main.cpp hands it the arguments), so that only
# printing loads OpenVDB: linked into every command, its start-up cost 27 MiB of resident memory.
add_executable(skinbank-print
  main_print.cpp
  cmd_print.cpp
  cmd_reconstitute.cpp  # print bank.h5 reconstitutes first
)
target_link_libraries(skinbank-print PRIVATE skinbank_cli_support skinbank_print skinbank_render)
add_dependencies(skinbank skinbank-print)

# CLI11 is header-only and compiles about 10 s of code into every file that includes it (all the
# commands do); unity batches compile it a few times instead of once per command.
set_target_properties(skinbank_cli_support skinbank skinbank-print PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
