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
  CsvWriter(std::ostream& out, std::vector<std::string> columns) : out_(out), n_(columns.size()) {
    for (std::size_t i = 0; i < columns.size(); ++i) out_ << (i ? "," : "") << columns[i];
    out_ << '\n';
  }
  void row(const std::vector<double>& values) {
    if (values.size() != n_) throw std::logic_error("CsvWriter: row has the wrong number of values");
    char buf[32];
    for (std::size_t i = 0; i < values.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.10g", values[i]);
      out_ << (i ? "," : "") << buf;
    }
    out_ << '\n';
  }

 private:
  std::ostream& out_;
  std::size_t n_;
};

using nlh::parse_table;
using nlh::read_table;
using nlh::Table;

}  // namespace nlh::app
