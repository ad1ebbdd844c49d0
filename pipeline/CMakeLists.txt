# The operations users run (fit, add, reconstitute, augment, center, verify, render, export, print preparation) as
# library functions over stream/, store/ and compute/; the command line and the Python module are front
# ends over them.
add_library(skinbank_pipeline STATIC
  progress.cpp
  option_table.cpp
  operation_options.cpp
  process.cpp
  template_files.cpp
  subject_frames.cpp
  fit.cpp
  correction_capture.cpp
  two_stage.cpp
  exaggeration.cpp
  add.cpp
  reconstitute.cpp
  augment.cpp
  center.cpp
  verify.cpp
  bank_contents.cpp
  bank_edit.cpp
  build.cpp
  sharded_build.cpp
  distributed.cpp
  summary.cpp
  displacement.cpp
  render.cpp
  scan_landmarks.cpp
  landmark_export.cpp
  report.cpp
)
target_link_libraries(skinbank_pipeline PUBLIC skinbank_compute skinbank_landmarks skinbank_stream skinbank_store
                                               nlohmann_json::nlohmann_json TBB::tbb
                                        PRIVATE ${CMAKE_DL_LIBS})
target_compile_definitions(skinbank_pipeline PRIVATE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")

# Print preparation links OpenVDB (through skinbank_print); only skinbank-print and what asks for it
# load it.
add_library(skinbank_pipeline_print STATIC print.cpp print_report.cpp)
target_link_libraries(skinbank_pipeline_print PUBLIC skinbank_pipeline skinbank_print skinbank_print_core)

# Export (base models, displacement maps) writes OpenEXR through skinbank_exr; only what asks for it
# links OpenEXR (the Python module and skinbank-mpi do not).
if(TARGET skinbank_exr)
  add_library(skinbank_pipeline_export STATIC export.cpp)
  target_link_libraries(skinbank_pipeline_export PUBLIC skinbank_pipeline PRIVATE skinbank_exr nlohmann_json::nlohmann_json)
endif()
