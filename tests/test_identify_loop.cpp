// The identification loop's starts and decisions: a start the equation error
// gets wrong is recovered by the other starts; a record set no start model can
// explain is reported as such (start_fit_failed), not diagnosed; two effects in
// one record set are both found; a law that generalises active terms replaces
// them (its `replaces` member). Small records keep each case short.
#include <catch2/catch.hpp>

#include <nlharvest/nlharvest.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <string_view>

using namespace nlh;

namespace {
constexpr double m_true = 2.0, M_true = 2.5, k_true = 1974.0, c1_true = 3.0, fs_true = 1.0;

SteppedSinePlan small_plan(std::vector<double> frequencies, std::vector<double> amplitudes, double duration_s) {
  SteppedSinePlan plan;
  plan.frequencies_hz = std::move(frequencies);
  plan.amplitudes = std::move(amplitudes);
  plan.duration_s = duration_s;
  plan.sample_rate_hz = 200;
  plan.ramp_s = 1;
  return plan;
}

bool has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

/// Dry friction with a different level in each sliding direction: generalises Coulomb
/// friction (equal levels), so it declares `replaces`.
struct DirectionalFriction {
  static constexpr std::string_view name = "directional_friction";
  static constexpr bool set_valued = true;
  static constexpr std::array<std::string_view, 1> replaces = {"coulomb_friction"};
  double f_positive = 0.0, f_negative = 0.0;   // N, friction level sliding in +z and in -z
  Power power = Power::lost;
  template <class V> void parameters(V&& visit) {
    visit("f_positive", f_positive, Bound::nonnegative);
    visit("f_negative", f_negative, Bound::nonnegative);
  }
  double slip_force(double, double, int direction) const { return direction > 0 ? f_positive : -f_negative; }
  double dslip_dz(double, double, int) const { return 0.0; }
  double dslip_dv(double, double, int) const { return 0.0; }
  double stick_limit(int direction) const { return direction > 0 ? f_positive : f_negative; }
  Describing describing(double Z, double w) const { return numerical_describing(*this, Z, w, 256); }
};
}  // namespace

TEST_CASE("a law declares the laws it generalises; laws without the member replace nothing") {
  using Model = IdentifiedModel<LinearViscous, CoulombFriction, LinearSpring, DirectionalFriction>;
  check_force_law<DirectionalFriction>();
  CHECK(has_replaces<DirectionalFriction>::value);
  CHECK_FALSE(has_replaces<CoulombFriction>::value);
  CHECK(Model::replaces(std::size_t(Model::law_index("directional_friction"))) == std::vector<std::string>{"coulomb_friction"});
  CHECK(Model::replaces(std::size_t(Model::law_index("coulomb_friction"))).empty());
}

TEST_CASE("a candidate that generalises an active law replaces it") {
  using Model = IdentifiedModel<LinearViscous, CoulombFriction, LinearSpring, DirectionalFriction>;
  const auto records = virtual_stepped_sine(m_true, M_true, Forces(LinearViscous{c1_true}, DirectionalFriction{1.4, 0.6}),
                                            LinearSpring{k_true}, small_plan({4, 5, 6}, {0.002, 0.004}, 6), Noise{}, 21);
  const auto id = identify<Model>(make_dataset(records));
  INFO(summary(id));
  CHECK_FALSE(id.start_fit_failed);
  const auto replace = std::find_if(id.steps.begin(), id.steps.end(), [](const Step& s) { return s.accepted && s.action == "replace"; });
  REQUIRE(replace != id.steps.end());
  CHECK(replace->law == "directional_friction");
  CHECK(replace->replaced == std::vector<std::string>{"coulomb_friction"});
  CHECK(replace->decision.find("replaced coulomb_friction by directional_friction") == 0);
  CHECK(id.after.model.active_law_names() == std::vector<std::string>{"linear_damping", "linear_stiffness", "directional_friction"});
  CHECK(has(id.terms_dropped, "coulomb_friction"));
  for (const auto& [name, truth] : std::map<std::string, double>{{"directional_friction.f_positive", 1.4},
                                                                 {"directional_friction.f_negative", 0.6}}) {
    const auto& p = id.after.parameters.at(name);
    INFO(name << " = " << p.value << " +- " << p.standard_error);
    CHECK(std::abs(p.value - truth) <= 3 * p.standard_error + 0.01 * truth);
  }
}

TEST_CASE("a start the equation error gets wrong (noisy position sensor) is recovered") {
  // 0.1 mm of position noise on a 2-4 mm motion: differentiated twice for the equation
  // error, it biases the start model; the output-error starts do not differentiate
  Noise noise;
  noise.z_m = 1e-4;
  const auto records = virtual_stepped_sine(m_true, M_true, Forces(LinearViscous{c1_true}, CoulombFriction{fs_true}),
                                            LinearSpring{k_true}, small_plan({4, 5, 6}, {0.002, 0.004}, 6), noise, 24);
  IdentifyOptions o;
  o.max_effects = 0;   // the start is under test
  const auto id = identify<DefaultModel<>>(make_dataset(records), o);
  INFO(summary(id));
  REQUIRE(id.starts.size() >= 3);
  const auto chosen = std::find_if(id.starts.begin(), id.starts.end(), [](const StartTrial& s) { return s.chosen; });
  REQUIRE(chosen != id.starts.end());
  CHECK(id.starts.front().name == "equation error");
  // the equation-error start, as started, leaves at least twice the error of the chosen start
  // after its short fit (which is at the noise level)
  CHECK(id.starts.front().initial_nrmse_percent > 2 * chosen->short_fit_nrmse_percent);
  CHECK_FALSE(id.start_fit_failed);
  for (const auto& [name, truth] : std::map<std::string, double>{{"M", M_true}, {"linear_damping.c1", c1_true},
                                                                 {"coulomb_friction.fs", fs_true},
                                                                 {"linear_stiffness.k", k_true}}) {
    const auto& p = id.before.parameters.at(name);
    INFO(name << " = " << p.value << " +- " << p.standard_error);
    CHECK(std::abs(p.value - truth) <= 3.0 * p.standard_error);
  }
}

TEST_CASE("a record set no start model can explain is reported as a failed start fit") {
  auto records = virtual_stepped_sine(m_true, M_true, Forces(LinearViscous{c1_true}, CoulombFriction{fs_true}),
                                      LinearSpring{k_true}, small_plan({4, 6, 8}, {0.003}, 5), Noise{}, 22);
  // z replaced by slowly varying noise unrelated to the drive (an AR(1) process: it moves,
  // so the equation error has samples, but nothing the excitation explains)
  std::mt19937_64 rng(5);
  std::normal_distribution<double> gauss(0.0, 1e-4);
  for (Record& r : records) {
    double x = 0;
    for (double& z : r.z) z = x = 0.98 * x + gauss(rng);
  }
  const auto id = identify<DefaultModel<>>(make_dataset(records));
  INFO(summary(id));
  CHECK(id.start_fit_failed);
  CHECK(id.start_fit_failure.find("less than half of the output variance explained") != std::string::npos);
  CHECK_FALSE(id.unexplained_residual);   // not a diagnosis: the fit failed
  CHECK(summary(id).find("START FIT FAILED") == 0);
  CHECK(id.before.score_train() > 70.7);
}

TEST_CASE("two effects in one record set are both found: a softening spring and Stribeck friction") {
  const auto records = virtual_stepped_sine(
      m_true, M_true, Forces(LinearViscous{c1_true}, CoulombFriction{fs_true}, StribeckFriction{0.0, 1.0, 0.01}),
      Forces(LinearSpring{k_true}, CubicSpring{-2e6}), small_plan({4, 5, 6, 7}, {0.004}, 5), Noise{}, 23);
  IdentifyOptions o;
  // the two effects and the look-alike of the spring (end stops), not every law: keeps the case short
  o.candidates = {"cubic_stiffness", "stribeck_friction", "end_stops"};
  o.max_effects = 2;
  std::vector<std::string> progress;
  o.progress = [&](const std::string& line) { progress.push_back(line); };
  const auto id = identify<DefaultModel<>>(make_dataset(records), o);
  INFO(summary(id));
  CHECK_FALSE(id.start_fit_failed);
  CHECK(has(id.effects_added, "cubic_stiffness"));
  CHECK(has(id.effects_added, "stribeck_friction"));
  const auto& k3 = id.after.parameters.at("cubic_stiffness.k3");
  CHECK(std::abs(k3.value + 2e6) <= 3 * k3.standard_error + 0.02 * 2e6);
  CHECK(id.after.errors.holdout <= 0.5 * id.before.errors.holdout);
  CHECK_FALSE(id.unexplained_residual);
  REQUIRE_FALSE(progress.empty());
  CHECK(progress.front().find(" s] start") != std::string::npos);
  CHECK(std::any_of(progress.begin(), progress.end(), [](const std::string& l) { return l.find("round 2") != std::string::npos; }));
}

TEST_CASE("a rig held by its static friction in most records is identified with Stribeck friction") {
  // static friction 2.6 times the kinetic level: at these drives 7 of the 12 records never slide
  // (z within its noise), and the others stick for much of each cycle
  // (the stepped-sine workload of bench/identify_timing.sh: 25 s at 200 Hz, a 2 s fade-in)
  SteppedSinePlan plan = small_plan({4, 5, 6, 7}, {0.0005, 0.001, 0.002}, 25);
  plan.ramp_s = 2;
  const auto records = virtual_stepped_sine(
      m_true, M_true, Forces(LinearViscous{c1_true}, CoulombFriction{fs_true}, StribeckFriction{0.0, 1.6, 0.01}),
      LinearSpring{k_true}, plan, Noise{}, 5);
  IdentifyOptions o;
  o.memory_laws = IdentifyOptions::MemoryLaws::never;
  const auto id = identify<DefaultModel<>>(make_dataset(records), o);
  INFO(summary(id));
  CHECK_FALSE(id.start_fit_failed);
  CHECK(has(id.effects_added, "stribeck_friction"));
  REQUIRE(id.after.parameters.count("stribeck_friction.fs_excess"));
  // the levels are near, not yet within 3 standard errors on every realisation
  CHECK(id.after.parameters.at("stribeck_friction.fs_excess").value == Approx(1.6).epsilon(0.1));
  CHECK(id.after.parameters.at("coulomb_friction.fs").value == Approx(fs_true).epsilon(0.15));
  CHECK(id.after.parameters.at("M").value == Approx(M_true).epsilon(0.03));
  CHECK(id.after.errors.holdout < 0.1 * id.before.errors.holdout);
}

TEST_CASE("a candidate met again on the same model keeps its earlier trial") {
  // the rig's softening spring is not in the law list: the residual stays unexplained after the
  // round without memory laws, so Dahl friction is tried in a further round on the same model,
  // beside the force offset that round 1 rejected
  using Model = IdentifiedModel<LinearViscous, CoulombFriction, LinearSpring, ForceOffset, DahlFriction>;
  const auto records = virtual_stepped_sine(m_true, M_true, Forces(LinearViscous{c1_true}, CoulombFriction{fs_true}),
                                            Forces(LinearSpring{k_true}, CubicSpring{-2e6}),
                                            small_plan({4, 5, 6}, {0.004}, 5), Noise{}, 25);
  const auto id = identify<Model>(make_dataset(records));
  INFO(summary(id));
  CHECK(id.rule.find("keeps its earlier trial") != std::string::npos);
  auto step_of = [&](int round, const std::string& law) {
    return std::find_if(id.steps.begin(), id.steps.end(),
                        [&](const Step& s) { return s.step == round && s.law == law && s.action == "add"; });
  };
  const auto first = step_of(1, "force_offset"), again = step_of(2, "force_offset"), dahl = step_of(2, "dahl_friction");
  REQUIRE(first != id.steps.end());
  REQUIRE(again != id.steps.end());
  REQUIRE(dahl != id.steps.end());
  CHECK_FALSE(first->accepted);
  CHECK(first->reused_from == 0);
  CHECK(dahl->reused_from == 0);
  CHECK(again->reused_from == 1);
  CHECK(again->decision.find("fitted in round 1 on the same model") != std::string::npos);
  // the same trial: identical errors, BIC change and parameters
  CHECK(again->errors.train == first->errors.train);
  CHECK(again->errors.holdout == first->errors.holdout);
  CHECK(again->delta_bic == first->delta_bic);
  REQUIRE(again->parameters.size() == first->parameters.size());
  for (const auto& [name, p] : first->parameters) CHECK(again->parameters.at(name).value == p.value);
}
