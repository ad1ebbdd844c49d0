# cmake --install into a prefix that is then moved, and C++-only consumer projects built against it.
set(python_arg "")
if(TARGET skinbank_python)
  set(python_arg ${SKINBANK_PYTHON_EXECUTABLE})
endif()
add_test(NAME install_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${SKINBANK_DEFAULT_DATA} ${python_arg})
set(env "")
if(SKINBANK_SANITIZE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_runtime
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE cxx_runtime
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  # Only the Python checks need the runtime preloaded; the executables carry their own.
  set(env "SKINBANK_ASAN_RUNTIME=${asan_runtime} ${cxx_runtime}" "ASAN_OPTIONS=detect_leaks=0")
endif()
set_tests_properties(install_test PROPERTIES LABELS e2e TIMEOUT 900 ENVIRONMENT "${env}")

if(TARGET skinbank_python)
  # pip install . into a virtual environment, with the module built in this build folder: setup.py's
  # packaging, cheaply. pip_install_fresh_test (large) lets setup.py configure and build the
  # libraries and the module from nothing, as a user's pip install . does.
  add_test(NAME pip_install_test
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pip_install_test.sh ${PROJECT_SOURCE_DIR} ${SKINBANK_DEFAULT_DATA}
                   ${SKINBANK_PYTHON_EXECUTABLE} ${PROJECT_BINARY_DIR})
  set_tests_properties(pip_install_test PROPERTIES LABELS e2e TIMEOUT 600 ENVIRONMENT "${env}")
  if(NOT SKINBANK_SANITIZE)
    add_test(NAME pip_install_fresh_test
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pip_install_test.sh ${PROJECT_SOURCE_DIR} ${SKINBANK_DEFAULT_DATA}
                     ${SKINBANK_PYTHON_EXECUTABLE})
    set_tests_properties(pip_install_fresh_test PROPERTIES LABELS "e2e;large" TIMEOUT 7200)
  endif()
endif()

# The libraries a bank reader needs, built shared in a build folder of their own, installed alone
# (the component `library`) and moved, and the docs' example linked against them: large, since it
# compiles those libraries a second time. The default suite's install_test checks the same package
# with the static libraries.
if(NOT SKINBANK_SANITIZE AND NOT BUILD_SHARED_LIBS)
  add_test(NAME shared_install_test
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/shared_install_test.sh ${PROJECT_SOURCE_DIR} ${SKINBANK_DEFAULT_DATA}
                   $<TARGET_FILE:skinbank> ${CMAKE_GENERATOR})
  set_tests_properties(shared_install_test PROPERTIES LABELS "e2e;large" TIMEOUT 3600)
endif()
