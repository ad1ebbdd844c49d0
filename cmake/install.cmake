# cmake --install: the executables, the libraries with their public headers under include/skinbank/,
# the template and its feature points under share/skinbank/, and the CMake package
# (find_package(skinbank CONFIG [COMPONENTS landmarks print export]), cmake/skinbankConfig.cmake.in).
# Every path is relative to the prefix, so an installation can be moved as a whole.
#
# The libraries are installed in export sets along their heavy dependencies, one per package component:
#   (always)   core, stream, store, compute, render, print_core,        HDF5, TBB, Embree, Eigen
#              pipeline_core
#   landmarks  landmarks, pipeline (fit, add, augment, build, render)  + dlib
#   print      print, pipeline_print                                    + OpenVDB
#   export     exr, pipeline_export                                     + OpenEXR
# Installation components of the same names hold them (cmake --install build --component library
# installs the core libraries, their headers and the package files alone).
include(CMakePackageConfigHelpers)

install(TARGETS skinbank skinbank-print RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
if(TARGET skinbank-mpi)
  install(TARGETS skinbank-mpi RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
endif()

set(skinbank_export_sets skinbankTargets skinbankLandmarksTargets skinbankPrintTargets skinbankExportTargets)
set(skinbankTargets_libraries skinbank_core skinbank_stream skinbank_store skinbank_compute skinbank_render
                              skinbank_print_core skinbank_pipeline_core)
set(skinbankTargets_component library)
set(skinbankLandmarksTargets_libraries skinbank_landmarks skinbank_pipeline)
set(skinbankLandmarksTargets_component landmarks)
set(skinbankPrintTargets_libraries skinbank_3mf skinbank_print skinbank_pipeline_print)
set(skinbankPrintTargets_component print)
set(skinbankExportTargets_libraries skinbank_exr skinbank_pipeline_export)
set(skinbankExportTargets_component export)

set(skinbank_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/skinbank)
foreach(set IN LISTS skinbank_export_sets)
  set(libraries "")
  foreach(target IN LISTS ${set}_libraries)
    if(TARGET ${target})
      string(REGEX REPLACE "^skinbank_" "" name ${target})
      set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
      list(APPEND libraries ${target})
    endif()
  endforeach()
  install(TARGETS ${libraries} EXPORT ${set} COMPONENT ${${set}_component}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/skinbank)
  install(EXPORT ${set} NAMESPACE skinbank:: DESTINATION ${skinbank_cmake_dir} COMPONENT ${${set}_component})
endforeach()

# The core libraries alone (cmake --build build --target skinbank_library, then
# cmake --install build --component library).
add_custom_target(skinbank_library)
add_dependencies(skinbank_library ${skinbankTargets_libraries})

# The public headers. Folders named detail/ hold a library's own steps and types (store's HDF5 handles
# and chunk codec, pipeline's read-ahead and process settings, ...), not its API: no public header
# includes one (tests/install/install_test.sh checks).
foreach(dir core compute stream store pipeline)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/skinbank/${dir}
          COMPONENT library
          FILES_MATCHING PATTERN "*.h" PATTERN "detail" EXCLUDE)
endforeach()

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/skinbankConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/skinbankConfig.cmake INSTALL_DESTINATION ${skinbank_cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/skinbankConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/skinbankConfig.cmake ${PROJECT_BINARY_DIR}/skinbankConfigVersion.cmake
              ${PROJECT_SOURCE_DIR}/cmake/openvdb_module_path.cmake
        DESTINATION ${skinbank_cmake_dir} COMPONENT library)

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
" COMPONENT data)

# The man page, made from --help when help2man is there, and bash completion.
find_program(HELP2MAN help2man)
if(HELP2MAN)
  add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/skinbank.1
                     COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0
                             ${PROJECT_SOURCE_DIR}/cmake/man_page.sh $<TARGET_FILE:skinbank> ${PROJECT_BINARY_DIR}/skinbank.1
                     DEPENDS skinbank skinbank-print ${PROJECT_SOURCE_DIR}/cmake/man_page.sh
                     COMMENT "Making the man page skinbank.1")
  add_custom_target(skinbank_man_page ALL DEPENDS ${PROJECT_BINARY_DIR}/skinbank.1)
  install(FILES ${PROJECT_BINARY_DIR}/skinbank.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT runtime)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/share/skinbank-completion.bash
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME skinbank COMPONENT runtime)

# Installed executables and libraries keep their symbols but not their debug information (which is
# most of a RelWithDebInfo build's size), unless SKINBANK_INSTALL_DEBUG_INFO is on. Every ELF file and
# archive installed so far, by any component, is stripped in place.
if(NOT SKINBANK_INSTALL_DEBUG_INFO AND CMAKE_STRIP)
  install(CODE "
    foreach(file IN LISTS CMAKE_INSTALL_MANIFEST_FILES)
      if(IS_SYMLINK \"\${file}\" OR NOT EXISTS \"\${file}\")
        continue()
      endif()
      file(READ \"\${file}\" magic LIMIT 7 HEX)
      if(magic MATCHES \"^7f454c46\" OR magic STREQUAL \"213c617263683e\")
        execute_process(COMMAND \"${CMAKE_STRIP}\" --strip-debug \"\${file}\" RESULT_VARIABLE rc)
        if(NOT rc EQUAL 0)
          message(FATAL_ERROR \"skinbank: ${CMAKE_STRIP} --strip-debug \${file} failed\")
        endif()
      endif()
    endforeach()
  " ALL_COMPONENTS)
endif()
