// libFuzzer harness of the measured-record reader: any bytes either give a
// Record whose invariants hold or an nlh::InputError; anything else (a crash,
// another exception, a sanitizer report, a broken invariant) is a finding.
#include <nlharvest/identify/record.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <sstream>
#include <string>

namespace {
void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_record: invariant broken: %s\n", what);
    std::abort();
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  nlh::Table table;
  try {
    table = nlh::parse_table(in, "fuzz.csv");
  } catch (const nlh::InputError& e) {
    require(std::string(e.what()).rfind("fuzz.csv", 0) == 0, "a table error starts with the file name");
    return 0;
  }
  require(!table.names.empty() && table.names.size() == table.columns.size(), "one column per name");
  require(table.rows() > 0, "a table has data rows");
  for (const auto& column : table.columns) {
    require(column.size() == table.lines.size(), "every column has one value per row");
    for (double v : column) require(std::isfinite(v), "table values are finite");
  }
  for (std::size_t i = 1; i < table.lines.size(); ++i) require(table.lines[i] > table.lines[i - 1], "line numbers increase");
  try {
    const nlh::Record r = nlh::record_from_table(table);
    const std::size_t n = r.size();
    require(n >= 3 && r.z.size() == n && r.excitation.size() == n, "record channels have one value per sample");
    require(r.y.empty() || r.y.size() == n, "y has one value per sample");
    require(r.z_ref.empty() || r.z_ref.size() == n, "z_ref has one value per sample");
    for (std::size_t i = 1; i < n; ++i) require(r.t[i] > r.t[i - 1], "time increases");
    require(std::isfinite(r.sample_rate_hz) && r.sample_rate_hz > 0, "sample rate is finite and positive");
    require(std::isnan(r.mass_kg) || r.mass_kg > 0, "mass is absent or positive");
    for (double v : r.excitation) require(std::isfinite(v), "excitation samples are finite");
  } catch (const nlh::InputError& e) {
    require(std::string(e.what()).rfind("fuzz.csv", 0) == 0, "a record error starts with the file name");
  }
  return 0;
}
