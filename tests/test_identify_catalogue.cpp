// The wider law catalogue through the identification loop: each new effect
// (asymmetric damping, asymmetric stiffness) planted in the base model must be
// found by identify<DefaultModel<>> from the default start laws - from
// stepped-sine records and from multisine records - with its parameter within
// 3 standard errors; clean broadband records of the base model must end with
// no effect added. Small data sets (10 s at 300 Hz, 4-6 records).
#include <catch2/catch.hpp>

#include "support/identify_fixture.hpp"

#include <chrono>
#include <cmath>
#include <string>

using namespace nlh;
using namespace nlh::test;

namespace {
constexpr double c_a_true = 1.5;   // c+ = 4.5, c- = 1.5 N s/m
constexpr double k2_true = 2e4;    // N/m^2: |k2 z| / k = 10% at z = 10 mm

template <class Damping, class Stiffness>
std::vector<Record> stepped_sine_records(const Damping& damping, const Stiffness& stiffness, unsigned seed) {
  return virtual_stepped_sine(m_true, M_true, damping, stiffness,
                              stepped_sine_plan({4, 5, 6}, {0.002, 0.004}, 10, 300, 2), Noise{}, seed);
}

template <class Damping, class Stiffness>
std::vector<Record> broadband_records(ExcitationKind kind, const Damping& damping, const Stiffness& stiffness,
                                      unsigned seed) {
  BroadbandPlan plan;
  plan.kind = kind;
  plan.f_min_hz = 2;
  plan.f_max_hz = 10;
  plan.amplitude = 1e-3;   // rms base displacement [m]
  plan.records = 4;
  plan.duration_s = 10;
  plan.sample_rate_hz = 300;
  plan.ramp_s = 1;
  return virtual_broadband(m_true, M_true, damping, stiffness, plan, Noise{}, seed);
}

Identification<DefaultModel<>> identify_timed(const std::vector<Record>& records, const std::string& what) {
  const auto t0 = std::chrono::steady_clock::now();
  auto id = identify<DefaultModel<>>(make_dataset(records));
  WARN(what << ": " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s; added "
            << (id.effects_added.empty() ? std::string("none") : id.effects_added.front()));
  return id;
}

// The only effect added, and it lowers the held-out error.
void check_found_alone(const Identification<DefaultModel<>>& id, const std::string& effect, const std::string& parameter,
                       double truth) {
  check_first_effect(id, effect, {{parameter, truth}});
  INFO(summary(id));
  CHECK(id.effects_added.size() == 1);   // nothing else is "found"
  const auto& p = id.after.parameters.at(parameter);
  WARN(parameter << " = " << p.value << " +- " << p.standard_error << " (true " << truth << "); held-out NRMSE "
                 << id.before.errors.holdout << " -> " << id.after.errors.holdout << " %");
  CHECK(id.after.errors.holdout < id.before.errors.holdout);
}

const auto asymmetric_damping = Forces(LinearViscous{c1_true}, CoulombFriction{fs_true}, AsymmetricDamping{c_a_true});
const auto base_spring = LinearSpring{k_true};
const auto asymmetric_spring = Forces(LinearSpring{k_true}, AsymmetricStiffness{k2_true});
}  // namespace

TEST_CASE("asymmetric damping is found from stepped-sine records") {
  const auto id = identify_timed(stepped_sine_records(asymmetric_damping, base_spring, 31), "asymmetric damping, stepped sine");
  check_found_alone(id, "asymmetric_damping", "asymmetric_damping.c_a", c_a_true);
}

TEST_CASE("asymmetric damping is found from multisine records") {
  const auto id = identify_timed(broadband_records(ExcitationKind::multisine, asymmetric_damping, base_spring, 32),
                                 "asymmetric damping, multisine");
  check_found_alone(id, "asymmetric_damping", "asymmetric_damping.c_a", c_a_true);
}

TEST_CASE("asymmetric stiffness is found from stepped-sine records") {
  const auto id = identify_timed(stepped_sine_records(base_damping(), asymmetric_spring, 33), "asymmetric stiffness, stepped sine");
  check_found_alone(id, "asymmetric_stiffness", "asymmetric_stiffness.k2", k2_true);
}

TEST_CASE("asymmetric stiffness is found from multisine records") {
  const auto id = identify_timed(broadband_records(ExcitationKind::multisine, base_damping(), asymmetric_spring, 34),
                                 "asymmetric stiffness, multisine");
  check_found_alone(id, "asymmetric_stiffness", "asymmetric_stiffness.k2", k2_true);
}

namespace {
void check_no_false_discovery(ExcitationKind kind, unsigned seed) {
  const auto id = identify_timed(broadband_records(kind, base_damping(), base_spring, seed),
                                 std::string("base model, ") + to_string(kind));
  check_nothing_added(id);
  INFO(summary(id));
  for (const auto& [name, truth] : base_parameters()) {
    const auto& p = id.after.parameters.at(name);
    // The standard errors count the displacement noise only, not the noise of the measured
    // base acceleration that drives the simulation, so the start parameters are held to 1%
    // as in test_identify.cpp and their distance in standard errors is printed.
    WARN(to_string(kind) << ": " << name << " = " << p.value << " +- " << p.standard_error << " ("
                         << std::abs(p.value - truth) / p.standard_error << " se from " << truth << ")");
    CHECK(std::abs(p.value - truth) <= 0.01 * truth);
  }
}
}  // namespace

TEST_CASE("clean multisine records of the base model: no effect is added") {
  check_no_false_discovery(ExcitationKind::multisine, 35);
}

TEST_CASE("clean band-limited noise records of the base model: no effect is added") {
  check_no_false_discovery(ExcitationKind::random, 36);
}
