#pragma once
// What a bank records about a subject, as JSON (`info`, the Python module's Bank.info()).
#include <nlohmann/json.hpp>

#include "store/bank.h"

namespace skinbank::pipeline {

//! The subject's counts, fit, frame, parameters and provenance.
nlohmann::json subject_json(const store::SubjectInfo& info);

}  // namespace skinbank::pipeline
