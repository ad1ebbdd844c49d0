#pragma once
// One line of a CSV manifest (augment --manifest, build --manifest): comma-separated fields, a field
// in double quotes may hold commas and "" for a quote; fields are trimmed of spaces and tabs, a
// trailing CR is dropped.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace skinbank::stream {

//! The fields of `line`, line `number` of `file`. \throw FormatError naming both on an unterminated quote.
std::vector<std::string> split_csv_line(const std::string& line, const std::filesystem::path& file,
                                        std::size_t number);

}  // namespace skinbank::stream
