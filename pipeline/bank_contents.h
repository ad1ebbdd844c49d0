#pragma once
// What a bank holds, read for a front end: its subjects, what it records about each (as JSON, for
// `info` and the Python module's Bank.info()), its template, a subject's base model and its skin.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/landmark_export.h"
#include "store/bank.h"
#include "stream/output_guard.h"

namespace skinbank::pipeline {

//! The subject's counts, fit, frame, parameters and provenance; the keys are the bank's attribute names
//! (docs/bank-format.md), the rotation of to_scan a 3 x 3 array of rows. Figures a subject stored
//! before they existed are null. A subject stored with its unit (`add`'s `unit`) also has "units" and
//! its fit errors as lengths in that unit (fit_rms_length, fit_max_length).
nlohmann::json subject_json(const store::SubjectInfo& info);
//! The subject's landmarks as {name: [x, y, z]} in its scan frame.
nlohmann::json landmarks_json(const store::LandmarkRecord& landmarks);
//! subject_json of the subject's attributes, with its landmarks (null when it has none).
//! \throw StoreError for an unknown subject.
nlohmann::json subject_json(const store::Bank& bank, const std::string& id);

//! Records `path` in `inputs` as `what` and, when it is a bank file, also the bank files its linked
//! subjects are read from (an index bank's shards, as "shard of <path>"), so that no output of the
//! command can overwrite any of them. A file that is not a bank, or does not open, is recorded alone
//! (the command reports it when it reads it).
void add_read_files(stream::InputFiles& inputs, const std::filesystem::path& path, const std::string& what);

//! Subject ids, sorted. \throw StoreError when the bank cannot be opened.
std::vector<std::string> list_subjects(const std::filesystem::path& bank);
//! One subject as listed: its id and attributes, or what keeps them from being read.
struct ListedSubject {
  std::string id;
  store::SubjectInfo info;  //!< default-constructed when problem is set
  //! Empty, or why the subject cannot be read (a link into a bank that is gone, a damaged group): one
  //! such subject does not keep the others from being listed.
  std::string problem;
};
//! Every subject, in the order of list_subjects(). \throw StoreError when the bank cannot be opened or
//! listed.
std::vector<ListedSubject> subject_infos(const std::filesystem::path& bank);
//! The bank's template (mesh and feature points). \throw StoreError.
store::TemplateRecord read_template(const std::filesystem::path& bank);
//! subject_json, opening the bank read-only. \throw StoreError for an unknown subject.
nlohmann::json subject_json(const std::filesystem::path& bank, const std::string& id);
//! The subject's base model: vertices in its scan frame, the template's faces after its Loop levels.
Mesh read_base(const std::filesystem::path& bank, const std::string& id);
//! The subject's base model in `frame`: its scan frame (where its scan file has it), or the template's
//! normalized frame (to_scan undone: every subject superimposed, as `export --bases` writes them), where
//! the subjects differ in shape, not in position, orientation or scale. Faces: the template's after the
//! subject's Loop levels. \throw StoreError for an unknown subject.
Mesh read_base(const store::Bank& bank, const std::string& id, LandmarkFrame frame);
//! The subject's skin: one tuple per scan vertex, in scan order (unmapped ones have
//! triangle == SkinTuple::kUnmapped).
std::vector<SkinTuple> read_skin(const std::filesystem::path& bank, const std::string& id);

}  // namespace skinbank::pipeline
