// Records that were band-passed or low-passed before they reached the library: the cut is
// detected (or taken from the record's 'filter' metadata), the noise floor is read inside the pass
// band or called unknown, and a clean record's floor is left as it was.
#include <catch2/catch.hpp>

#include <nlharvest/identify/dataset.hpp>
#include <nlharvest/identify/diagnose.hpp>
#include <nlharvest/identify/preprocess.hpp>

#include "support/filtered_record.hpp"
#include "support/virtual_rig_fixture.hpp"

#include <sstream>
#include <string>
#include <vector>

using namespace nlh;

namespace {
constexpr double true_noise_z = 1e-7;   // impact_record's z sensor noise [m]

bool has_note(const DataSet& d, const std::string& a, const std::string& b = "") {
  for (const std::string& n : d.notes)
    if (n.find(a) != std::string::npos && n.find(b) != std::string::npos) return true;
  return false;
}
std::string all_notes(const DataSet& d) {
  std::string s;
  for (const std::string& n : d.notes) s += n + "\n";
  return s;
}
/// The record through the CSV writer and reader, with `filter` as its 'filter' metadata ("": none).
Record through_csv(Record r, const std::string& filter) {
  if (!filter.empty()) r.metadata["filter"] = filter;
  std::stringstream csv;
  write_record(csv, r);
  return record_from_table(parse_table(csv, r.name + ".csv"));
}
}  // namespace

TEST_CASE("a band-passed impact record: the cut is detected and the z floor read from what is left flat") {
  const Record r = test::filtered(test::impact_record("impact"), 10, 1500);
  const NoiseEstimate z = estimate_noise(r.z, r.sample_rate_hz);
  INFO("cut " << z.cut.low_hz << "-" << z.cut.high_hz << " Hz, depth " << z.low_depth_decades << " / "
              << z.high_depth_decades << " decades, floor " << z.sd << " m read " << z.read_lo_hz << "-" << z.read_hi_hz
              << " Hz, 4th differences " << z.fourth_difference_sd << " m");
  CHECK_FALSE(z.stated);
  CHECK(z.cut.high_hz > 1500 / 1.5);   // the edges within a factor 1.5 of the filter's corners
  CHECK(z.cut.high_hz < 1500 * 1.5);
  CHECK(z.high_depth_decades > 3);
  CHECK(z.cut.low_hz > 10 / 1.5);
  CHECK(z.cut.low_hz < 10 * 1.5);
  CHECK(z.fourth_difference_sd < 0.05 * true_noise_z);   // what the old floor read: the cut part
  REQUIRE(z.known);
  CHECK(z.sd == Approx(true_noise_z).epsilon(0.3));
  CHECK(z.read_hi_hz < 1500);
  // the force pulse fills the band up to the cut: no flat part is left, the floor is a lower bound
  const NoiseEstimate f = estimate_noise(r.excitation, r.sample_rate_hz);
  CHECK(f.cut.high_hz > 1500 / 1.5);
  CHECK_FALSE(f.known);
}

TEST_CASE("a band-passed record's data set names the cut, and its diagnosis compares no residual with a lower bound") {
  const DataSet d = make_dataset({test::filtered(test::impact_record("impact"), 10, 1500)});
  INFO(all_notes(d));
  CHECK(has_note(d, "record impact: z spectrum falls by", "Hz: the record was band-passed; noise floor"));
  CHECK(has_note(d, "record impact: excitation spectrum falls by", "the noise floor is unknown"));
  CHECK(d.prepared[0].noise_z == Approx(true_noise_z).epsilon(0.3));
  CHECK(d.prepared[0].z_noise.known);
  CHECK_FALSE(d.prepared[0].excitation_noise.known);
  const std::string why = unknown_noise_floor(d, d.train);
  CHECK_THAT(why, Catch::Contains("the excitation noise floor of impact is a lower bound only"));
  CHECK_THAT(why, Catch::Contains("not called unexplained"));
  CHECK_THAT(why, !Catch::Contains("z noise floor"));
}

TEST_CASE("a low-passed free decay at 10 kHz: floor read where it is still flat, unknown where the signal reaches the cut") {
  // 2 kHz cut, 1 nm sensor: the floor stays visible between the mode and the cut
  const Record quiet = test::filtered(test::impact_record("quiet", 1e4, 40000, 1e-9), 0, 2000);
  const NoiseEstimate q = estimate_noise(quiet.z, quiet.sample_rate_hz);
  INFO("2 kHz: floor " << q.sd << " m, 4th differences " << q.fourth_difference_sd << " m, cut " << q.cut.high_hz << " Hz");
  CHECK(q.cut.high_hz > 2000 / 1.5);
  CHECK(q.cut.high_hz < 2000 * 1.5);
  CHECK(q.cut.low_hz == 0);
  REQUIRE(q.known);
  CHECK(q.sd == Approx(1e-9).epsilon(0.3));
  CHECK(q.fourth_difference_sd < 0.1 * 1e-9);
  // 500 Hz cut: the floor is still visible between the mode (120 Hz) and the cut
  const Record mid = test::filtered(test::impact_record("mid"), 0, 500);
  const NoiseEstimate m = estimate_noise(mid.z, mid.sample_rate_hz);
  INFO("500 Hz: floor " << m.sd << " m read " << m.read_lo_hz << "-" << m.read_hi_hz << " Hz, 4th differences "
                        << m.fourth_difference_sd << " m, cut " << m.cut.high_hz << " Hz");
  CHECK(m.cut.high_hz > 500 / 1.5);
  CHECK(m.cut.high_hz < 500 * 1.5);
  REQUIRE(m.known);
  CHECK(m.sd == Approx(true_noise_z).epsilon(0.3));
  CHECK(m.fourth_difference_sd < 1e-3 * true_noise_z);
  // 200 Hz cut: the mode's response stands above the floor up to the cut
  const DataSet d = make_dataset({test::filtered(test::impact_record("decay"), 0, 200)});
  const PreparedRecord& p = d.prepared[0];
  INFO(all_notes(d));
  CHECK(p.z_noise.cut.high_hz > 200 / 1.5);
  CHECK(p.z_noise.cut.high_hz < 200 * 1.5);
  CHECK_FALSE(p.z_noise.cut.high_passed());
  CHECK_FALSE(p.z_noise.known);
  CHECK(p.noise_z < 1e-3 * true_noise_z);            // the lower bound: far below the sensor
  CHECK(p.z_noise.upper_sd > 0.5 * true_noise_z);    // the upper bound: the lowest level below the cut
  // the cut reaches the rounding of the numbers here, as a noise-free record's band edge would: the note says so
  CHECK(has_note(d, "record decay: z spectrum falls by", "Hz: the record was low-passed (or carries no sensor noise"));
  CHECK(has_note(d, "record decay: z spectrum", "no flat part above the signal inside the pass band: the noise floor is unknown"));
  CHECK_THAT(unknown_noise_floor(d, d.train), Catch::Contains("the z noise floor of decay"));
}

TEST_CASE("a filter stated in the metadata replaces the detection; the floor is read inside its pass band") {
  const Record r = through_csv(test::filtered(test::impact_record("stated"), 10, 1500), "bandpass 10-1500 Hz");
  REQUIRE(r.filter_stated);
  CHECK(r.filter.low_hz == 10);
  CHECK(r.filter.high_hz == 1500);
  const DataSet d = make_dataset({r});
  const NoiseEstimate& z = d.prepared[0].z_noise;
  INFO(all_notes(d));
  CHECK(z.stated);
  CHECK(z.cut.low_hz == 10);
  CHECK(z.cut.high_hz == 1500);
  REQUIRE(z.known);
  CHECK(z.sd == Approx(true_noise_z).epsilon(0.3));
  CHECK(z.read_hi_hz <= 0.7 * 1500 + 50);
  CHECK(has_note(d, "record stated: filter stated in the metadata (bandpass 10-1500 Hz)", "noise floor 1"));
  // 'none': stated unfiltered, nothing detected
  const Record clean = through_csv(test::impact_record("clean"), "none");
  REQUIRE(clean.filter_stated);
  const NoiseEstimate c = estimate_noise(clean.z, clean.sample_rate_hz, stated_filter(clean));
  CHECK_FALSE(c.cut.any());
  CHECK(c.sd == noise_floor(clean.z));
}

TEST_CASE("clean records keep the 4th-difference noise floor: no cut detected") {
  std::vector<Record> records{test::impact_record("impact"),
                              read_record(NLH_SOURCE_DIR "/tests/data/emps/estimation.csv")};
  // band-limited excitation above a white floor falls by decades at its band's edge too
  for (const ExcitationKind kind : {ExcitationKind::multisine, ExcitationKind::random, ExcitationKind::chirp})
    for (const Drive drive : {Drive::base_acceleration, Drive::force}) {
      BroadbandPlan plan;
      plan.kind = kind;
      plan.drive = drive;
      plan.f_min_hz = 1;
      plan.f_max_hz = 15;
      plan.amplitude = drive == Drive::force ? 3.0 : 1e-3;
      plan.duration_s = 8;
      plan.sample_rate_hz = drive == Drive::force ? 300 : 1000;
      for (Record& r : virtual_broadband(test::m_true, test::M_true, test::base_damping(),
                                         Forces(LinearSpring{test::k_true}), plan, Noise{}, 3))
        records.push_back(std::move(r));
    }
  for (Record& r : virtual_stepped_sine(test::m_true, test::M_true, test::base_damping(), Forces(LinearSpring{test::k_true}),
                                        test::stepped_sine_plan({3, 5, 8}, {1e-3}, 6, 1000, 1), Noise{}, 1))
    records.push_back(std::move(r));
  for (const Record& r : records)
    for (const auto* x : {&r.z, &r.excitation}) {
      const NoiseEstimate e = estimate_noise(*x, r.sample_rate_hz, stated_filter(r));
      INFO(r.name << (x == &r.z ? " z" : " excitation") << ": cut " << e.cut.low_hz << "-" << e.cut.high_hz << " Hz");
      CHECK_FALSE(e.cut.any());
      CHECK(e.known);
      CHECK(e.sd == noise_floor(*x));
    }
}
