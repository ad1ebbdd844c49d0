# The operations as library functions, on the real scans of ../shared/data.
skinbank_add_test(pipeline_test SOURCES pipeline_test.cpp LIBS skinbank_pipeline LABELS e2e)
