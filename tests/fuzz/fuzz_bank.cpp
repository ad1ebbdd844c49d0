// libFuzzer harness of opening and reading a bank (store/bank.h) and of verify (store/verify.h) on
// arbitrary bytes (tests/fuzz/read_bank.h says what is read).
// Every failure of a damaged file must be a StoreError (or another skinbank Error); anything else,
// a crash or a sanitizer report is a finding. The seeds are small banks made by make_fuzz_seeds.
#include <cstdint>

#include "tests/fuzz/fuzz_input.h"
#include "tests/fuzz/read_bank.h"

using namespace skinbank;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch_file(".h5");
  fuzz::write_input(path, data, size);
  fuzz::read_and_verify(path);
  return 0;
}
