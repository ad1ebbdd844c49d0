# The skinbank command: parses the command line into the options of a pipeline/ operation, calls it and
# prints its result.
add_library(skinbank_cli_support STATIC
  common.cpp
  options.cpp
)
target_link_libraries(skinbank_cli_support PUBLIC skinbank_pipeline CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(skinbank
  main.cpp
  add.cpp
  list_info.cpp
  fit.cpp
  reconstitute.cpp
  render.cpp
  augment.cpp
  center.cpp
  verify.cpp
  landmarks.cpp
  export.cpp
  edit.cpp
  build.cpp
  report.cpp
)
target_link_libraries(skinbank PRIVATE skinbank_cli_support skinbank_pipeline_export skinbank_print_core)

# `skinbank print` runs this sibling executable (main.cpp hands it the arguments), so that only
# printing loads OpenVDB: linked into every command, its start-up would add to every command's
# resident memory (docs/design-notes.md).
add_executable(skinbank-print
  main_print.cpp
  print.cpp
)
target_link_libraries(skinbank-print PRIVATE skinbank_cli_support skinbank_pipeline_print)
add_dependencies(skinbank skinbank-print)

# CLI11 is header-only and compiles slowly into every file that includes it (all the commands do);
# unity batches compile it a few times instead of once per command.
set_target_properties(skinbank_cli_support skinbank skinbank-print PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
