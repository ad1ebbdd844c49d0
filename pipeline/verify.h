#pragma once
// The `verify` operation: reads a whole bank and checks it (store/verify.h), then reconstitutes every
// subject that passed on its own base model, through the same code as `reconstitute`, and checks that
// this yields exactly the scan's recorded vertex count, all finite.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/progress.h"
#include "store/verify.h"

namespace skinbank::pipeline {

struct VerifyResult {
  store::VerifyReport report;       //!< every problem found, the round trips' included
  std::uint64_t reconstituted = 0;  //!< subjects whose round trip gave their vertex count, all finite
  std::vector<std::string> forced;  //!< subjects stored past a failed fit-quality check (also in the notes)
};

//! The problems of a damaged bank are in the report (the round trips are skipped when the bank as a
//! whole is damaged).
VerifyResult verify(const std::filesystem::path& bank, Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline
