// The virtual rig for every excitation kind: each kind gives records that
// read_record accepts, with the excitation's spectrum in the requested band,
// reproducible by seed; sensors carry their noise; the closed-loop record's
// force is the controller law applied to the motion. Small records (10 s at
// 300 Hz) on the base model of the identification tests.
#include <catch2/catch.hpp>

#include <nlharvest/identify/dataset.hpp>

#include "support/virtual_rig_fixture.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using namespace nlh;
using namespace nlh::test;

namespace {
const auto damping = base_damping();
// one model type for every test (one instantiation of the integrator); k3 < 0 softens
Forces<LinearSpring, CubicSpring> spring(double k3 = 0.0) { return Forces(LinearSpring{k_true}, CubicSpring{k3}); }

BroadbandPlan plan_of(ExcitationKind kind, Drive drive = Drive::base_acceleration) {
  BroadbandPlan p;
  p.kind = kind;
  p.drive = kind == ExcitationKind::closed_loop ? Drive::force : drive;
  p.f_min_hz = 2;
  p.f_max_hz = 10;
  p.amplitude = drive == Drive::force && kind != ExcitationKind::closed_loop ? 20.0 : 1e-3;
  if (kind == ExcitationKind::free_decay) p.amplitude = 0.01;
  p.duration_s = 10;
  p.sample_rate_hz = 300;
  p.ramp_s = 1;
  p.kp_N_m = 4e4;
  p.kd_N_s_m = 300;
  return p;
}

/// Writes a record and reads it back, as a user of the files would.
Record round_trip(const Record& r) {
  const auto dir = std::filesystem::temp_directory_path() / "nlh_test_virtual_rig";
  std::filesystem::create_directories(dir);
  const auto path = dir / (r.name + ".csv");
  {
    std::ofstream f(path);
    write_record(f, r);
  }
  Record back = read_record(path.string());
  std::filesystem::remove(path);
  return back;
}

/// |DFT|^2 of x[begin, begin + n) at bins 0 .. n/2 (a plain DFT: records are small).
std::vector<double> power_spectrum(const std::vector<double>& x, std::size_t begin, std::size_t n) {
  std::vector<double> p(n / 2 + 1);
  for (std::size_t k = 0; k < p.size(); ++k) {
    std::complex<double> acc = 0, rot = std::polar(1.0, -2 * pi * double(k) / double(n)), ph = 1;
    for (std::size_t i = 0; i < n; ++i, ph *= rot) acc += x[begin + i] * ph;
    p[k] = std::norm(acc);
  }
  return p;
}

/// Fraction of the power (DC excluded) of x[begin, begin + n) between f_lo and f_hi.
double band_fraction(const std::vector<double>& x, std::size_t begin, std::size_t n, double fs, double f_lo,
                     double f_hi) {
  const auto p = power_spectrum(x, begin, n);
  double in = 0, all = 0;
  for (std::size_t k = 1; k < p.size(); ++k) {
    const double f = double(k) * fs / double(n);
    all += p[k];
    if (f >= f_lo && f <= f_hi) in += p[k];
  }
  return in / all;
}

double rms_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / double(a.size()));
}
}  // namespace

TEST_CASE("every excitation kind gives records the reader accepts, driven in the requested band") {
  struct Case {
    ExcitationKind kind;
    Drive drive;
  };
  for (const Case c : {Case{ExcitationKind::multisine, Drive::base_acceleration}, Case{ExcitationKind::multisine, Drive::force},
                       Case{ExcitationKind::random, Drive::base_acceleration}, Case{ExcitationKind::random, Drive::force},
                       Case{ExcitationKind::chirp, Drive::base_acceleration}, Case{ExcitationKind::chirp, Drive::force},
                       Case{ExcitationKind::growing_noise, Drive::base_acceleration},
                       Case{ExcitationKind::growing_noise, Drive::force}, Case{ExcitationKind::closed_loop, Drive::force}}) {
    const BroadbandPlan p = plan_of(c.kind, c.drive);
    INFO(to_string(c.kind) << (c.drive == Drive::force ? ", force-driven" : ", base-driven"));
    const auto records = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 3);
    REQUIRE(records.size() == 1);
    const Record r = round_trip(records.front());
    CHECK(r.size() == 3001);
    CHECK(r.drive == c.drive);
    CHECK(r.metadata.at("excitation") == to_string(c.kind));
    CHECK(r.metadata.at("model").find("linear_damping.c1=3") != std::string::npos);
    // the excitation's own channel: y (base), force (open loop) or z_ref (closed loop)
    const std::vector<double>& signal = c.kind == ExcitationKind::closed_loop ? r.z_ref
                                        : c.drive == Drive::force             ? r.excitation
                                                                              : r.y;
    REQUIRE(signal.size() == r.size());
    // after the 1 s fade-in; a chirp's spectrum spreads sqrt(sweep rate) ~ 1 Hz past its ends
    const std::size_t begin = std::size_t(p.ramp() * p.sample_rate_hz), n = r.size() - 1 - begin;
    const double margin = c.kind == ExcitationKind::chirp ? 1.0 : 0.0;
    const double fraction = band_fraction(signal, begin, n, p.sample_rate_hz, p.f_min_hz - margin - 1e-9,
                                          p.f_max_hz + margin + 1e-9);
    CHECK(fraction > 0.99);
    // the mass moves: its displacement is well above the sensor noise
    double z2 = 0;
    for (double z : r.z) z2 += z * z;
    CHECK(std::sqrt(z2 / double(r.size())) > 100 * Noise{}.z_m);
  }
}

TEST_CASE("a multisine is flat over its band, and every realisation has its own phases") {
  BroadbandPlan p = plan_of(ExcitationKind::multisine);
  p.records = 2;
  const auto records = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 5);
  REQUIRE(records.size() == 2);
  // what follows the fade-in is one period: each line falls in one DFT bin
  const std::size_t begin = std::size_t(p.ramp_s * p.sample_rate_hz), n = std::size_t(p.period_s() * p.sample_rate_hz);
  const auto lines = p.line_frequencies_hz();
  const double expected = p.amplitude * std::sqrt(2.0 / double(lines.size()));   // rms amplitude per line
  const auto spectrum = power_spectrum(records[0].y, begin, n);
  for (double f : lines) {
    const std::size_t k = std::size_t(std::lround(f * double(n) / p.sample_rate_hz));
    const double amplitude = 2.0 * std::sqrt(spectrum[k]) / double(n);
    INFO("line " << f << " Hz");
    CHECK(amplitude == Approx(expected).epsilon(0.02));
  }
  CHECK(rms_difference(records[0].y, records[1].y) > 0.5 * p.amplitude);
}

TEST_CASE("band-limited Gaussian noise has the requested rms and a Gaussian spread") {
  BroadbandPlan p = plan_of(ExcitationKind::random, Drive::force);
  p.records = 3;
  const auto records = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 9);
  double s2 = 0, s4 = 0;
  std::size_t count = 0;
  for (const Record& r : records)
    for (std::size_t i = std::size_t(p.ramp_s * p.sample_rate_hz); i < r.size(); ++i, ++count) {
      s2 += r.excitation[i] * r.excitation[i];
      s4 += std::pow(r.excitation[i], 4);
    }
  const double rms = std::sqrt(s2 / double(count)), kurtosis = s4 / double(count) / std::pow(rms, 4);
  CHECK(rms == Approx(p.amplitude).epsilon(0.15));   // expected rms; 3 records x 73 lines: ~4% spread
  CHECK(kurtosis == Approx(3.0).margin(0.3));        // Gaussian amplitude distribution
  // unlike a multisine, the line amplitudes scatter as a Rayleigh variable: coefficient of variation sqrt(4/pi - 1)
  const std::size_t begin = std::size_t(p.ramp_s * p.sample_rate_hz), n = std::size_t(p.period_s() * p.sample_rate_hz);
  const auto spectrum = power_spectrum(records[0].excitation, begin, n);
  double sum = 0, sum2 = 0;
  const auto lines = p.line_frequencies_hz();
  for (double f : lines) {
    const double a = std::sqrt(spectrum[std::size_t(std::lround(f * double(n) / p.sample_rate_hz))]);
    sum += a, sum2 += a * a;
  }
  const double mean = sum / double(lines.size()), cv = std::sqrt(sum2 / double(lines.size()) - mean * mean) / mean;
  CHECK(cv == Approx(std::sqrt(4 / pi - 1)).margin(0.15));
}

TEST_CASE("noise of growing amplitude grows linearly over the record") {
  const BroadbandPlan p = plan_of(ExcitationKind::growing_noise, Drive::force);
  const Record r = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 4).front();
  auto rms_between = [&](double t0, double t1) {
    double s = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < r.size(); ++i)
      if (r.t[i] >= t0 && r.t[i] < t1) s += r.excitation[i] * r.excitation[i], ++n;
    return std::sqrt(s / double(n));
  };
  const double early = rms_between(0.5, 4.5), late = rms_between(5.5, 9.5);
  INFO("rms 0.5-4.5 s " << early << " N, 5.5-9.5 s " << late << " N");
  // rms ~ t: the mean-square ratio of the windows is (9.5^3 - 5.5^3) / (4.5^3 - 0.5^3)
  CHECK(late / early == Approx(std::sqrt((std::pow(9.5, 3) - std::pow(5.5, 3)) / (std::pow(4.5, 3) - 0.125))).epsilon(0.2));
  CHECK(std::abs(r.excitation[0]) < 5 * Noise{}.force_N);   // starts from nothing
}

TEST_CASE("free decay: released at the given displacement, rings at the natural frequency, no drive") {
  for (Drive drive : {Drive::base_acceleration, Drive::force}) {
    INFO((drive == Drive::force ? "force rig" : "base rig"));
    BroadbandPlan p = plan_of(ExcitationKind::free_decay, drive);
    p.records = 2;
    const Noise noise;
    const auto records = virtual_broadband(m_true, M_true, damping, spring(), p, noise, 6);
    REQUIRE(records.size() == 2);
    const Record r0 = round_trip(records[0]), r1 = round_trip(records[1]);
    CHECK(r0.z[0] == Approx(p.amplitude).margin(1e-5));
    CHECK(r1.z[0] == Approx(-p.amplitude).margin(1e-5));
    const double fn = std::sqrt(k_true / M_true) / (2 * pi);
    const auto power = power_spectrum(r0.z, 0, r0.size());
    const auto peak = std::size_t(std::max_element(power.begin() + 1, power.end()) - power.begin());
    CHECK(double(peak) * p.sample_rate_hz / double(r0.size()) == Approx(fn).epsilon(0.03));
    // no drive: the drive channels hold their sensor noise only
    const std::vector<double> zero(r0.size(), 0.0);
    const double sd = drive == Drive::force ? noise.force_N : noise.a_base_m_s2;
    CHECK(rms_difference(r0.excitation, zero) == Approx(sd).epsilon(0.1));
    if (drive == Drive::base_acceleration) CHECK(rms_difference(r0.y, zero) == Approx(noise.z_m).epsilon(0.1));
  }
}

TEST_CASE("impulse: hits of falling strength, each a Hann pulse then the free decay it starts") {
  BroadbandPlan p = plan_of(ExcitationKind::impulse, Drive::force);
  p.amplitude = 200;
  p.pulse_width_s = 0.02;   // 6 samples at 300 Hz, short beside the natural period
  p.records = 3;
  const Noise noise;
  const auto records = virtual_broadband(m_true, M_true, damping, spring(), p, noise, 8);
  REQUIRE(records.size() == 3);
  const double wn = std::sqrt(k_true / M_true);
  for (std::size_t i = 0; i < 3; ++i) {
    INFO("record " << i);
    const Record r = round_trip(records[i]);
    const double peak = p.amplitude * double(3 - i) / 3.0;
    CHECK(std::stod(r.metadata.at("pulse_peak_N")) == Approx(peak));
    CHECK(*std::max_element(r.excitation.begin(), r.excitation.end()) == Approx(peak).margin(5 * noise.force_N + 0.03 * peak));
    // at rest before the pulse: z within its noise
    const auto start = std::size_t(p.pulse_start_s() * p.sample_rate_hz);
    for (std::size_t k = 0; k < start; ++k) REQUIRE(std::abs(r.z[k]) < 6 * noise.z_m);
    // the impulse J = A T / 2 gives v = J / M; the first swing reaches J / (M wn), less the viscous
    // decay over a quarter period and the friction's fs / k
    const double J = 0.5 * peak * p.pulse_width_s, zeta = c1_true / (2 * std::sqrt(k_true * M_true));
    const double expected = J / (M_true * wn) * std::exp(-zeta * pi / 2) - fs_true / k_true;
    const double first_swing = *std::max_element(r.z.begin() + long(start), r.z.begin() + long(start + 60));
    CHECK(first_swing == Approx(expected).epsilon(0.03));
  }
  p.pulse_width_s = 0.01;   // 3 samples: the records could not show it
  CHECK_THROWS_WITH(virtual_broadband(m_true, M_true, damping, spring(), p, noise, 8),
                    Catch::Contains("fewer than 4 sample intervals"));
}

TEST_CASE("closed loop: the force channel is the controller law on the motion, and make_dataset closes the loop") {
  BroadbandPlan p = plan_of(ExcitationKind::closed_loop);
  p.f_max_hz = 5;
  const Noise noise;
  std::vector<Trajectory> truth;
  const auto records = virtual_broadband(m_true, M_true, damping, spring(), p, noise, 8, &truth);
  REQUIRE(truth.size() == 1);
  const Record r = round_trip(records.front());
  REQUIRE(r.z_ref.size() == r.size());
  std::vector<double> law(r.size());
  for (std::size_t i = 0; i < r.size(); ++i)
    law[i] = p.kp_N_m * (r.z_ref[i] - truth[0].z[i]) - p.kd_N_s_m * truth[0].v[i];
  CHECK(rms_difference(r.excitation, law) == Approx(noise.force_N).epsilon(0.1));
  CHECK(rms_difference(r.z, truth[0].z) == Approx(noise.z_m).epsilon(0.1));
  // the controller tracks: position error well below the reference
  CHECK(rms_difference(truth[0].z, r.z_ref) < 0.3 * p.amplitude);
  const DataSet d = make_dataset({r});
  CHECK(d.closed_loop);
  CHECK(d.controller.gain * d.controller.kv * d.controller.kp == Approx(p.kp_N_m).epsilon(1e-8));
  CHECK(d.controller.gain * d.controller.kv == Approx(p.kd_N_s_m).epsilon(1e-8));
}

TEST_CASE("records are reproducible by seed, and the seed changes excitation and noise") {
  for (ExcitationKind kind : {ExcitationKind::random, ExcitationKind::closed_loop}) {
    const BroadbandPlan p = plan_of(kind);
    const auto a = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 21);
    const auto b = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 21);
    const auto c = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 22);
    CHECK(a[0].z == b[0].z);
    CHECK(a[0].excitation == b[0].excitation);
    CHECK(rms_difference(a[0].z, c[0].z) > 1e-5);
  }
  // the excitation of a realisation does not depend on the noise levels
  const BroadbandPlan p = plan_of(ExcitationKind::multisine);
  Noise quiet;
  quiet.z_m = quiet.a_base_m_s2 = quiet.force_N = 0.0;
  const auto noisy = virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 23);
  const auto clean = virtual_broadband(m_true, M_true, damping, spring(), p, quiet, 23);
  CHECK(rms_difference(noisy[0].y, clean[0].y) == Approx(Noise{}.z_m).epsilon(0.1));
}

TEST_CASE("a softening spring (k3 < 0) is simulated by the virtual rig") {
  BroadbandPlan p = plan_of(ExcitationKind::chirp);
  p.amplitude = 4e-3;   // the linear response peaks at |z| = 33 mm as the sweep crosses resonance
  const Record soft = virtual_broadband(m_true, M_true, damping, spring(-3e6), p, Noise{}, 2).front();
  const Record linear = virtual_broadband(m_true, M_true, damping, spring(0.0), p, Noise{}, 2).front();
  CHECK(soft.metadata.at("model").find("cubic_stiffness.k3=-3000000") != std::string::npos);
  for (double z : soft.z) REQUIRE(std::isfinite(z));
  double peak = 0;
  for (double z : linear.z) peak = std::max(peak, std::abs(z));
  INFO("softening: linear peak |z| " << peak << " m, rms change " << rms_difference(soft.z, linear.z) << " m");
  CHECK(rms_difference(soft.z, linear.z) > 1e-4);   // the softening visibly changes the response
}

TEST_CASE("bad broadband plans are refused with the parameter named") {
  auto refused = [](BroadbandPlan p, const std::string& what) {
    INFO(what);
    CHECK_THROWS_WITH(virtual_broadband(m_true, M_true, damping, spring(), p, Noise{}, 1),
                      Catch::Matchers::Contains(what));
  };
  BroadbandPlan p = plan_of(ExcitationKind::multisine);
  p.f_max_hz = 1;
  refused(p, "must exceed f_min_hz");
  p = plan_of(ExcitationKind::multisine);
  p.f_max_hz = 200;
  refused(p, "below half the sample_rate_hz");
  p = plan_of(ExcitationKind::multisine);
  p.f_min_hz = 2.01, p.f_max_hz = 2.05;
  refused(p, "no frequency line");
  p = plan_of(ExcitationKind::random);
  p.sample_rate_hz = 1e4, p.f_max_hz = 4000;
  refused(p, "more than 20000");
  p = plan_of(ExcitationKind::closed_loop);
  p.drive = Drive::base_acceleration;
  refused(p, "force-driven");
  p = plan_of(ExcitationKind::closed_loop);
  p.kd_N_s_m = 0;
  refused(p, "'controller Kd_N_s_m'");
  p = plan_of(ExcitationKind::random);
  p.records = 0;
  refused(p, "records must be 1 to 1000");
  p = plan_of(ExcitationKind::chirp);
  p.ramp_s = 10;
  refused(p, "ramp_s");
  p = plan_of(ExcitationKind::free_decay);
  p.amplitude = 0;
  refused(p, "release displacement");
  p = plan_of(ExcitationKind::random);
  p.amplitude = -1;
  refused(p, "'amplitude'");
  CHECK_THROWS_WITH(excitation_kind("sawtooth"), Catch::Matchers::Contains("'sawtooth' is unknown"));
}

TEST_CASE("nlh-virtual-rig writes N readable records for every excitation kind") {
  const char* bin = std::getenv("NLH_BIN");
  const std::string app = std::string(bin ? bin : NLH_BINARY_DIR "/apps") + "/nlh-virtual-rig";
  const auto dir = std::filesystem::temp_directory_path() / "nlh_test_virtual_rig_app";
  std::filesystem::remove_all(dir);
  const std::string model = " --mass 2 --effective-mass 2.5 --stiffness 1974 --c1 3 --fs 1 --c-asym 1 --k2 2e4 "
                            "--duration 3 --sample-rate 200 --ramp 0.5 --seed 4";
  const std::pair<const char*, const char*> kinds[] = {
      {"multisine", "--band-hz 2,10 --amplitude 1e-3 --records 2"},
      {"random", "--band-hz 2,10 --amplitude 5 --drive force --records 2"},
      {"chirp", "--band-hz 2,10 --amplitude 1e-3 --records 2"},
      {"growing-noise", "--band-hz 2,10 --amplitude 1e-3 --records 2"},
      {"free-decay", "--amplitude 0.01 --records 2"},
      {"closed-loop", "--band-hz 1,5 --amplitude 1e-3 --kp 4e4 --kd 300 --records 2"},
  };
  for (const auto& [kind, flags] : kinds) {
    INFO(kind);
    const auto out = dir / kind;
    const std::string command = app + " --out " + out.string() + " --excitation " + kind + " " + flags + model + " >/dev/null";
    REQUIRE(std::system(command.c_str()) == 0);
    const auto records = read_records({out.string()});
    REQUIRE(records.size() == 2);
    CHECK(records[0].size() == 601);
    CHECK(records[0].metadata.at("excitation") == kind);
    CHECK(records[1].metadata.at("realisation") == "1");
    CHECK(records[0].metadata.at("model").find("asymmetric_damping.c_a=1; ") != std::string::npos);
    CHECK(records[0].z != records[1].z);
  }
  std::filesystem::remove_all(dir);
}
