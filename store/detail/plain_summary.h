#pragma once
// A subject's summary attribute as summary_text() writes it, read without building a JSON tree.
//
// `list` and `info` read one summary per subject in place of its 28 attributes; with the fit's
// parameters inside it (an escaped JSON string of about a kilobyte) nlohmann's parse of it took 29 µs
// a subject, a third of listing 10,000 subjects. The summary is flat and its writer is ours, so its
// usual text is read directly here. Anything unusual (a byte outside printable ASCII, a \u escape, a
// key twice, missing or unknown, a value of another type or out of range) makes this return nullopt
// and parse_summary() reads the text with nlohmann as before, so every text gives what it gave.
#include <optional>
#include <string_view>

#include "store/bank.h"

namespace skinbank::store::detail {

//! The summary's fields, when `text` is a summary in summary_text()'s plain form; else nullopt (which
//! says nothing about the text: parse it the general way).
std::optional<SubjectInfo> parse_plain_summary(std::string_view text);

}  // namespace skinbank::store::detail
