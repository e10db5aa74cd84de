// Nonlinear starts: on a record a linear model cannot explain (a strongly hardening free decay,
// whose frequency doubles as its amplitude falls), the equation error proposes the cubic
// stiffness, and the loop starts from it instead of stopping at a failed linear start. On a
// chaotic record (a bistable harvester in cross-well motion), whose free run no model can
// follow, the loop simulates shooting windows from the measured states instead.
#include <catch2/catch.hpp>

#include "support/identify_fixture.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

using namespace nlh;

namespace {
constexpr double M_kg = 1.0, c_N_s_m = 0.5, k_N_m = 400.0, k3_N_m3 = 4e6, release_m = 0.02;

/// Two free decays of the hardening oscillator above, released from +-release_m; the base does
/// not move, so its acceleration channel holds only its sensor's noise.
DataSet hardening_decays(double duration_s, unsigned seed) {
  BroadbandPlan p;
  p.kind = ExcitationKind::free_decay;
  p.amplitude = release_m;
  p.records = 2;
  p.duration_s = duration_s;
  p.sample_rate_hz = 1000;
  Noise noise;
  noise.z_m = 2e-6;
  noise.a_base_m_s2 = 2e-3;
  return make_dataset(virtual_broadband(M_kg, M_kg, LinearViscous{c_N_s_m}, Forces(LinearSpring{k_N_m}, CubicSpring{k3_N_m3}),
                                        p, noise, seed));
}

double value_of(const DefaultModel<>& m, const std::string& name) {
  const auto info = m.parameters();
  const auto p = m.values();
  for (std::size_t j = 0; j < info.size(); ++j) if (info[j].name == name) return p[j];
  FAIL("no parameter " << name);
  return 0;
}
}  // namespace

TEST_CASE("nonlinear starts: the equation error proposes the cubic stiffness of a hardening free decay first") {
  const DataSet d = hardening_decays(8.0, 3);
  CHECK(d.undriven());   // the base acceleration is its sensor's noise: simulated undriven
  DefaultModel<> start;
  start.m = start.M = d.m;
  for (const char* law : {"linear_damping", "coulomb_friction", "linear_stiffness"}) start.set_active(std::size_t(start.law_index(law)), true);
  std::vector<std::size_t> candidates;
  for (std::size_t i = 0; i < DefaultModel<>::law_count; ++i) if (!start.active(i)) candidates.push_back(i);
  const auto starts = nonlinear_starts(start, d, equation_error_data(d, d.train), candidates, {0}, {}, 2);
  REQUIRE(!starts.empty());
  const auto& best = starts.front();
  INFO(best.name);
  CHECK(best.model.active(std::size_t(start.law_index("cubic_stiffness"))));
  CHECK(value_of(best.model, "cubic_stiffness.k3") == Approx(k3_N_m3).epsilon(0.05));
  CHECK(value_of(best.model, "linear_stiffness.k") == Approx(k_N_m).epsilon(0.05));
  CHECK(best.model.M == M_kg);   // held: a free motion does not fix the scale
  for (std::size_t k = 1; k < starts.size(); ++k) CHECK(starts[k].equation_error_cost >= best.equation_error_cost);
}

TEST_CASE("nonlinear starts: the loop identifies a strongly hardening free decay that no linear start explains") {
  const DataSet d = hardening_decays(8.0, 5);
  const auto id = identify<DefaultModel<>>(d);
  INFO(summary(id, "", ""));
  CHECK_FALSE(id.start_fit_failed);
  CHECK_FALSE(surface_shows_memory(id.surface_before));   // undriven: the state fixes the travel
  // every linear start fails; a nonlinear one is chosen
  bool linear_failed = true, nonlinear_chosen = false;
  for (const auto& s : id.starts) {
    const bool nonlinear = s.name.find("equation error with") != std::string::npos || s.name.find("sparse") != std::string::npos;
    if (!nonlinear && s.short_fit_nrmse_percent < 100 * std::sqrt(0.5)) linear_failed = false;
    if (nonlinear && s.chosen) nonlinear_chosen = true;
  }
  CHECK(linear_failed);
  CHECK(nonlinear_chosen);
  CHECK(id.shooting_horizon_s == 0);   // a decay's free run can be followed
  CHECK(std::find(id.effects_added.begin(), id.effects_added.end(), "cubic_stiffness") != id.effects_added.end());
  REQUIRE(id.after.parameters.count("cubic_stiffness.k3"));
  CHECK(id.after.parameters.at("cubic_stiffness.k3").value == Approx(k3_N_m3).epsilon(0.02));
  CHECK(id.after.parameters.at("linear_stiffness.k").value == Approx(k_N_m).epsilon(0.02));
  CHECK(id.after.parameters.at("linear_damping.c1").value == Approx(c_N_s_m).epsilon(0.05));
  CHECK(id.after.errors.holdout < 20.0);
}

TEST_CASE("shooting windows: a chaotic bistable harvester is identified with its negative and cubic stiffness") {
  // two wells at +-10 mm, 7 Hz about each, driven across them at 5 Hz (Holmes' chaotic Duffing
  // oscillator scaled: delta 0.25, gamma 0.3, omega 1 in units of the 5 Hz well frequency)
  constexpr double k = -987.0, k3 = 9.87e6, c = 7.85;
  SteppedSinePlan plan;
  plan.frequencies_hz = {5.0};
  plan.amplitudes = {0.003};
  plan.duration_s = 40;
  plan.sample_rate_hz = 500;
  Noise noise;
  noise.z_m = 2e-6;
  noise.a_base_m_s2 = 2e-3;
  const DataSet d = make_dataset(virtual_stepped_sine(1.0, 1.0, LinearViscous{c}, Forces(LinearSpring{k}, CubicSpring{k3}),
                                                      plan, noise, 2));
  IdentifyOptions o;
  o.memory_laws = IdentifyOptions::MemoryLaws::never;
  const auto id = identify<DefaultModel<>>(d, o);
  INFO(summary(id, "", ""));
  CHECK(id.shooting_horizon_s == Approx(0.2));   // one cycle of the drive
  CHECK_FALSE(id.start_fit_failed);
  REQUIRE(id.after.parameters.count("linear_stiffness.k"));
  REQUIRE(id.after.parameters.count("cubic_stiffness.k3"));
  const ParameterEstimate ek = id.after.parameters.at("linear_stiffness.k"), ek3 = id.after.parameters.at("cubic_stiffness.k3");
  CHECK(std::abs(ek.value - k) < 3 * ek.standard_error);
  CHECK(std::abs(ek3.value - k3) < 3 * ek3.standard_error);
  CHECK(ek.value == Approx(k).epsilon(0.01));
  CHECK(ek3.value == Approx(k3).epsilon(0.01));
  CHECK(id.after.errors.holdout < 1.0);
}

TEST_CASE("an impact test at 10 kHz: the decay whose frequency falls with its amplitude is found as a cubic stiffness") {
  // a 2 ms hammer pulse of 1 kN on 1 kg at 32 Hz: the mass swings out to 5 mm, where the hardening
  // spring raises the frequency by 5 %; 40 001 samples, force noise and all
  constexpr double k = 4e4, k3 = 2.2e8, c = 2.0;
  BroadbandPlan p;
  p.kind = ExcitationKind::impulse;
  p.drive = Drive::force;
  p.amplitude = 1000;
  p.pulse_width_s = 0.002;
  p.duration_s = 4;
  p.sample_rate_hz = 10000;
  const auto records = virtual_broadband(1.0, 1.0, LinearViscous{c}, Forces(LinearSpring{k}, CubicSpring{k3}), p, Noise{}, 4);
  REQUIRE(records.front().t.size() == 40001);
  const DataSet d = make_dataset(records);
  const auto id = identify<DefaultModel<>>(d);   // the memory gate as a user gets it
  INFO(summary(id, "", ""));
  CHECK_FALSE(id.start_fit_failed);
  CHECK_FALSE(surface_shows_memory(id.surface_before));   // a free decay shows no memory: the state fixes the travel
  CHECK(std::find(id.effects_added.begin(), id.effects_added.end(), "cubic_stiffness") != id.effects_added.end());
  for (const auto& law : id.effects_added) CHECK(!DefaultModel<>::has_states(std::size_t(DefaultModel<>::law_index(law))));
  REQUIRE(id.after.parameters.count("cubic_stiffness.k3"));
  CHECK(id.after.parameters.at("cubic_stiffness.k3").value == Approx(k3).epsilon(0.02));
  CHECK(id.after.parameters.at("linear_stiffness.k").value == Approx(k).epsilon(0.01));
  CHECK(id.after.parameters.at("linear_damping.c1").value == Approx(c).epsilon(0.05));
  CHECK(id.after.parameters.at("M").value == Approx(1.0).epsilon(0.01));
  CHECK(id.after.errors.holdout < 5.0);
}
