# Tests of the benchmark input generators (benchmarks/, target skinbank_generators).
if(SKINBANK_BUILD_BENCHMARKS)
  skinbank_add_test(dense_scan_test SOURCES dense_scan_test.cpp LIBS skinbank_generators TBB::tbb)
  skinbank_add_test(scan_degradation_test SOURCES scan_degradation_test.cpp LIBS skinbank_generators)
  # With real files: facefuns faces in, PLY bytes out (needs skinbank_stream).
  skinbank_add_test(generator_files_test SOURCES generator_files_test.cpp LIBS skinbank_generators skinbank_stream)
endif()
