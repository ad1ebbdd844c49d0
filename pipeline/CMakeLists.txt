# The operations users run (fit, add, reconstitute, augment, center, verify, render, export, print preparation) as
# library functions over stream/, store/ and compute/; the command line and the Python module are front
# ends over them.
# skinbank_pipeline_core: the operations on a bank that fit no scan (reconstitute, center, verify,
# remove, rename, merge, compact, the options and the template lookup). It does not link dlib, so that
# a program that reads banks and reconstitutes needs only HDF5, TBB and Embree (and small libraries;
# the option tables name views through the renderer).
add_library(skinbank_pipeline_core
  progress.cpp
  option_table.cpp
  option_values.cpp
  operation_options.cpp
  process.cpp
  template_files.cpp
  subject_frames.cpp
  correction_capture.cpp
  two_stage.cpp
  exaggeration.cpp
  reconstitute.cpp
  center.cpp
  verify.cpp
  bank_contents.cpp
  bank_edit.cpp
  displacement.cpp
  landmark_export.cpp
)
target_link_libraries(skinbank_pipeline_core PUBLIC skinbank_compute skinbank_render skinbank_stream skinbank_store
                                                    nlohmann_json::nlohmann_json TBB::tbb
                                             PRIVATE ${CMAKE_DL_LIBS})
target_compile_definitions(skinbank_pipeline_core PRIVATE SKINBANK_DEFAULT_DATA="${SKINBANK_DEFAULT_DATA}")

# skinbank_pipeline: every operation. Fitting a scan (fit, add, augment, build, landmarks) finds its
# landmarks with dlib (skinbank_landmarks), and so does render when it draws automatic landmarks.
add_library(skinbank_pipeline
  fit.cpp
  scan_landmarks.cpp
  add.cpp
  augment.cpp
  build.cpp
  sharded_build.cpp
  distributed.cpp
  summary.cpp
  render.cpp
  report.cpp
)
target_link_libraries(skinbank_pipeline PUBLIC skinbank_pipeline_core skinbank_landmarks)

# Print preparation links OpenVDB (through skinbank_print); only skinbank-print and what asks for it
# load it.
add_library(skinbank_pipeline_print print.cpp print_report.cpp)
target_link_libraries(skinbank_pipeline_print PUBLIC skinbank_pipeline_core skinbank_print skinbank_print_core
  PRIVATE skinbank_3mf)

# Export (base models, displacement maps) writes OpenEXR through skinbank_exr; only what asks for it
# links OpenEXR (the Python module and skinbank-mpi do not).
if(TARGET skinbank_exr)
  add_library(skinbank_pipeline_export export.cpp)
  target_link_libraries(skinbank_pipeline_export PUBLIC skinbank_pipeline_core PRIVATE skinbank_exr nlohmann_json::nlohmann_json)
endif()
