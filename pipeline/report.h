#pragma once
// The `report` operation: one HTML page that shows a built bank at a glance, for a person looking for
// the misfits of an overnight build. Per subject a thumbnail (its scan as the bank holds it, seen from
// the front of its face, with its landmarks and its base model's edges over it) and the figures of its
// fit: quality, detection score, landmark residual, mapped fraction of what the template covers,
// unit, attributes and warnings; the table sorts and filters in the page, worst fit first, a page of
// rows at a time, the thumbnails loaded as they scroll into view. The rows a build refused, with its
// reasons, come from the build's JSON summary (`build --json`). The page needs no network: its
// script and style are in it, the thumbnails in a folder beside it.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "pipeline/progress.h"

namespace skinbank::pipeline {

struct ReportOptions {
  std::filesystem::path bank;
  //! The page (.html); the thumbnails go into `<output without extension>_files/` beside it.
  std::filesystem::path output;
  //! A build's JSON summary (`build --json`): its failed rows are listed with their reasons.
  std::optional<std::filesystem::path> build_log;
  std::uint32_t thumbnail = 240;  //!< pixels per side, 32..2048
  bool thumbnails = true;         //!< false: the page without pictures (fast, for a first look)
  std::size_t page_rows = 100;    //!< table rows per page, 1..100000
};

struct ReportResult {
  std::size_t subjects = 0, refused = 0, thumbnails = 0;
  std::size_t warned = 0;  //!< subjects with at least one warning
  std::filesystem::path folder;
  double seconds = 0;
};

//! Writes the report. \throw InvalidInput for options out of range, an output that is not .html or
//! names an input; StoreError from the bank; FormatError for a build log that is not a build's JSON.
ReportResult write_report(const ReportOptions& o, Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline
