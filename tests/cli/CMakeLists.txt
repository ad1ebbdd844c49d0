# End-to-end tests of the skinbank command on the real data.
skinbank_add_test(cli_pipeline_test SOURCES cli_pipeline_test.cpp LIBS skinbank_stream skinbank_store nlohmann_json::nlohmann_json)
target_compile_definitions(cli_pipeline_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(cli_pipeline_test skinbank)
skinbank_add_test(bank_reliability_test SOURCES bank_reliability_test.cpp
                  LIBS skinbank_store HDF5::HDF5 nlohmann_json::nlohmann_json)
target_compile_definitions(bank_reliability_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>")
add_dependencies(bank_reliability_test skinbank)
