skinbank_add_test(print_units_test SOURCES print_units_test.cpp LIBS skinbank_print)
skinbank_add_test(print_check_test SOURCES print_check_test.cpp LIBS skinbank_print)
skinbank_add_test(mesh_shells_test SOURCES mesh_shells_test.cpp LIBS skinbank_print)
skinbank_add_test(printable_mesh_test SOURCES printable_mesh_test.cpp LIBS skinbank_print)
skinbank_add_test(print_data_test SOURCES print_data_test.cpp LIBS skinbank_print skinbank_compute skinbank_stream LABELS e2e)
skinbank_add_test(print_large_test SOURCES print_large_test.cpp LIBS skinbank_print skinbank_stream LABELS large)
skinbank_add_test(print_features_test SOURCES print_features_test.cpp LIBS skinbank_print LABELS e2e)
skinbank_add_test(print_decimation_test SOURCES print_decimation_test.cpp LIBS skinbank_print skinbank_compute skinbank_stream LABELS e2e)
# Cura's 3MF reader (Savitar) opens what print writes: python3-savitar, skipped without it.
if(SKINBANK_PYTHON_EXECUTABLE)
  add_test(NAME savitar_check COMMAND ${SKINBANK_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/savitar_check.py)
  set_tests_properties(savitar_check PROPERTIES
                       ENVIRONMENT "SKINBANK_EXE=$<TARGET_FILE:skinbank>;SKINBANK_DEFAULT_DATA=${SKINBANK_DEFAULT_DATA}"
                       SKIP_RETURN_CODE 77 LABELS e2e TIMEOUT 300)
endif()
