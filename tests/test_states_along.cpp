// The states of friction laws with memory integrated along a sampled motion (inverse dynamics and
// the equation error): the error-controlled SDIRK of detail::add_force_along against a fine
// fixed-step reference (StateStepper, a separate implementation), its step counts, and the
// replay of step counts that keeps finite-difference columns smooth. Every law with states in
// the list of laws is checked.
#include <catch2/catch.hpp>

#include <nlharvest/nlharvest.hpp>

#include "support/states_along.hpp"

#include <cmath>
#include <numeric>
#include <vector>

using namespace nlh;
using namespace nlh::test;

namespace {

template <class L>
std::vector<double> force_along(const L& law, const Motion& m, const StateSteps* given = nullptr,
                                StateSteps* taken = nullptr) {
  std::vector<double> F(m.t.size(), 0.0);
  detail::add_force_along(law, m.t, m.z, m.v, F, given, taken);
  return F;
}

double relative_rms(const std::vector<double>& a, const std::vector<double>& b) {
  double e = 0, r = 0;
  for (std::size_t i = 0; i < a.size(); ++i) e += (a[i] - b[i]) * (a[i] - b[i]), r += b[i] * b[i];
  return std::sqrt(e / r);
}

double mean_substeps(const StateSteps& steps) {
  return double(std::accumulate(steps.begin() + 1, steps.end(), 0L)) / double(steps.size() - 1);
}

// Amplitudes 1, scales (positive parameters) `scale`: the motion's travel per sample over the
// scale sets how stiff the states are.
template <class L>
L law_with_scale(double scale) {
  L law{};
  law.parameters([&](const char*, double& v, Bound b) { v = b == Bound::positive ? scale : 1.0; });
  return law;
}

}  // namespace

TEST_CASE("states along a sampled motion match a fine fixed-step reference to 1% rms, for every law with states") {
  // travel per sample 0.02x (smooth) and 20x (stiff: the states relax within a sample) the law's scales
  const Motion slow = two_tones("slow", 1000, 8, 1.0, 0.3, 1.1);
  for_each_law_type<filter_t<AllLaws, with_states>>([&](auto tag) {
    using L = typename decltype(tag)::type;
    for (double scale : {0.3, 3e-4}) {
      const L law = law_with_scale<L>(scale);
      INFO(L::name << ", scale " << scale);
      const std::vector<double> ref = reference_force(law, slow, 200);
      StateSteps steps;
      const std::vector<double> F = force_along(law, slow, nullptr, &steps);
      CHECK(relative_rms(F, ref) < 1e-2);
      // one substep per sample on the quasi-steady branch; the reversals need more
      CHECK(mean_substeps(steps) < 2.0);
    }
  });
}

TEST_CASE("states along a motion: the friction fits of the EMPS record, on a 1 kHz and a 200 Hz motion") {
  LuGreFriction lugre;   // the LuGre fitted in Coulomb's place: pre-sliding 7 um, a stiff bristle
  lugre.fc = 0.012, lugre.fs_excess = 18.3, lugre.vs = 0.128, lugre.z_ps = 7.07e-6, lugre.sigma1 = 1586;
  MaxwellSlipFriction<4> maxwell;
  maxwell.fc = 20, maxwell.z_ps = 2e-5;
  DahlFriction dahl;
  dahl.fc = 20.4, dahl.z_ps = 4.7e-6;
  for (const Motion& m : {two_tones("1 kHz", 1000, 10, 0.1, 0.3, 1.1), two_tones("200 Hz", 200, 10, 2e-3, 5, 13)}) {
    INFO(m.t.size() << " samples");
    CHECK(relative_rms(force_along(lugre, m), reference_force(lugre, m, 400)) < 1e-2);
    CHECK(relative_rms(force_along(maxwell, m), reference_force(maxwell, m, 200)) < 1e-2);
    CHECK(relative_rms(force_along(dahl, m), reference_force(dahl, m, 400)) < 1e-2);
  }
}

TEST_CASE("states along a motion: given step counts reproduce the run that took them, and keep differences smooth") {
  const Motion m = two_tones("1 kHz", 1000, 5, 0.1, 0.3, 1.1);
  LuGreFriction law;
  law.fc = 10, law.fs_excess = 16, law.vs = 0.01, law.z_ps = 1e-5, law.sigma1 = 50;
  StateSteps steps;
  const std::vector<double> F = force_along(law, m, nullptr, &steps);
  REQUIRE(steps.size() == m.t.size());
  CHECK(relative_rms(force_along(law, m, &steps), F) < 1e-9);   // the same steps (Newton to 1e-10)
  // d F / d z_ps by a 1e-6 relative step and by a 1e-4 one, both on the same steps: they agree
  // (adaptive steps that changed with the parameter would make the small step's quotient noise)
  const auto derivative = [&](double rel) {
    LuGreFriction moved = law;
    moved.z_ps *= 1 + rel;
    const std::vector<double> G = force_along(moved, m, &steps);
    std::vector<double> d(G.size());
    for (std::size_t i = 0; i < G.size(); ++i) d[i] = (G[i] - F[i]) / (rel * law.z_ps);
    return d;
  };
  CHECK(relative_rms(derivative(1e-6), derivative(1e-4)) < 1e-3);
  StateSteps wrong(m.t.size() - 1, 1);
  CHECK_THROWS_AS(force_along(law, m, &wrong), InvalidParameter);
}
