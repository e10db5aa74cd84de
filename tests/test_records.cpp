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

TEST_CASE("a stated filter is read from the metadata; a bad one is an error naming file and line") {
  const std::string rows = "t,z,force\n0,0,0\n0.0001,0,0\n0.0002,0,0\n";   // 10 kHz
  const auto read = [&](const std::string& filter) {
    std::istringstream in("# mass_kg: 1\n# filter: " + filter + "\n" + rows);
    return record_from_table(parse_table(in, "rec.csv"));
  };
  const Record band = read("bandpass 5-2000 Hz");
  CHECK(band.filter_stated);
  CHECK(band.filter.low_hz == 5);
  CHECK(band.filter.high_hz == 2000);
  CHECK(band.filter.kind() == "band-passed");
  CHECK(band.filter.text() == "bandpass 5-2000 Hz");
  CHECK(read("bandpass 5 - 2000").filter.high_hz == 2000);
  CHECK(read("lowpass 2000 Hz").filter.low_hz == 0);
  CHECK(read("lowpass 2000 Hz").filter.kind() == "low-passed");
  CHECK(read("highpass 5 Hz").filter.kind() == "high-passed");
  CHECK_FALSE(read("none").filter.any());
  CHECK(read("none").filter_stated);
  std::istringstream plain("t,z,force\n0,0,0\n0.0001,0,0\n0.0002,0,0\n");
  CHECK_FALSE(record_from_table(parse_table(plain, "rec.csv")).filter_stated);
  const auto error = [&](const std::string& filter) { return error_of("# mass_kg: 1\n# filter: " + filter + "\n" + rows); };
  CHECK_THAT(error("bandpass 2000-5 Hz"), Catch::Contains("rec.csv:2: metadata filter 'bandpass 2000-5 Hz'"));
  CHECK_THAT(error("bandpass 2000-5 Hz"), Catch::Contains("the upper edge must lie above the lower one"));
  CHECK_THAT(error("lowpass 6000 Hz"), Catch::Contains("edge 6000 Hz is not inside (0, 5000) Hz"));
  CHECK_THAT(error("lowpass -3 Hz"), Catch::Contains("edge -3 Hz is not inside"));
  CHECK_THAT(error("highpass 0 Hz"), Catch::Contains("edge 0 Hz is not inside"));
  CHECK_THAT(error("notch 50 Hz"), Catch::Contains("unknown filter kind 'notch'"));
  CHECK_THAT(error("bandpass 5 Hz"), Catch::Contains("a band-pass needs two edges"));
  CHECK_THAT(error("lowpass"), Catch::Contains("no frequency"));
  CHECK_THAT(error("lowpass 2000 kHz"), Catch::Contains("unexpected 'kHz'"));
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
