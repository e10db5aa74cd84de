// Reading numeric CSV tables (measured records, transmissibility curves):
// '#' comment lines ('# key: value' is metadata), a header row naming the
// columns, then numbers. Every error names the file, line and column.
#pragma once
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace nlh {

/// Bad input data (a file, a cell, a column): the message says where.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// "file:line: column C: message" (line/column omitted when 0).
inline InputError input_error(const std::string& file, std::size_t line, std::size_t column,
                              const std::string& message) {
  std::string where = file;
  if (line) where += ":" + std::to_string(line);
  if (column) where += ": column " + std::to_string(column);
  return InputError(where + ": " + message);
}

/// A numeric table read from CSV.
struct Table {
  std::string file;
  std::map<std::string, std::string> metadata;  // from '# key: value' lines
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  std::vector<std::size_t> lines;               // source line of each row

  bool has(const std::string& name) const { return index(name) >= 0; }
  long index(const std::string& name) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return long(i);
    return -1;
  }
  const std::vector<double>& column(const std::string& name) const {
    const long i = index(name);
    if (i < 0) throw input_error(file, 0, 0, "missing column '" + name + "'");
    return columns[std::size_t(i)];
  }
  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
  /// Metadata value as a number, or `fallback` if absent; errors name the key.
  double metadata_number(const std::string& key, double fallback) const {
    auto it = metadata.find(key);
    if (it == metadata.end()) return fallback;
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    if (end == it->second.c_str() || !std::isfinite(v))
      throw input_error(file, 0, 0, "metadata '" + key + "' is not a finite number: '" + it->second + "'");
    return v;
  }
};

namespace detail {
inline std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}
inline std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}
}  // namespace detail

/// Parses CSV text (`file` is only used in messages). Blank lines are skipped.
inline Table parse_table(std::istream& in, const std::string& file) {
  Table t;
  t.file = file;
  std::string line;
  std::size_t lineno = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string s = detail::trim(line);
    if (s.empty()) continue;
    if (s[0] == '#') {
      const std::string body = detail::trim(s.substr(1));
      const auto colon = body.find(':');
      if (colon != std::string::npos && colon > 0 && body.find(' ') > colon)
        t.metadata[detail::trim(body.substr(0, colon))] = detail::trim(body.substr(colon + 1));
      continue;
    }
    const auto cells = detail::split(s);
    if (!header) {
      for (std::size_t c = 0; c < cells.size(); ++c) {
        if (cells[c].empty()) throw input_error(file, lineno, c + 1, "empty column name in the header");
        for (std::size_t d = 0; d < c; ++d)
          if (cells[d] == cells[c]) throw input_error(file, lineno, c + 1, "duplicated column '" + cells[c] + "'");
      }
      t.names = cells;
      t.columns.assign(cells.size(), {});
      header = true;
      continue;
    }
    if (cells.size() != t.names.size())
      throw input_error(file, lineno, 0,
                        "expected " + std::to_string(t.names.size()) + " cells, found " + std::to_string(cells.size()));
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const char* b = cells[c].c_str();
      char* end = nullptr;
      const double v = std::strtod(b, &end);
      if (cells[c].empty() || end != b + cells[c].size())
        throw input_error(file, lineno, c + 1, "'" + cells[c] + "' in column '" + t.names[c] + "' is not a number");
      if (!std::isfinite(v))
        throw input_error(file, lineno, c + 1, "non-finite value in column '" + t.names[c] + "'");
      t.columns[c].push_back(v);
    }
    t.lines.push_back(lineno);
  }
  if (!header) throw input_error(file, 0, 0, "no header row (expected a line of column names)");
  if (t.rows() == 0) throw input_error(file, 0, 0, "header only, no data rows");
  return t;
}

inline Table read_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw input_error(path, 0, 0, "cannot open (does the file exist?)");
  return parse_table(in, path);
}

}  // namespace nlh
