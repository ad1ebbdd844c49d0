# The operations as library functions, on the real scans of ../shared/data.
skinbank_add_test(pipeline_test SOURCES pipeline_test.cpp LIBS skinbank_pipeline skinbank_pipeline_export LABELS e2e)
# Expression scans composed from the ICT-FaceKit blend shapes: landmarks, the point check, dense
# correspondence against the same identity's neutral fit.
skinbank_add_test(expression_fit_test SOURCES expression_fit_test.cpp LIBS skinbank_pipeline)
# The one description of the operations' options (no scan is fitted: fast).
skinbank_add_test(option_table_test SOURCES option_table_test.cpp LIBS skinbank_pipeline)
target_compile_definitions(option_table_test PRIVATE SKINBANK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
