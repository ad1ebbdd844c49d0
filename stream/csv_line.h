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

struct CsvLine {
  std::size_t number = 0;  //!< 1-based line of the file
  std::vector<std::string> fields;
};

//! The lines of a CSV file, split, without blank lines and comment lines (first non-blank '#'), and
//! without a UTF-8 byte order mark at its start.
//! \throw FormatError when the file cannot be opened or a line has an unterminated quote.
std::vector<CsvLine> read_csv_lines(const std::filesystem::path& file);

}  // namespace skinbank::stream
