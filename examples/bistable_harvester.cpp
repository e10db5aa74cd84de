// A bistable harvester: a negative linear stiffness with a hardening cubic term,
// k z + k3 z^3 with k < 0 < k3, has two wells at z = +-sqrt(-k / k3) and a saddle
// at z = 0. Driven gently, the mass stays in the well it starts in (two mirror
// intra-well orbits coexist); driven harder it snaps through the saddle every
// half period (the cross-well orbit), with a much larger stroke and harvested
// power. Time integration from a given start finds the attractor of that start;
// every orbit shown is checked stable by its Floquet multipliers.
#include <nlharvest/simulate.hpp>

#include <cmath>
#include <cstdio>

namespace {
using namespace nlh;

// m 1 kg, k -10 N/m, k3 10 N/m^3 (wells at +-1 m), c1 0.5 N s/m harvested, Coulomb 0.2 N lost
Oscillator<Forces<LinearViscous, CoulombFriction>, Forces<LinearSpring, CubicSpring>> harvester(double Y, double w) {
  return {1.0, Forces(LinearViscous{0.5}, CoulombFriction{0.2}), Forces(LinearSpring{-10.0}, CubicSpring{10.0}),
          HarmonicBase{Y, w, 0.0}};
}

SteadyState from(double Y, double w, double z0) {
  SteadyStateOptions o;
  o.start = SteadyStateOptions::Start::given;
  o.z0 = z0;
  return steady_state(harvester(Y, w), o);
}

void show(const char* what, const SteadyState& s) {
  std::printf("%-28s Z = %.4f m, centre %+.4f m, P_harvest = %.4f W, max |mu| = %.3f (%s)\n", what, s.Z, s.z_mean,
              s.P_harvest, s.floquet_max, s.stable ? "stable" : "unstable");
}
}  // namespace

int main() {
  const double w = 4.0, well = std::sqrt(10.0 / 10.0);  // rad/s; m
  const SteadyState right = from(0.05, w, +well), left = from(0.05, w, -well);
  show("Y = 0.05 m, from the right well", right);
  show("Y = 0.05 m, from the left well", left);
  const SteadyState snap = from(0.5, w, 0.0);
  show("Y = 0.5 m, from rest at the saddle", snap);
  int failures = 0;
  auto check = [&](bool ok, const char* what) {
    if (!ok) std::printf("FAILED: %s\n", what), ++failures;
  };
  check(right.stable && left.stable && snap.stable, "every orbit shown is stable");
  check(right.z_mean > 0.5 * well && right.Z < well, "a gentle drive keeps the mass in the right well");
  check(std::abs(left.z_mean + right.z_mean) < 1e-6 && std::abs(left.Z - right.Z) < 1e-6 * right.Z,
        "the left-well orbit mirrors the right-well one");
  check(std::abs(snap.z_mean) < 1e-6 && snap.Z > well, "a strong drive snaps through the saddle, centred on it");
  check(std::abs(snap.Z - 2.072) < 5e-4, "the cross-well orbit: Z = 2.072 m");
  return failures == 0 ? 0 : 1;
}
