// CSV manifest lines (stream/csv_line.h).
#include "stream/csv_line.h"

#include <fstream>

#include "core/errors.h"

namespace skinbank::stream {

std::vector<std::string> split_csv_line(const std::string& line, const std::filesystem::path& file,
                                        std::size_t number) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        out.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else if (c != '\r') {
      out.back() += c;
    }
  }
  if (quoted) throw FormatError(file.string(), FormatError::Unit::Line, number, "unterminated quote");
  for (std::string& f : out) {  // trim
    const std::size_t a = f.find_first_not_of(" \t"), b = f.find_last_not_of(" \t");
    f = a == std::string::npos ? std::string() : f.substr(a, b - a + 1);
  }
  return out;
}

std::vector<CsvLine> read_csv_lines(const std::filesystem::path& file) {
  std::ifstream f(file);
  if (!f) throw FormatError(file.string(), "cannot open");
  std::vector<CsvLine> lines;
  std::string line;
  for (std::size_t number = 1; std::getline(f, line); ++number) {
    // The UTF-8 byte order mark that spreadsheet programs put at the start of a CSV file.
    if (number == 1 && line.starts_with("\xEF\xBB\xBF")) line.erase(0, 3);
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    lines.push_back({number, split_csv_line(line, file, number)});
  }
  return lines;
}

}  // namespace skinbank::stream
