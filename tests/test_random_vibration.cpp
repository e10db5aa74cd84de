// Stationary random drive: realisations against their PSD, Monte Carlo against the closed
// forms of the linear oscillator under white base acceleration and the exact stationary
// density of a Duffing oscillator, Gaussian linearisation against both, and its known
// failures reported.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlharvest/random.hpp>

#include "nlh_app/random_app.hpp"

using namespace nlh;

namespace {
using LinearHarvester = Oscillator<LinearViscous, LinearSpring, SampledBaseAcceleration>;
using DuffingHarvester = Oscillator<LinearViscous, Forces<LinearSpring, CubicSpring>, SampledBaseAcceleration>;
using FrictionHarvester = Oscillator<Forces<LinearViscous, CoulombFriction>, LinearSpring, SampledBaseAcceleration>;

constexpr double m = 1.0, M = 1.0, G0 = 0.01;    // kg, kg, (m/s^2)^2/Hz
constexpr double f_min = 0.05, f_max = 40.0;     // Hz: the white band
const double wn = 2 * pi * 2.0;                  // rad/s: a 2 Hz oscillator

Psd white() { return band_limited_white(G0, f_min, f_max); }

MonteCarloOptions mc_options(std::size_t realisations) {
  MonteCarloOptions o;
  o.duration_s = 100;
  o.transient_s = 20;
  o.min_realisations = o.max_realisations = realisations;
  o.threads = 2;
  return o;
}

/// Monte Carlo with tolerances scaled by the linearisation (which also gives the comparison).
template <class Osc>
MonteCarloResult run_mc(const Osc& osc, MonteCarloOptions o, const LinearisationResult& lin) {
  o.scale_tolerances(lin.z_rms, lin.v_rms, lin.P_harvest + lin.P_loss);
  return monte_carlo(osc, white(), o);
}

LinearisationOptions lin_options() {
  LinearisationOptions o;
  o.period_s = 120;
  return o;
}

// One-sided G0 per Hz is the two-sided S0 = G0 / (4 pi) per rad/s: the variance int_0^inf G df
// equals int_-inf^inf S dw = 2 int_0^inf S(2 pi f) 2 pi df. For M z'' + c z' + k z = -m a with
// white a: E[z'^2] = pi S0 m^2 / (M c), so the mean power c E[z'^2] = pi m^2 S0 / M = m^2 G0 / (4 M)
// whatever c and k, and E[z^2] = pi S0 m^2 / (c k) = m^2 G0 / (4 c k).
double closed_form_power() { return pi * m * m * (G0 / (4 * pi)) / M; }
double closed_form_z_rms(double c, double k) { return std::sqrt(pi * m * m * (G0 / (4 * pi)) / (c * k)); }

/// The part of the white-noise power above f_max that the band leaves out (the response to
/// a far-above-resonance drive is z' ~ -a / (i w), so c |a|^2 / w^2 is lost per unit PSD).
double power_above_band(double c) { return m * m * G0 * c / (M * M * 4 * pi * pi * f_max) / closed_form_power(); }
}  // namespace

TEST_CASE("random drive: realisations carry the one-sided PSD and depend only on seed and index") {
  const SpectralRepresentation drive(white(), 120.0, 8.0);
  CHECK(drive.variance() == Approx(G0 * (f_max - f_min)).epsilon(2e-3));   // sum of G df over the lines
  const SampledSignal a = drive.realise(7, 3), again = drive.realise(7, 3), other = drive.realise(7, 4);
  CHECK(a.values() == again.values());
  CHECK(a.values() != other.values());
  double ms = 0;
  for (std::size_t i = 0; i + 1 < a.values().size(); ++i) ms += a.values()[i] * a.values()[i];
  ms /= double(a.values().size() - 1);
  CHECK(ms == Approx(drive.variance()).epsilon(1e-9));   // equal amplitudes: every realisation holds it exactly

  // the Welch estimate of a realisation read back as a record gives G0 across the band
  Record r;
  r.t = a.times();
  r.excitation = a.values();
  r.sample_rate_hz = 1.0 / drive.sample_interval();
  r.path = "realisation";
  const Psd measured = record_psd(r);
  double sum = 0;
  int n = 0;
  for (double f = 1.0; f < 30.0; f += 0.01, ++n) sum += measured(f);
  CHECK(sum / n == Approx(G0).epsilon(0.02));
}

TEST_CASE("random drive: a PSD file is read with its errors naming file, line and column") {
  const std::string path = std::string(NLH_BINARY_DIR) + "/psd_test.csv";
  {
    std::ofstream(path) << "# a shaker table\nfrequency [Hz],PSD\n1,0.01\n10,0.02\n100,0.001\n";
    const Psd p = read_psd_file(path);
    CHECK(p.f_min_hz == 1.0);
    CHECK(p.f_max_hz == 100.0);
    CHECK(p(5.5) == Approx(0.015));
    CHECK(p(200.0) == 0.0);
  }
  std::ofstream(path) << "frequency_Hz,PSD\n1,0.01\n10,-0.02\n";
  CHECK_THROWS_WITH(read_psd_file(path), Catch::Contains("psd_test.csv:3: column 2") && Catch::Contains("negative"));
  std::ofstream(path) << "frequency_Hz,PSD\n1,0.01\n1,0.02\n";
  CHECK_THROWS_WITH(read_psd_file(path), Catch::Contains("psd_test.csv:3: column 1") && Catch::Contains("does not increase"));
  std::ofstream(path) << "1,0.01\n2,0.02\n";
  CHECK_THROWS_WITH(read_psd_file(path), Catch::Contains("psd_test.csv:1") && Catch::Contains("header row"));
  std::ofstream(path) << "frequency_Hz,PSD\n1,x\n";
  CHECK_THROWS_WITH(read_psd_file(path), Catch::Contains("psd_test.csv:2: column 2"));
}

TEST_CASE("Monte Carlo: linear oscillator under white base acceleration gives m^2 G0 / (4 M), whatever c and k") {
  for (const double zeta : {0.05, 0.1}) {
    const double k = M * wn * wn * (zeta == 0.05 ? 1.0 : 2.25), c = 2 * zeta * std::sqrt(k * M);
    const LinearHarvester osc(m, LinearViscous{c, Power::harvested}, LinearSpring{k}, {}, M);
    const MonteCarloResult mc = run_mc(osc, mc_options(48), gaussian_linearisation(osc, white(), lin_options()));
    const double P = closed_form_power(), P_band = P * (1 - power_above_band(c));
    INFO("zeta " << zeta << ": P_harvest " << mc.P_harvest.mean << " +- " << mc.P_harvest.half_width << " W, closed form "
                 << P << " W (" << P_band << " W without the drive above the band); z_rms " << mc.z_rms.mean << " +- "
                 << mc.z_rms.half_width << " m, closed form " << closed_form_z_rms(c, k) << " m");
    CHECK(mc.P_harvest.contains(P_band));
    CHECK(mc.P_harvest.relative() < 0.02);
    // a PSD convention off by 2 (two-sided read as one-sided, per rad/s as per Hz / 2 pi halved) is refused
    CHECK(!mc.P_harvest.contains(2 * P));
    CHECK(!mc.P_harvest.contains(P / 2));
    CHECK(mc.z_rms.contains(closed_form_z_rms(c, k)));
    CHECK(mc.P_loss.mean == 0.0);
    CHECK(mc.realisations == 48);
  }
}

TEST_CASE("a random force on the mass: a one-sided force PSD G0 [N^2/Hz] gives the mean power G0 / (4 M)") {
  using ForcedHarvester = Oscillator<LinearViscous, LinearSpring, SampledForce>;
  const double M2 = 2.0, k = M2 * wn * wn, c = 2 * 0.05 * wn * M2;
  const ForcedHarvester osc(m, LinearViscous{c, Power::harvested}, LinearSpring{k}, {}, M2);
  CHECK(random_drive_gain(osc) == 1.0);
  const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
  const double P_band = G0 / (4 * M2) * (1 - c / (pi * pi * M2 * f_max));   // less the drive above the band
  CHECK(lin.P_harvest == Approx(P_band).epsilon(2e-3));
  MonteCarloOptions o = mc_options(24);
  o.scale_tolerances(lin.z_rms, lin.v_rms, lin.P_harvest);
  const MonteCarloResult mc = monte_carlo(osc, white(), o);
  INFO("P_harvest " << mc.P_harvest.mean << " +- " << mc.P_harvest.half_width << " W against " << P_band << " W");
  CHECK(mc.P_harvest.contains(P_band));
}

TEST_CASE("Monte Carlo and the linearisation agree for the linear oscillator under a Kanai-Tajimi PSD") {
  const double k = M * wn * wn, c = 2 * 0.05 * wn * M;
  const LinearHarvester osc(m, LinearViscous{c, Power::harvested}, LinearSpring{k}, {}, M);
  const Psd kt = kanai_tajimi(G0, 3.0, 0.4, f_min, f_max);
  const LinearisationResult lin = gaussian_linearisation(osc, kt, lin_options());
  REQUIRE(lin.converged);
  MonteCarloOptions o = mc_options(24);
  o.scale_tolerances(lin.z_rms, lin.v_rms, lin.P_harvest);
  const MonteCarloResult mc = monte_carlo(osc, kt, o);
  INFO("P_harvest " << mc.P_harvest.mean << " +- " << mc.P_harvest.half_width << " W against " << lin.P_harvest
                    << " W; z_rms " << mc.z_rms.mean << " +- " << mc.z_rms.half_width << " m against " << lin.z_rms << " m");
  CHECK(mc.P_harvest.contains(lin.P_harvest));
  CHECK(mc.z_rms.contains(lin.z_rms));
  // the filter's gain at the oscillator's 2 Hz lifts the power above the white level's
  CHECK(lin.P_harvest > 1.5 * closed_form_power());
}

TEST_CASE("Monte Carlo: results do not depend on the thread count, and stop at the requested precision") {
  const double k = M * wn * wn, c = 2 * 0.05 * wn * M;
  const LinearHarvester osc(m, LinearViscous{c, Power::harvested}, LinearSpring{k}, {}, M);
  MonteCarloOptions o = mc_options(6);
  o.duration_s = 30, o.transient_s = 10;
  o.min_realisations = 3, o.max_realisations = 40, o.batch = 4, o.relative_precision = 0.05;
  o.scale_tolerances(closed_form_z_rms(c, k), closed_form_z_rms(c, k) * wn, closed_form_power());
  o.threads = 1;
  const MonteCarloResult one = monte_carlo(osc, white(), o);
  o.threads = 2, o.batch = 3;
  const MonteCarloResult two = monte_carlo(osc, white(), o);
  CHECK(one.realisations == two.realisations);
  CHECK(one.P_harvest.mean == two.P_harvest.mean);
  CHECK(one.z_rms.mean == two.z_rms.mean);
  CHECK(one.precision_reached);
  for (const Estimate* e : {&one.P_harvest, &one.z_rms, &one.v_rms}) CHECK(e->relative() <= 0.05);
  CHECK(one.peak_count > 0);
  CHECK(one.peak_exceedance.front().exceedance == Approx(1.0).epsilon(1e-3));
  // no record exceeds an infinite stroke; every record exceeds one near zero
  CHECK(one.p_exceed.fraction == 0.0);
  CHECK(one.p_exceed.upper < 0.5);
  o.stroke_m = 1e-12;
  const Probability all = monte_carlo(osc, white(), o).p_exceed;
  CHECK(all.fraction == 1.0);
  CHECK(all.lower > 0.5);
}

TEST_CASE("Gaussian linearisation is exact for the linear oscillator") {
  const double k = M * wn * wn, c = 2 * 0.05 * wn * M;
  const LinearHarvester osc(m, LinearViscous{c, Power::harvested}, LinearSpring{k}, {}, M);
  const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
  REQUIRE(lin.converged);
  CHECK(lin.k_eq == Approx(k).epsilon(1e-9));
  CHECK(lin.c_eq == Approx(c).epsilon(1e-9));
  // the band's cut is all that separates it from the white-noise closed forms
  CHECK(lin.P_harvest == Approx(closed_form_power() * (1 - power_above_band(c))).epsilon(2e-4));
  // below f_min the quasi-static response m^2 G0 f_min / k^2 of the white closed form is missing
  const double z2_below = m * m * G0 * f_min / (k * k);
  CHECK(lin.z_rms == Approx(std::sqrt(std::pow(closed_form_z_rms(c, k), 2) - z2_below)).epsilon(2e-4));
  CHECK(lin.z_mean == Approx(0.0).margin(1e-12));
}

TEST_CASE("Gaussian linearisation agrees with Monte Carlo for a cubic spring at moderate nonlinearity") {
  const double k = M * wn * wn, c = 2 * 0.05 * wn * M, k3 = 4e6;   // 3 k3 s_z^2 comparable to k
  const DuffingHarvester osc(m, LinearViscous{c, Power::harvested}, Forces(LinearSpring{k}, CubicSpring{k3}), {}, M);
  const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
  REQUIRE(lin.converged);
  const MonteCarloResult mc = run_mc(osc, mc_options(24), lin);
  // under white noise the exact stationary density is exp(-U(z) / theta), theta = m^2 G0 / (4 c)
  const double theta = m * m * G0 / (4 * c);
  double num = 0, den = 0;
  for (double z = -0.05; z <= 0.05; z += 1e-5) {
    const double p = std::exp(-(0.5 * k * z * z + 0.25 * k3 * z * z * z * z) / theta);
    num += z * z * p, den += p;
  }
  const double z_rms_exact = std::sqrt(num / den);
  const LinearisationCheck check = compare(lin, mc, 0.03);
  INFO("z_rms: Monte Carlo " << mc.z_rms.mean << " +- " << mc.z_rms.half_width << " m, exact density " << z_rms_exact
                             << " m, linearisation " << lin.z_rms << " m; " << check.disagreements());
  CHECK(std::abs(mc.z_rms.mean - z_rms_exact) <= mc.z_rms.half_width + 0.005 * z_rms_exact);
  CHECK(lin.z_rms < 0.9 * closed_form_z_rms(c, k));   // the spring's hardening is felt
  CHECK(check.agrees);
  CHECK(std::abs(lin.z_rms - mc.z_rms.mean) < 0.03 * mc.z_rms.mean);
}

TEST_CASE("Gaussian linearisation's known failures are reported: Coulomb friction at low drive, bistable under weak noise") {
  const double k = M * wn * wn, c = 2 * 0.05 * wn * M;
  SECTION("friction that holds the mass much of the time") {
    // a stick limit near the drive's rms force m sqrt(G0 (f_max - f_min))
    const FrictionHarvester osc(m, Forces(LinearViscous{c, Power::harvested}, CoulombFriction{0.5}), LinearSpring{k}, {}, M);
    const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
    REQUIRE(lin.converged);
    const MonteCarloResult mc = run_mc(osc, mc_options(16), lin);
    const LinearisationCheck check = compare(lin, mc, 0.1);
    INFO("stuck " << mc.stuck_fraction.mean << " of the time; " << check.disagreements());
    CHECK(mc.stuck_fraction.mean > 0.2);
    CHECK(!check.agrees);
    CHECK_THAT(check.disagreements(), Catch::Contains("z_rms_m off by"));
    CHECK(lin.z_rms < 0.85 * mc.z_rms.mean);
  }
  SECTION("friction above the drive's rms force: the linearised mass never slips") {
    const FrictionHarvester osc(m, Forces(LinearViscous{c, Power::harvested}, CoulombFriction{1.0}), LinearSpring{k}, {}, M);
    const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
    CHECK(!lin.converged);
    CHECK_THAT(lin.message, Catch::Contains("shrinks to zero"));
  }
  SECTION("bistable spring whose barrier the noise rarely crosses") {
    // wells at +-sqrt(-k / k3); barrier k^2 / (4 k3) about ten times theta = m^2 G0 / (4 c)
    const double k3 = 3e5;
    const DuffingHarvester osc(m, LinearViscous{c, Power::harvested}, Forces(LinearSpring{-k}, CubicSpring{k3}), {}, M);
    const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
    REQUIRE(lin.converged);
    const MonteCarloResult mc = run_mc(osc, mc_options(16), lin);
    const LinearisationCheck check = compare(lin, mc, 0.1);
    INFO(check.disagreements());
    CHECK(!check.agrees);
    CHECK(mc.z_rms.mean == Approx(std::sqrt(k / k3)).epsilon(0.05));   // the mass stays in its well
    CHECK((lin.z_rms - mc.z_rms.mean) / mc.z_rms.mean < -0.3);         // one Gaussian over the barrier
    // the mean power stays m^2 G0 / (4 M) for any spring with linear damping: both get it
    CHECK(lin.P_harvest == Approx(mc.P_harvest.mean).epsilon(0.05));
  }
}

TEST_CASE("a law with internal states is unsupported by the linearisation; Monte Carlo still takes it") {
  using DahlHarvester = Oscillator<Forces<LinearViscous, DahlFriction>, LinearSpring, SampledBaseAcceleration>;
  const double k = M * wn * wn, c = 2 * 0.05 * wn * M;
  const DahlHarvester osc(m, Forces(LinearViscous{c, Power::harvested}, DahlFriction{0.3}), LinearSpring{k}, {}, M);
  const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
  CHECK(!lin.supported);
  CHECK_THAT(lin.message, Catch::Contains("dahl") && Catch::Contains("internal states"));
  MonteCarloOptions o = mc_options(2);
  o.duration_s = 10, o.transient_s = 2;
  o.scale_tolerances(closed_form_z_rms(c, k), closed_form_z_rms(c, k) * wn, closed_form_power());
  const MonteCarloResult mc = monte_carlo(osc, white(), o);
  CHECK(std::isfinite(mc.P_harvest.mean));
  CHECK(mc.P_harvest.mean > 0);
  CHECK(mc.P_loss.mean > 0);
}

namespace {
namespace fs = std::filesystem;
std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
struct AppRun {
  int code;
  std::string out, err;
};
AppRun nlh_random(const std::string& args) {
  const char* dir = std::getenv("NLH_BIN");
  const fs::path d = fs::temp_directory_path() / ("nlh_test_random_" + std::to_string(::getpid()));
  fs::create_directories(d);
  const std::string cmd = (dir ? std::string(dir) : std::string(NLH_BINARY_DIR) + "/apps") + "/nlh-random " + args +
                          " --quiet >" + (d / "out").string() + " 2>" + (d / "err").string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(d / "out"), slurp(d / "err")};
}
}  // namespace

TEST_CASE("nlh-random: statistics with units in the columns, the comparison printed, bad input named") {
  const fs::path out = fs::temp_directory_path() / ("nlh_test_random_out_" + std::to_string(::getpid()));
  const std::string model = "--mass 1 --stiffness 157.9137 --c1 1.256637 --k3 4e6 ";
  const AppRun ok = nlh_random(model + "--G0 0.01 --band-hz 0.05,40 --duration 30 --transient 10 --min-realisations 4 "
                                       "--max-realisations 4 --stroke 0.008 --out " + out.string());
  REQUIRE(ok.code == 0);
  CHECK_THAT(ok.out, Catch::Contains("linearisation against monte carlo: agrees"));
  const std::string csv = slurp(out / "statistics.csv");
  CHECK_THAT(csv, Catch::StartsWith("method,P_harvest_W,P_harvest_ci95_W,P_loss_W,P_loss_ci95_W,z_rms_m,"));
  CHECK_THAT(csv, Catch::Contains("\nmc,") && Catch::Contains("\nlinearisation,"));
  CHECK_THAT(csv, !Catch::Contains("nan") && !Catch::Contains("inf"));
  CHECK_THAT(slurp(out / "peaks.csv"), Catch::StartsWith("peak_level_m,exceedance_mc,exceedance_rayleigh_linearised\n"));
  CHECK(fs::file_size(out / "random.png") > 1000);

  const std::string psd = (out / "bad_psd.csv").string();
  std::ofstream(psd) << "frequency_Hz,PSD\n1,0.01\n5,-3\n";
  const std::pair<std::string, std::string> bad[] = {
      {"--G0 0.01", "--G0: needs --band-hz"},
      {"--G0 -1 --band-hz 1,10", "--G0: must be > 0"},
      {"--G0 nan --band-hz 1,10", "--G0: must be a finite number"},
      {"--G0 0.01 --band-hz 10,1", "--band-hz"},
      {"--psd-file " + psd, "bad_psd.csv:3: column 2"},
      {"--psd-file " + psd + ".missing", "cannot open"},
      {"--G0 0.01 --band-hz 1,10 --duration -5", "--duration: must be > 0"},
      {"--G0 0.01 --band-hz 1,10 --law dahl_friction.fcc=1", "dahl_friction has no parameter 'fcc'"},
      {"--G0 0.01 --band-hz 0,0.001", "--band-hz / --duration"},
      {"--G0 0.01 --band-hz 1,10 --law end_stops.kc=1e4", "has no damping"}};
  for (const auto& [args, message] : bad) {
    const bool undamped = message == "has no damping";
    const AppRun r = nlh_random((undamped ? "--mass 1 --stiffness 100 " : model) + args + " --out " + out.string());
    INFO(args << " -> " << r.err);
    CHECK(r.code == 2);
    CHECK_THAT(r.err, Catch::Contains(message));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  }
  fs::remove_all(out);
}

namespace demo {
/// A law the library does not know, as a user would add it: a harvesting viscous damper.
struct Damper {
  static constexpr std::string_view name = "demo_damper";
  double c = 0.0;  // N s/m
  Power power = Power::harvested;
  template <class V> void parameters(V&& visit) { visit("c", c, Bound::nonnegative); }
  double force(double, double v) const { return c * v; }
  double dforce_dz(double, double) const { return 0.0; }
  double dforce_dv(double, double) const { return c; }
  Describing describing(double, double) const { return {0.0, c, 0.0}; }
};
}  // namespace demo

TEST_CASE("a law added to the list reaches the random layer by name: --law, linearisation, Monte Carlo") {
  using Laws = append_t<AllLaws, demo::Damper>;
  const double k = M * wn * wn, c = 2 * 0.05 * wn * M;
  nlh::app::ModelFlags f;
  f.mass = m;
  f.stiffness = k;
  f.laws = {"demo_damper.c=" + std::to_string(c)};
  const auto osc = nlh::app::make_random_oscillator<Laws>(f);
  const LinearisationResult lin = gaussian_linearisation(osc, white(), lin_options());
  REQUIRE(lin.converged);
  CHECK(lin.c_eq == Approx(c).epsilon(1e-6));
  CHECK(lin.P_harvest == Approx(closed_form_power() * (1 - power_above_band(c))).epsilon(1e-3));
  MonteCarloOptions o = mc_options(4);
  o.duration_s = 30, o.transient_s = 10;
  nlh::app::scale_monte_carlo(o, osc, white(), lin);
  const MonteCarloResult mc = monte_carlo(osc, white(), o);
  CHECK(mc.P_harvest.mean == Approx(closed_form_power()).epsilon(0.1));
  CHECK(mc.P_loss.mean == 0.0);
}
