# The Python module `skinbank` (pybind11), over pipeline/. Built for the system's Python 3 (Debian's
# /usr/bin/python3 unless Python_EXECUTABLE says otherwise), installed into its dist-packages folder
# under the prefix. Its companion _skinbank_heavy holds print and export, whose libraries (OpenVDB,
# OpenEXR) only a call of one of them loads.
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

set(SKINBANK_PYTHON_DIR ${CMAKE_INSTALL_LIBDIR}/python3/dist-packages CACHE PATH
    "Where the Python module is installed, relative to the prefix")
install(TARGETS skinbank_python skinbank_python_heavy LIBRARY DESTINATION ${SKINBANK_PYTHON_DIR})
install(FILES skinbank.pyi DESTINATION ${SKINBANK_PYTHON_DIR})
# The interpreter the module is built for, for the tests (tests/python, tests/install).
set(SKINBANK_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "Python interpreter of the module")
