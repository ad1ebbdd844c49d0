# The operations as library functions, on the real scans of ../shared/data.
skinbank_add_test(pipeline_test SOURCES pipeline_test.cpp LIBS skinbank_pipeline skinbank_pipeline_export LABELS e2e)
