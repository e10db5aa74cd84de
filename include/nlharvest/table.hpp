// Reading numeric CSV tables (measured records, transmissibility curves):
// '#' comment lines ('# key: value' is metadata), a header row naming the
// columns, then numbers. Every error names the file, line and column.
// Files saved by spreadsheet programs read as they are: a UTF-8 byte-order
// mark, CRLF line ends, quoted cells, ';' or tab separators (with ';' a
// decimal comma is accepted), and units in the header ("z [mm]", "t (s)"):
// a unit is stripped from the name and values in a prefixed SI unit (mm, ms,
// kN, ...) are converted to the base unit, so "z [mm]" reads as z in metres.
#pragma once
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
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
  std::map<std::string, std::size_t> metadata_lines;  // the source line of each metadata key
  std::vector<std::string> names;               // without units: "z" for a header "z [mm]"
  std::vector<std::string> units;                // SI unit after conversion ("m"), "" when none was given
  std::vector<std::vector<double>> columns;
  std::vector<std::size_t> lines;               // source line of each row
  std::size_t header_line = 0;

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
  /// Throws when column `name` was given a unit other than `si_unit` (a column without a unit is taken as SI).
  void require_unit(const std::string& name, const std::string& si_unit) const {
    const long i = index(name);
    if (i < 0 || units[std::size_t(i)].empty() || units[std::size_t(i)] == si_unit) return;
    if (si_unit == "m/s^2" && units[std::size_t(i)] == "m/s2") return;
    throw input_error(file, header_line, std::size_t(i) + 1,
                      "column '" + name + "' is in '" + units[std::size_t(i)] + "'; expected " + si_unit +
                          " (or a prefixed form such as m" + si_unit + ")");
  }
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
/// The separator of a file, from its header line: ',' unless the header has none and has ';' or a tab.
inline char separator_of(const std::string& header) {
  if (header.find(',') != std::string::npos) return ',';
  if (header.find(';') != std::string::npos) return ';';
  if (header.find('\t') != std::string::npos) return '\t';
  return ',';
}
inline std::string unquote(const std::string& cell) {
  if (cell.size() >= 2 && cell.front() == '"' && cell.back() == '"') return trim(cell.substr(1, cell.size() - 2));
  return cell;
}
inline std::vector<std::string> split(const std::string& line, char separator = ',') {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, separator)) cells.push_back(unquote(trim(cell)));
  if (!line.empty() && line.back() == separator) cells.emplace_back();
  return cells;
}
/// Splits "z [mm]" / "z (mm)" into name "z" and unit "mm"; a name without a bracketed unit keeps unit "".
inline std::pair<std::string, std::string> name_and_unit(const std::string& header_cell) {
  const std::string s = trim(header_cell);
  if (s.size() < 3) return {s, ""};
  const char close = s.back();
  const char open = close == ']' ? '[' : close == ')' ? '(' : '\0';
  if (!open) return {s, ""};
  const auto at = s.rfind(open);
  if (at == std::string::npos || at == 0) return {s, ""};
  return {trim(s.substr(0, at)), trim(s.substr(at + 1, s.size() - at - 2))};
}
/// Factor from `unit` to its SI base unit, and that base unit: "mm" -> (1e-3, "m").
/// Units it does not know keep factor 1 and their own spelling.
inline std::pair<double, std::string> si_factor(const std::string& unit) {
  static const std::pair<const char*, double> prefixes[] = {{"k", 1e3}, {"m", 1e-3}, {"u", 1e-6}, {"\xC2\xB5", 1e-6},
                                                            {"n", 1e-9}};
  static const char* bases[] = {"m/s^2", "m/s2", "m/s", "m", "s", "N", "V", "A", "Hz"};
  for (const char* base : bases)
    if (unit == base) return {1.0, unit};
  for (const auto& [prefix, factor] : prefixes) {
    const std::string p = prefix;
    if (unit.size() <= p.size() || unit.compare(0, p.size(), p) != 0) continue;
    const std::string rest = unit.substr(p.size());
    for (const char* base : bases)
      if (rest == base) return {factor, rest};
  }
  return {1.0, unit};
}
/// strtod of a cell; with ';' as separator a decimal comma ("1,5") is read as a point.
inline bool parse_number(std::string cell, char separator, double& value) {
  if (separator != ',' && cell.find(',') != std::string::npos && cell.find('.') == std::string::npos)
    for (char& c : cell) if (c == ',') c = '.';
  const char* b = cell.c_str();
  char* end = nullptr;
  value = std::strtod(b, &end);
  return !cell.empty() && end == b + cell.size();
}
inline void strip_byte_order_mark(std::string& line) {
  if (line.size() >= 3 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
}
}  // namespace detail

namespace detail {
inline void read_header(Table& t, const std::vector<std::string>& cells, std::size_t lineno) {
  for (std::size_t c = 0; c < cells.size(); ++c) {
    auto [name, unit] = name_and_unit(cells[c]);
    if (name.empty()) throw input_error(t.file, lineno, c + 1, "empty column name in the header");
    for (std::size_t d = 0; d < c; ++d)
      if (t.names[d] == name) throw input_error(t.file, lineno, c + 1, "duplicated column '" + name + "'");
    t.names.push_back(name);
    t.units.push_back(si_factor(unit).second);
  }
  t.columns.assign(cells.size(), {});
  t.header_line = lineno;
}
inline void read_row(Table& t, const std::vector<std::string>& cells, const std::vector<double>& factor,
                     char separator, std::size_t lineno) {
  if (cells.size() != t.names.size())
    throw input_error(t.file, lineno, 0,
                      "expected " + std::to_string(t.names.size()) + " cells, found " + std::to_string(cells.size()) +
                          (separator == ',' ? "" : std::string(" (separator '") + (separator == '\t' ? "\\t" : ";") + "')"));
  for (std::size_t c = 0; c < cells.size(); ++c) {
    double v = 0;
    if (!parse_number(cells[c], separator, v))
      throw input_error(t.file, lineno, c + 1, "'" + cells[c] + "' in column '" + t.names[c] + "' is not a number");
    v *= factor[c];
    if (!std::isfinite(v)) throw input_error(t.file, lineno, c + 1, "non-finite value in column '" + t.names[c] + "'");
    t.columns[c].push_back(v);
  }
  t.lines.push_back(lineno);
}
}  // namespace detail

/// Parses CSV text (`file` is only used in messages). Blank lines are skipped.
inline Table parse_table(std::istream& in, const std::string& file) {
  Table t;
  t.file = file;
  std::string line;
  std::size_t lineno = 0;
  bool header = false;
  char separator = ',';
  std::vector<double> factor;  // per column, to the SI base unit
  while (std::getline(in, line)) {
    if (++lineno == 1) detail::strip_byte_order_mark(line);
    const std::string s = detail::trim(line);
    if (s.empty()) continue;
    if (s[0] == '#') {
      const std::string body = detail::trim(s.substr(1));
      const auto colon = body.find(':');
      if (colon != std::string::npos && colon > 0 && body.find(' ') > colon) {
        const std::string key = detail::trim(body.substr(0, colon));
        t.metadata[key] = detail::trim(body.substr(colon + 1));
        t.metadata_lines[key] = lineno;
      }
      continue;
    }
    if (!header) {
      separator = detail::separator_of(s);
      const auto cells = detail::split(s, separator);
      detail::read_header(t, cells, lineno);
      for (const auto& cell : cells) factor.push_back(detail::si_factor(detail::name_and_unit(cell).second).first);
      header = true;
      continue;
    }
    detail::read_row(t, detail::split(s, separator), factor, separator, lineno);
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
