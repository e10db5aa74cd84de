// Measured-record reader and the virtual rig.
#include <catch2/catch.hpp>

#include <nlharvest/identify/record.hpp>

#include "support/virtual_rig_fixture.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

using namespace nlh;

namespace {
std::string error_of(const std::string& csv, const std::string& name = "rec.csv") {
  std::istringstream in(csv);
  try {
    record_from_table(parse_table(in, name));
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST_CASE("the real EMPS record reads as a force-driven record at 1 kHz") {
  const Record r = read_record(NLH_SOURCE_DIR "/tests/data/emps/estimation.csv");
  CHECK(r.drive == Drive::force);
  CHECK(r.size() == 24841);
  CHECK(r.sample_rate_hz == Approx(1000.0));
  CHECK(r.z_ref.size() == r.size());
  CHECK(r.name == "estimation");
}

TEST_CASE("record reader errors name file, line and column") {
  CHECK_THAT(error_of("t,y\n0,1\n1,2\n2,3\n"), Catch::Contains("missing required column 'z'"));
  CHECK_THAT(error_of("z,y\n0,1\n1,2\n2,3\n"), Catch::Contains("missing required column 't'"));
  CHECK_THAT(error_of("t,z\n0,1\n1,2\n2,3\n"), Catch::Contains("no excitation column"));
  CHECK_THAT(error_of("t,z,force\n0,1,2\n1,x,2\n2,3,3\n"), Catch::Contains("rec.csv:3: column 2"));
  CHECK_THAT(error_of("t,z,force\n0,1,2\n1,nan,2\n2,3,3\n"), Catch::Contains("non-finite"));
  CHECK_THAT(error_of("t,z,force\n0,1,2\n2,1,2\n1,3,3\n"), Catch::Contains("rec.csv:4: column 1: time does not increase"));
  CHECK_THAT(error_of("t,z,force\n0,1,2\n"), Catch::Contains("at least 3"));
  CHECK_THAT(error_of("t,z,force\n"), Catch::Contains("header only"));
  CHECK_THAT(error_of("t,z,z,force\n0,1,1,2\n"), Catch::Contains("duplicated column 'z'"));
  CHECK_THAT(error_of("t,z,force\n0,0,0\n1,0,0\n2,0,0\n5,0,0\n6,0,0\n"), Catch::Contains("irregular sampling"));
  CHECK_THAT(error_of("# sample_rate_hz: 50\nt,z,force\n0,0,0\n1,0,0\n2,0,0\n"), Catch::Contains("sample_rate_hz"));
  CHECK_THAT(error_of("t,z,force\n0,1,2\n1,1\n2,3,3\n"), Catch::Contains("rec.csv:3"));
  CHECK(error_of("t,z,force\n\n0,1,2\n\n1,1,2\n2,3,3\n") == "no error");  // blank lines are fine
}

TEST_CASE("a_base is preferred over y; y alone is differentiated twice") {
  std::ostringstream csv;
  csv << "t,z,y\n";
  for (int i = 0; i < 200; ++i) csv << i * 0.01 << ",0," << std::sin(3.0 * i * 0.01) << "\n";
  std::istringstream in(csv.str());
  const Record r = record_from_table(parse_table(in, "y.csv"));
  CHECK(r.drive == Drive::base_acceleration);
  CHECK(r.excitation[100] == Approx(-9.0 * std::sin(3.0)).epsilon(1e-3));
}

TEST_CASE("virtual rig records round-trip through the reader and start from rest") {
  const auto records = virtual_stepped_sine(1.0, 1.0, Forces(LinearViscous{0.5}, CoulombFriction{0.2}), LinearSpring{40.0},
                                            nlh::test::stepped_sine_plan({0.8, 1.2}, {0.01}, 5, 200, 2), Noise{}, 7);
  REQUIRE(records.size() == 2);
  const auto dir = std::filesystem::temp_directory_path() / "nlh_test_records";
  std::filesystem::create_directories(dir);
  for (const auto& r : records) {
    std::ofstream f(dir / (r.name + ".csv"));
    write_record(f, r);
  }
  const auto back = read_records({dir.string()});
  REQUIRE(back.size() == 2);
  CHECK(back[0].mass_kg == 1.0);
  CHECK(back[0].size() == 1001);
  CHECK(std::abs(back[0].z[0]) < 1e-4);                   // from rest (plus noise)
  CHECK(back[0].excitation[1] == Approx(records[0].excitation[1]).margin(1e-6));
  std::filesystem::remove_all(dir);
}

TEST_CASE("written records carry SI units in their header and read back unchanged") {
  Record r;
  r.name = "units";
  r.drive = Drive::force;
  r.t = {0.0, 0.01, 0.02, 0.03};
  r.z = {0.0, 1e-3, 2e-3, 1e-3};
  r.excitation = {0.0, 1.5, -2.0, 0.5};
  r.z_ref = {0.0, 1e-3, 2e-3, 2e-3};
  r.metadata["sample_rate_hz"] = "100";
  std::ostringstream text;
  write_record(text, r);
  std::istringstream lines(text.str());
  std::string line;
  while (std::getline(lines, line) && line.rfind("#", 0) == 0) {}
  CHECK(line == "t [s],z [m],force [N],z_ref [m]");
  const auto dir = std::filesystem::temp_directory_path() / "nlh_test_record_units";
  std::filesystem::create_directories(dir);
  { std::ofstream(dir / "units.csv") << text.str(); }
  const auto back = read_records({dir.string()});
  std::filesystem::remove_all(dir);
  REQUIRE(back.size() == 1);
  CHECK(back[0].z == r.z);
  CHECK(back[0].excitation == r.excitation);
  CHECK(back[0].z_ref == r.z_ref);
}
