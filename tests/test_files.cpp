// Files in and out: CSV tables as spreadsheet programs save them (byte-order
// mark, CRLF, quoted cells, ';' or tab separators with decimal commas, units in
// the header), and outputs that never replace what is not a regular file.
#include <catch2/catch.hpp>

#include <nlharvest/identify/record.hpp>
#include <nlharvest/table.hpp>

#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "nlh_app/atomic_file.hpp"
#include <string>

using namespace nlh;

namespace {
Table table_of(const std::string& text) {
  std::istringstream in(text);
  return parse_table(in, "sheet.csv");
}
Record record_of(const std::string& text) { return record_from_table(table_of(text)); }
std::string error_of(const std::string& text) {
  try {
    record_of(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST_CASE("a record saved by a spreadsheet: BOM, CRLF, quoted header") {
  const Record r = record_of("\xEF\xBB\xBF\"t\",\"z\",\"force\"\r\n0,0.001,1\r\n0.01,0.002,2\r\n0.02,0.003,3\r\n");
  REQUIRE(r.size() == 3);
  CHECK(r.drive == Drive::force);
  CHECK(r.z[2] == Approx(0.003));
  CHECK(r.excitation[1] == Approx(2.0));
}

TEST_CASE("';' separator with decimal commas, and tab separators") {
  const Record r = record_of("t;z;force\n0;0,001;1,5\n0,01;0,002;2,5\n0,02;0,003;3,5\n");
  CHECK(r.t[1] == Approx(0.01));
  CHECK(r.z[1] == Approx(0.002));
  CHECK(r.excitation[2] == Approx(3.5));
  const Record tab = record_of("t\tz\tforce\n0\t1e-3\t1\n0.01\t2e-3\t2\n0.02\t3e-3\t3\n");
  CHECK(tab.z[2] == Approx(0.003));
}

TEST_CASE("units in the header are stripped and prefixed SI units converted") {
  const Table t = table_of("t [ms],z (mm),a_base [m/s^2]\n0,1,2\n10,2,3\n20,3,4\n");
  CHECK(t.names == std::vector<std::string>{"t", "z", "a_base"});
  CHECK(t.units == std::vector<std::string>{"s", "m", "m/s^2"});
  const Record r = record_from_table(t);
  CHECK(r.t[1] == Approx(0.010));
  CHECK(r.z[2] == Approx(0.003));
  CHECK(r.sample_rate_hz == Approx(100.0));
  CHECK(record_of("t [s],z [um],force [kN]\n0,1,1\n1,2,2\n2,3,3\n").excitation[1] == Approx(2000.0));
}

TEST_CASE("a unit that is not the column's quantity is refused, naming the column") {
  CHECK_THAT(error_of("t [s],z [mm],a_base [g]\n0,1,2\n1,2,3\n2,3,4\n"),
             Catch::Contains("sheet.csv:1: column 3: column 'a_base' is in 'g'; expected m/s^2"));
  CHECK_THAT(error_of("t [min],z,force\n0,1,2\n1,2,3\n2,3,4\n"), Catch::Contains("column 't' is in 'min'"));
  CHECK_THAT(error_of("t;z;force\n0;1;2\n1;2\n2;3;4\n"), Catch::Contains("sheet.csv:3: expected 3 cells, found 2 (separator ';')"));
}

TEST_CASE("an output path naming a FIFO, a folder or a link is refused and left as it was") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("nlh_test_files_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "folder");
  const fs::path fifo = dir / "pipe", link = dir / "link";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  { std::ofstream(dir / "real.csv") << "x\n"; }
  fs::create_symlink(dir / "real.csv", link);
  for (const fs::path& p : {fifo, dir / "folder", link}) {
    INFO(p);
    CHECK_THROWS_WITH(nlh::app::write_file_atomically(p, "data\n"), Catch::Contains("is not a regular file"));
  }
  CHECK(fs::is_fifo(fs::symlink_status(fifo)));
  CHECK(fs::is_symlink(fs::symlink_status(link)));
  nlh::app::write_file_atomically(dir / "new.csv", "data\n");   // a regular path still works
  CHECK(fs::file_size(dir / "new.csv") == 5);
  fs::remove_all(dir);
}
