#pragma once
// Messages that quote what a user or a file supplied (names, values, paths) fit on one terminal line
// and show only printable text: anything else is escaped, and a long message keeps its start and its
// end (where the problem is said) around a marked cut.
#include <cstddef>
#include <string>
#include <string_view>

namespace skinbank::stream {

//! text with control bytes, DEL and bytes that are not part of valid UTF-8 written as \xNN (a newline
//! as \n, a tab as \t), then, when longer than max_bytes, its first and last parts joined by
//! " [... N bytes cut ...] ". Valid multi-byte UTF-8 characters are kept and never split.
std::string printable_message(std::string_view text, std::size_t max_bytes = 1000);

}  // namespace skinbank::stream
