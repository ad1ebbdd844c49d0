# cmake --install: the two executables, the libraries with their public headers under
# include/skinbank/, the template and its feature points under share/skinbank/, and the CMake package
# (find_package(skinbank CONFIG): skinbank::skinbank, skinbank::pipeline, skinbank::store, ...).
# Every path is relative to the prefix, so an installation can be moved as a whole.
include(CMakePackageConfigHelpers)

install(TARGETS skinbank skinbank-print RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET skinbank-mpi)
  install(TARGETS skinbank-mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# skinbank::skinbank is everything a program that runs the operations needs.
add_library(skinbank_all INTERFACE)
target_link_libraries(skinbank_all INTERFACE skinbank_pipeline)
set(skinbank_exported skinbank_core skinbank_stream skinbank_store skinbank_compute skinbank_render
                      skinbank_print_core skinbank_print skinbank_landmarks skinbank_pipeline skinbank_pipeline_print
                      skinbank_exr skinbank_pipeline_export skinbank_all)
foreach(target IN LISTS skinbank_exported)
  string(REGEX REPLACE "^skinbank_" "" name ${target})
  if(name STREQUAL "all")
    set(name skinbank)
  endif()
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
endforeach()
install(TARGETS ${skinbank_exported} EXPORT skinbankTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/skinbank)
foreach(dir core compute stream store pipeline)
  # detail/ holds each library's internals (the steps of its operations, HDF5 types), not its API.
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/skinbank/${dir}
          FILES_MATCHING PATTERN "*.h" PATTERN "detail" EXCLUDE)
endforeach()

set(skinbank_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/skinbank)
install(EXPORT skinbankTargets NAMESPACE skinbank:: DESTINATION ${skinbank_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/skinbankConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/skinbankConfig.cmake INSTALL_DESTINATION ${skinbank_cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/skinbankConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/skinbankConfig.cmake ${PROJECT_BINARY_DIR}/skinbankConfigVersion.cmake
        DESTINATION ${skinbank_cmake_dir})

# The template is data the project does not hold: it is copied when installing, from $SKINBANK_DATA
# (at install time) or the data folder configured at build time.
install(CODE "
  set(data \"\$ENV{SKINBANK_DATA}\")
  if(NOT data)
    set(data \"${SKINBANK_DEFAULT_DATA}\")
  endif()
  foreach(file canonical_face_model.obj canonical_face_landmarks.csv)
    if(NOT EXISTS \"\${data}/\${file}\")
      message(FATAL_ERROR \"skinbank: cannot install the template: \${data}/\${file} does not exist (set SKINBANK_DATA to the folder holding it)\")
    endif()
  endforeach()
  file(INSTALL \"\${data}/canonical_face_model.obj\" \"\${data}/canonical_face_landmarks.csv\"
       DESTINATION \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/skinbank\")
")

# The man page, made from --help when help2man is there, and bash completion.
find_program(HELP2MAN help2man)
if(HELP2MAN)
  add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/skinbank.1
                     COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0
                             ${PROJECT_SOURCE_DIR}/cmake/man_page.sh $<TARGET_FILE:skinbank> ${PROJECT_BINARY_DIR}/skinbank.1
                     DEPENDS skinbank skinbank-print ${PROJECT_SOURCE_DIR}/cmake/man_page.sh
                     COMMENT "Making the man page skinbank.1")
  add_custom_target(skinbank_man_page ALL DEPENDS ${PROJECT_BINARY_DIR}/skinbank.1)
  install(FILES ${PROJECT_BINARY_DIR}/skinbank.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/share/skinbank-completion.bash
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME skinbank)
