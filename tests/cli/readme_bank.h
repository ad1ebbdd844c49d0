#pragma once
// The bank of the README's walk through (igea, f26 and m56), each added with its automatic landmarks
// written beside the bank as <id>_landmarks.csv: a shared fixture (tests/common/shared_fixture.h) of the
// pipeline and augment tests, made once per ctest run.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "tests/common/run_skinbank.h"
#include "tests/common/shared_fixture.h"

namespace skinbank::testing {

//! Copies the fixture's bank.h5 and igea_landmarks.csv, f26_landmarks.csv, m56_landmarks.csv into
//! `dest`; false if making it failed.
inline bool readme_bank(const std::filesystem::path& dest) {
  return shared_fixture("bank-igea-f26-m56-landmarks", dest, [](const std::filesystem::path& into) {
    std::vector<std::pair<std::string, std::string>> scans;
    for (const auto& [file, id] :
         {std::pair{"igea.ply", "igea"}, {"facefuns/f26.ply", "f26"}, {"facefuns/m56.ply", "m56"}})
      scans.emplace_back(
          file, std::string(id) + " --landmarks-out " + q(into / (std::string(id) + "_landmarks.csv")));
    return add_scans(into / "bank.h5", scans);
  });
}

}  // namespace skinbank::testing
