# The Python module under pytest (Debian's python3-pytest), with the module's build folder first on
# the path. Under the sanitizers the module and the libraries in it are instrumented, so the
# uninstrumented interpreter runs with the ASan runtime preloaded (it must come first), with the C++
# runtime preloaded after it (the interpreter does not link it, and ASan's exception interceptor must
# find __cxa_throw when it starts) and without leak checking (the interpreter keeps its own objects to
# the end).
if(TARGET skinbank_python)
  set(env "PYTHONPATH=$<TARGET_FILE_DIR:skinbank_python>" "SKINBANK_EXE=$<TARGET_FILE:skinbank>"
          "PYTHONDONTWRITEBYTECODE=1" "SKINBANK_DEFAULT_DATA=${SKINBANK_DEFAULT_DATA}")
  if(SKINBANK_SANITIZE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so OUTPUT_VARIABLE asan_runtime
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libstdc++.so OUTPUT_VARIABLE cxx_runtime
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND env "LD_PRELOAD=${asan_runtime} ${cxx_runtime}" "ASAN_OPTIONS=detect_leaks=0:detect_stack_use_after_return=1")
  endif()
  add_test(NAME python_module_test
           COMMAND ${SKINBANK_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python_module_test PROPERTIES ENVIRONMENT "${env}" LABELS e2e TIMEOUT 600)

  # The session of docs/python.md on the 13 shared scans (13 adds: large). The default suite's
  # python_module_test checks each of its steps on a bank of two subjects.
  add_test(NAME python_session_13_scans
           COMMAND ${SKINBANK_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/session.py)
  set_tests_properties(python_session_13_scans PROPERTIES ENVIRONMENT "${env}" LABELS "e2e;large" TIMEOUT 1800)
endif()
