// libFuzzer harness of the landmark readers (stream/landmarks.h): scan landmarks as CSV or MeshLab .pp
// by SKINBANK_FUZZ_EXTENSION, and (for ".csv") the template's `name,vertex` feature points too.
// A FormatError is the expected answer to bad bytes; anything else is a finding.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "stream/landmarks.h"
#include "tests/fuzz/fuzz_input.h"

using namespace skinbank;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto path = fuzz::scratch_file(SKINBANK_FUZZ_EXTENSION);
  fuzz::write_input(path, data, size);
  try {
    for (const stream::NamedPoint& p : stream::read_landmarks(path)) {
      if (!std::isfinite(p.position.x) || !std::isfinite(p.position.y) || !std::isfinite(p.position.z) ||
          p.name.empty())
        std::abort();  // the reader promises finite, named points
    }
  } catch (const Error&) {
  }
  if (std::string_view(SKINBANK_FUZZ_EXTENSION) == ".csv") {
    try {
      stream::read_template_landmarks(path);
    } catch (const Error&) {
    }
  }
  return 0;
}
