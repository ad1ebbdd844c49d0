# Tests of the benchmark input generators (benchmarks/, target skinbank_generators).
if(SKINBANK_BUILD_BENCHMARKS)
  skinbank_add_test(dense_scan_test SOURCES dense_scan_test.cpp LIBS skinbank_generators TBB::tbb)
  skinbank_add_test(scan_degradation_test SOURCES scan_degradation_test.cpp LIBS skinbank_generators)
  # With real files: facefuns faces in, PLY bytes out (needs skinbank_stream).
  skinbank_add_test(generator_files_test SOURCES generator_files_test.cpp LIBS skinbank_generators skinbank_stream)
  # make_bank on the shared f26 bank: 30 copies in one file and over 3 shards, verified.
  skinbank_add_test(make_bank_test SOURCES make_bank_test.cpp LIBS skinbank_store LABELS e2e)
  target_compile_definitions(make_bank_test PRIVATE SKINBANK_EXE="$<TARGET_FILE:skinbank>"
                                                    MAKE_BANK_EXE="$<TARGET_FILE:make_bank>")
  add_dependencies(make_bank_test skinbank make_bank)
endif()
