// Identification: undeclared effects in virtual-rig data must be found by the
// loop (named, parameter recovered within 3 standard errors, held-out error at
// least halved); data with no extra effect must end with none added; the app
// writes a complete report or none at all.
#include <catch2/catch.hpp>

#include "support/identify_fixture.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

using namespace nlh;
using namespace nlh::test;

namespace {
const SteppedSinePlan plan = stepped_sine_plan({4, 5, 6, 7}, {0.002, 0.004}, 10, 300, 2);

// Found, and what is left is explained.
void check_found_explained(const Identification<DefaultModel<>>& id, const std::string& effect,
                           const std::string& parameter, double truth) {
  check_found(id, effect, {{parameter, truth}});
  INFO(summary(id));
  CHECK_FALSE(id.unexplained_residual);
}
}  // namespace

TEST_CASE("no extra effect: the loop adds none and recovers the start parameters") {
  const auto id = identify_with(NoForce{}, plan, 11);
  check_nothing_added(id);
  INFO(summary(id));
  for (const auto& [name, truth] : base_parameters()) {
    const auto& p = id.after.parameters.at(name);
    INFO(name << " = " << p.value << " +- " << p.standard_error);
    CHECK(std::abs(p.value - truth) <= 3.0 * p.standard_error);
    CHECK(std::abs(p.value - truth) <= 0.01 * truth);
  }
}

TEST_CASE("undeclared cubic stiffness is found") {
  check_found_explained(identify_with(CubicSpring{2e6}, plan, 12), "cubic_stiffness", "cubic_stiffness.k3", 2e6);
}

TEST_CASE("undeclared cubic damping is found") {
  check_found_explained(identify_with(CubicViscous{20.0}, plan, 13), "cubic_damping", "cubic_damping.c3", 20.0);
}

TEST_CASE("undeclared asymmetric friction (a force offset while sliding) is found") {
  check_found_explained(identify_with(ForceOffset{0.5}, plan, 14), "force_offset", "force_offset.f0", 0.5);
}

TEST_CASE("two undeclared effects at once are both found") {
  const auto id = identify_with(Forces(CubicSpring{2e6}, ForceOffset{0.5}), plan, 15);
  INFO(summary(id));
  REQUIRE(id.effects_added.size() == 2);
  CHECK(std::find(id.effects_added.begin(), id.effects_added.end(), "cubic_stiffness") != id.effects_added.end());
  CHECK(std::find(id.effects_added.begin(), id.effects_added.end(), "force_offset") != id.effects_added.end());
  const auto& k3 = id.after.parameters.at("cubic_stiffness.k3");
  const auto& f0 = id.after.parameters.at("force_offset.f0");
  CHECK(std::abs(k3.value - 2e6) <= 3 * k3.standard_error);
  CHECK(std::abs(f0.value - 0.5) <= 3 * f0.standard_error);
  CHECK(id.after.errors.holdout <= 0.5 * id.before.errors.holdout);
}

TEST_CASE("preprocessing: zero-phase filter keeps the phase, noise floor is estimated") {
  const double fs = 1000, f = 5;
  std::vector<double> x(5000), y;
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(2 * pi * f * double(i) / fs);
  y = zero_phase_lowpass(x, 50, fs);
  double worst = 0;
  for (std::size_t i = 100; i + 100 < x.size(); ++i) worst = std::max(worst, std::abs(y[i] - x[i]));
  CHECK(worst < 1e-4);  // |H(5 Hz)|^2 of a 50 Hz Butterworth-4 is 1 - 1e-8: no lag, no attenuation
  std::vector<double> noisy = x;
  std::uint64_t s = 1;
  for (double& v : noisy) {
    double acc = 0;
    for (int k = 0; k < 12; ++k) s = s * 6364136223846793005ull + 1442695040888963407ull, acc += double(s >> 11) / 9007199254740992.0;
    v += 1e-3 * (acc - 6.0);
  }
  CHECK(noise_floor(noisy) == Approx(1e-3).epsilon(0.05));
}

TEST_CASE("diagnosis: the change of equivalent stiffness and damping with amplitude is said not to apply without amplitude steps") {
  RecordDiagnosis small, large;
  small.amplitude_m = 1e-3, small.k_eq = 100, small.c_eq = 2;
  large.amplitude_m = 3e-3, large.k_eq = 150, large.c_eq = 1;
  const detail::ResidualPool pool;
  Diagnosis stepped;
  stepped.records = {small, large};
  detail::pooled_diagnosis(pool, stepped);
  CHECK(stepped.amplitude_change_not_applicable.empty());
  CHECK(stepped.k_eq_change_percent == Approx(50));
  CHECK(stepped.c_eq_change_percent == Approx(-50));
  CHECK(detail::diagnosis_block(stepped).find("equivalent stiffness change smallest -> largest amplitude +50.0%, damping -50.0%") !=
        std::string::npos);
  Diagnosis broadband;   // one record: nothing to compare
  broadband.records = {large};
  detail::pooled_diagnosis(pool, broadband);
  CHECK(std::isnan(broadband.k_eq_change_percent));
  CHECK(std::isnan(broadband.c_eq_change_percent));
  const std::string one = detail::diagnosis_block(broadband);
  CHECK(one.find("does not apply to this record set (one record with a steady part") != std::string::npos);
  CHECK(one.find("-%") == std::string::npos);
  Diagnosis same;   // several records of one amplitude
  large.k_eq = 100;
  same.records = {large, large};
  detail::pooled_diagnosis(pool, same);
  CHECK(std::isnan(same.k_eq_change_percent));
  CHECK(detail::diagnosis_block(same).find("does not apply to this record set (the records' amplitudes differ by less than 20%") !=
        std::string::npos);
}

TEST_CASE("a switched-off law contributes nothing, a switched-on one is the law itself") {
  DefaultModel<> model;
  const int i = DefaultModel<>::law_index("stribeck_friction");
  REQUIRE(i >= 0);
  model.set_value("stribeck_friction.fc", 2.0);
  CHECK(model.law_force(std::size_t(i), 0.0, 0.1) == 0.0);
  model.set_active(std::size_t(i), true);
  CHECK(model.law_force(std::size_t(i), 0.0, 0.1) == Approx(StribeckFriction{2.0, 0.0, 0.01}.slip_force(0, 0.1, 1)));
  CHECK(DefaultModel<>::law_names().size() == 15);
}

TEST_CASE("nlh-identify writes a complete report, and --validate re-uses it; bad input leaves nothing") {
  namespace fs = std::filesystem;
  const char* bin = std::getenv("NLH_BIN");
  const std::string app = std::string(bin ? bin : NLH_BINARY_DIR "/apps") + "/nlh-identify";
  const fs::path dir = fs::temp_directory_path() / ("nlh_identify_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "data");
  for (const auto& r : virtual_stepped_sine(m_true, M_true, base_damping(), LinearSpring{k_true},
                                            stepped_sine_plan({4, 6, 7}, {0.003}, 6, 250, 1), Noise{}, 3)) {
    std::ofstream out(dir / "data" / (r.name + ".csv"));
    write_record(out, r);
  }
  const std::string out = (dir / "fit").string();
  REQUIRE(std::system((app + " --no-plots --data " + (dir / "data").string() + " --out " + out + " > " + (dir / "log").string()).c_str()) == 0);
  CHECK(fs::exists(out + "/report.json"));
  CHECK(fs::exists(out + "/fits/f4_a0.003.csv"));
  {
    std::ifstream in(out + "/report.json");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const char* key : {"\"effects_added\"", "\"error_before\"", "\"error_after\"", "\"parameters_before\"",
                            "\"parameters_after\"", "\"steps\"", "\"unexplained_residual\"", "\"holdout\"", "\"schema\""})
      CHECK(text.find(key) != std::string::npos);
  }
  const std::string val = (dir / "val").string();
  CHECK(std::system((app + " --no-plots --validate " + out + "/report.json --data " + (dir / "data").string() + " --out " + val + " > " + (dir / "log2").string()).c_str()) == 0);
  CHECK(fs::exists(val + "/report.json"));
  // bad input: a non-numeric cell -> non-zero exit, no report
  {
    std::ofstream bad(dir / "bad.csv");
    bad << "t,z,a_base\n0,0,0\n0.01,x,0\n0.02,0,0\n";
  }
  const std::string bad_out = (dir / "bad_out").string();
  CHECK(std::system((app + " --data " + (dir / "bad.csv").string() + " --out " + bad_out + " 2> " + (dir / "err").string()).c_str()) != 0);
  CHECK_FALSE(fs::exists(bad_out + "/report.json"));
  std::ifstream err(dir / "err");
  const std::string msg((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  CHECK(msg.find("bad.csv:3: column 2") != std::string::npos);
  // a report from another version is refused with a message
  {
    std::ofstream other(dir / "other.json");
    other << "{\"schema\": \"nlharvest.identify.report\", \"version\": 99}";
  }
  CHECK(std::system((app + " --validate " + (dir / "other.json").string() + " --data " + (dir / "data").string() + " --out " + (dir / "v2").string() + " 2> " + (dir / "err2").string()).c_str()) != 0);
  fs::remove_all(dir);
}
