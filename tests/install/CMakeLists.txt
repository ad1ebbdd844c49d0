# cmake --install into a prefix that is then moved, and a consumer project built against it.
set(python_arg "")
if(TARGET skinbank_python)
  set(python_arg ${SKINBANK_PYTHON_EXECUTABLE})
endif()
add_test(NAME install_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 ${SKINBANK_DEFAULT_DATA} ${python_arg})
set(env "")
if(SKINBANK_SANITIZE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_runtime
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE cxx_runtime
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  # Only the Python check needs the runtime preloaded; the executables carry their own.
  set(env "SKINBANK_ASAN_RUNTIME=${asan_runtime} ${cxx_runtime}" "ASAN_OPTIONS=detect_leaks=0")
endif()
set_tests_properties(install_test PROPERTIES LABELS e2e TIMEOUT 900 ENVIRONMENT "${env}")
