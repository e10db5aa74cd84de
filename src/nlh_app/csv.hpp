// CSV writing: a header row with units in the column names, then rows at full
// precision. (Reading is nlh::read_table in <nlharvest/table.hpp>.)
#pragma once
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlharvest/table.hpp>

#include "errors.hpp"

namespace nlh::app {

class CsvWriter {
 public:
  /// blank_non_finite: a NaN is written as an empty field (a missing value), not as "nan".
  CsvWriter(std::ostream& out, std::vector<std::string> columns, bool blank_non_finite = false)
      : out_(out), n_(columns.size()), blank_(blank_non_finite) {
    for (std::size_t i = 0; i < columns.size(); ++i) out_ << (i ? "," : "") << columns[i];
    out_ << '\n';
  }
  void row(const std::vector<double>& values) {
    if (values.size() != n_) throw std::logic_error("CsvWriter: row has the wrong number of values");
    char buf[32];
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (blank_ && !std::isfinite(values[i])) buf[0] = '\0';
      else std::snprintf(buf, sizeof buf, "%.10g", values[i]);
      out_ << (i ? "," : "") << buf;
    }
    out_ << '\n';
  }

 private:
  std::ostream& out_;
  std::size_t n_;
  bool blank_ = false;
};

using nlh::parse_table;
using nlh::read_table;
using nlh::Table;

}  // namespace nlh::app
