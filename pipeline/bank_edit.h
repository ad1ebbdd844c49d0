#pragma once
// Subject management: remove, rename, merge (bring in subjects of other banks, by link or by copy) and
// compact (give back the space of removed and replaced subjects). Each is crash-safe like `add`: a kill
// at any point leaves the bank as before or as after each single change, and every other subject
// byte for byte (store/bank.h).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/progress.h"
#include "store/bank.h"

namespace skinbank::pipeline {

//! Removes the subjects `ids` from the bank, one durable change each. All are checked first: an id
//! that is absent (or given twice) removes nothing. \throw StoreError naming the id or the bank.
void remove_subjects(const std::filesystem::path& bank, const std::vector<std::string>& ids);

//! Gives subject `from` the id `to` (store::Bank::rename). \throw StoreError.
void rename_subject(const std::filesystem::path& bank, const std::string& from, const std::string& to);

struct MergeOptions {
  std::filesystem::path bank;                 //!< must exist
  std::vector<std::filesystem::path> others;  //!< banks whose subjects come in (same template)
  //! Copy the subjects' data into the bank; otherwise link them (HDF5 external links, the other
  //! bank's file name stored relative to the bank's folder; the other banks must then stay).
  bool copy = false;
};

struct MergedSubject {
  std::string id;
  std::filesystem::path from;
};

struct MergeResult {
  std::vector<MergedSubject> subjects;  //!< in the order they came in
  bool copied = false;
};

//! Brings every subject of `others` into the bank. Checked first, before anything changes: every other
//! bank opens, has the bank's template and is not the bank, and no id is in the bank already or in two
//! of them. Then one subject at a time, each a durable change of its own.
//! \throw StoreError / InvalidInput naming the bank and the subject.
MergeResult merge_banks(const MergeOptions& options, Progress& progress = quiet_progress());

//! Rewrites the bank into a new file, verifies it and renames it over the old one
//! (store::Bank::compact); an interrupt removes the new file. \throw StoreError.
store::CompactResult compact_bank(const std::filesystem::path& bank, Progress& progress = quiet_progress());

}  // namespace skinbank::pipeline
