# The Python module `skinbank` (pybind11), over pipeline/. Built for the system's Python 3 (Debian's
# /usr/bin/python3 unless Python_EXECUTABLE says otherwise). Its companion _skinbank_heavy holds print
# and export, whose libraries (OpenVDB, OpenEXR) only a call of one of them loads.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(skinbank_python NO_EXTRAS skinbank_module.cpp mesh_object.cpp errors.cpp)
set_target_properties(skinbank_python PROPERTIES OUTPUT_NAME skinbank)
target_link_libraries(skinbank_python PRIVATE skinbank_pipeline)

pybind11_add_module(skinbank_python_heavy NO_EXTRAS heavy_module.cpp errors.cpp)
set_target_properties(skinbank_python_heavy PROPERTIES OUTPUT_NAME _skinbank_heavy)
target_link_libraries(skinbank_python_heavy PRIVATE skinbank_pipeline_print skinbank_pipeline_export)
add_dependencies(skinbank_python skinbank_python_heavy)
# The type stubs editors read, beside the module.
configure_file(skinbank.pyi ${CMAKE_CURRENT_BINARY_DIR}/skinbank.pyi COPYONLY)

# Installed where the interpreter looks for modules under the prefix given at install time
# (cmake --install build --prefix ~/.local: the user site-packages, on sys.path): the interpreter itself
# is asked then (cmake/python_site_packages.py), since the prefix may differ from the configured one.
# Type stubs (python/*.pyi) go beside the module.
set(SKINBANK_PYTHON_DIR "" CACHE PATH
    "Where the Python module is installed, relative to the prefix (empty: where the interpreter looks)")
file(GLOB skinbank_python_stubs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.pyi)
# Linked with shared libraries, the modules find them relative to themselves: their build run path (the
# build's folders) becomes the way from their folder to the installed libraries.
set(rpath_code "")
if(BUILD_SHARED_LIBS)
  foreach(module_target skinbank_python skinbank_python_heavy)
    string(APPEND rpath_code "
  set(module \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/\${dir}/$<TARGET_FILE_NAME:${module_target}>\")
  file(RELATIVE_PATH to_lib \"\${CMAKE_INSTALL_PREFIX}/\${dir}\" \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}\")
  file(READ_ELF \"\${module}\" RUNPATH old)
  file(RPATH_CHANGE FILE \"\${module}\" OLD_RPATH \"\${old}\" NEW_RPATH \"\$ORIGIN/\${to_lib}\")")
  endforeach()
endif()
install(CODE "
  set(dir \"${SKINBANK_PYTHON_DIR}\")
  if(NOT dir)
    execute_process(COMMAND \"${Python_EXECUTABLE}\" \"${PROJECT_SOURCE_DIR}/cmake/python_site_packages.py\"
                            \"\${CMAKE_INSTALL_PREFIX}\"
                    OUTPUT_VARIABLE dir RESULT_VARIABLE rc OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(NOT rc EQUAL 0 OR NOT dir)
      message(FATAL_ERROR \"skinbank: ${Python_EXECUTABLE} did not say where its modules go under \${CMAKE_INSTALL_PREFIX} (set SKINBANK_PYTHON_DIR)\")
    endif()
  endif()
  file(INSTALL \"$<TARGET_FILE:skinbank_python>\" \"$<TARGET_FILE:skinbank_python_heavy>\" ${skinbank_python_stubs}
       DESTINATION \"\${CMAKE_INSTALL_PREFIX}/\${dir}\")${rpath_code}
" COMPONENT python)
# The interpreter the module is built for, for the tests (tests/python, tests/install).
set(SKINBANK_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "Python interpreter of the module")
