// Harmonic balance with exact set-valued friction (dynamic Lagrangian), through
// the stick-slip threshold, with the stability of stick-slip orbits, and
// multi-harmonic HB of laws with internal states; checked against exact
// stick-slip time integration.
#include <catch2/catch.hpp>

#include <nlharvest/harmonic_balance.hpp>
#include <nlharvest/simulate.hpp>

#include "support/hb_derivative_checks.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <vector>

using namespace nlh;
using nlh::test::check_hb_derivatives;

namespace {
constexpr double m1 = 1.0, wn = 2.0 * pi, k1 = m1 * wn * wn, c1 = 1.343, fs = 1.0;

SteadyStateOptions accurate() {
  SteadyStateOptions o;
  o.integration.rtol = 1e-10;
  o.settle_tol = 1e-10;
  return o;
}
// Lin + Coulomb (m 1, k 4 pi^2, c1 1.343 harvested, fs 1)
auto lin_coulomb(double Omega, double Y) {
  return Oscillator(m1, Forces(LinearViscous{c1, Power::harvested}, CoulombFriction{fs}), LinearSpring{k1},
                    HarmonicBase{Y, Omega * wn, 0.0});
}
MultiHarmonicOptions hb(int H) {
  MultiHarmonicOptions o;
  o.harmonics = H;
  return o;
}
double relative(double a, double b) { return std::abs(a - b) / std::abs(b); }
}  // namespace

TEST_CASE("exact friction: the dynamic Lagrangian Jacobian equals finite differences") {
  // Stribeck and Coulomb together, asymmetric drive phase, a motion that sticks and slips
  Oscillator osc(m1, Forces(LinearViscous{0.3}, CoulombFriction{0.3}, StribeckFriction{0.2, 0.3, 0.05}),
                 Forces(LinearSpring{k1}, CubicSpring{20.0}), HarmonicBase{0.03, 0.9 * wn, 0.3});
  MultiHarmonicOptions o = hb(4);
  o.time_samples = 64;
  o.stability = false;
  MultiHarmonicSolver<decltype(osc)> solver(osc, o);
  REQUIRE(solver.exact_friction());
  Eigen::VectorXd x(9);
  x << 0.001, 0.01, -0.02, 0.002, 0.001, -0.001, 0.0004, 0.0002, -0.0003;
  const PeriodicSolution at_x = solver.describe(x, 0, 0.0);
  REQUIRE(at_x.stick_fraction > 0.0);  // both kinds of sample are exercised
  REQUIRE(at_x.stick_fraction < 1.0);
  // small steps: the residual is piecewise smooth; no sample may change phase
  check_hb_derivatives(solver, x, 0.9 * wn, 0.03, 1e-9, 1e-5);
}

namespace {
struct BandPoint {
  double Omega, Y;
};
// stick-slip points of two ranges (Omega = 1, Y 0.026..0.040; Y = 0.246, Omega 0.36..0.7),
// from just above the threshold (Y 0.026 m: stuck 78 % of the period) to almost continuous sliding
const std::vector<BandPoint> band = {{1.0, 0.026}, {1.0, 0.030}, {1.0, 0.034}, {1.0, 0.038},
                                     {0.36, 0.246}, {0.44, 0.246}, {0.54, 0.246}};
struct Errors {
  double Z = 0, P = 0;
};
Errors worst_errors(int H, HbFriction friction, const std::vector<SteadyState>& exact, std::ostringstream& table) {
  Errors worst;
  for (std::size_t i = 0; i < band.size(); ++i) {
    MultiHarmonicOptions o = hb(H);
    o.friction = friction;
    const PeriodicSolution s = solve_multi_harmonic(lin_coulomb(band[i].Omega, band[i].Y), o);
    const double eZ = relative(s.Z, exact[i].Z), eP = relative(s.P_harvest, exact[i].P_harvest);
    table << "  H " << H << (friction == HbFriction::tanh ? " tanh " : " exact") << " Omega " << band[i].Omega
          << " Y " << band[i].Y << ": Z error " << eZ << ", P error " << eP << ", stuck " << s.stick_fraction
          << " (time integration " << exact[i].stick_fraction << ")\n";
    worst.Z = std::max(worst.Z, eZ);
    worst.P = std::max(worst.P, eP);
    if (friction == HbFriction::dynamic_lagrangian) {
      CHECK(s.stable);
      if (H >= 15) CHECK(std::abs(s.stick_fraction - exact[i].stick_fraction) < 0.01);  // measured <= 0.007
    }
  }
  return worst;
}
}  // namespace

TEST_CASE("exact-friction HB converges to exact stick-slip time integration in the stick-slip band") {
  std::vector<SteadyState> exact;
  for (const BandPoint& p : band) {
    exact.push_back(steady_state(lin_coulomb(p.Omega, p.Y), accurate()));
    REQUIRE(exact.back().stick_fraction > 0.0);
  }
  std::ostringstream table;
  const Errors tanh15 = worst_errors(15, HbFriction::tanh, exact, table);
  const Errors dl5 = worst_errors(5, HbFriction::dynamic_lagrangian, exact, table);
  const Errors dl15 = worst_errors(15, HbFriction::dynamic_lagrangian, exact, table);
  WARN(table.str() << "worst (Z, P): tanh H 15 " << tanh15.Z << ", " << tanh15.P << "; exact H 5 " << dl5.Z << ", "
                   << dl5.P << "; exact H 15 " << dl15.Z << ", " << dl15.P);
  // the targets (bench_hb_friction: 0.42 % and 0.30 % over all 23 stick-slip points)
  CHECK(dl15.Z < 0.01);
  CHECK(dl15.P < 0.02);
  CHECK(dl15.Z < dl5.Z);  // the harmonics converge
  CHECK(dl15.Z < 0.1 * tanh15.Z);
  CHECK(dl15.P < 0.1 * tanh15.P);
}

TEST_CASE("continuation in Y passes from rest through stick-slip to sliding; the no-motion branch says so") {
  const auto osc = lin_coulomb(1.0, 0.01);
  const double Y_threshold = fs / (m1 * wn * wn);  // the drive's peak first reaches fs
  ContinuationOptions co;
  co.hb = hb(9);
  const auto branch = continue_in_amplitude(osc, 0.01, 0.06, co);
  REQUIRE(branch.back().Y == Approx(0.06).epsilon(1e-12));
  int at_rest = 0, stick_slip = 0;
  for (std::size_t i = 0; i < branch.size(); ++i) {
    const PeriodicSolution& p = branch[i];
    INFO("Y = " << p.Y << ", Z = " << p.Z << ", stuck " << p.stick_fraction);
    CHECK(p.stable);
    if (p.Y < Y_threshold * (1 - 1e-9)) {
      CHECK_FALSE(p.moving);
      CHECK(p.stick_fraction == 1.0);
      CHECK(p.Z < 1e-12);
      ++at_rest;
    } else if (p.Y > 1.02 * Y_threshold) {
      CHECK(p.moving);
    }
    if (p.stick_fraction > 0.0 && p.stick_fraction < 1.0) ++stick_slip;
    if (i > 0) CHECK(p.Z >= branch[i - 1].Z - 1e-12);
  }
  CHECK(at_rest >= 1);
  CHECK(stick_slip >= 3);
  const SteadyState top = steady_state(lin_coulomb(1.0, 0.06), accurate());
  CHECK(relative(branch.back().Z, top.Z) < 0.01);
  WARN("level curve through the threshold (H = 9): " << branch.size() << " points, " << at_rest << " at rest, "
       << stick_slip << " sticking part of the period; Z(0.06 m) = " << branch.back().Z << " m, time integration "
       << top.Z << " m");
}

TEST_CASE("continuation in Omega passes from rest through stick-slip to sliding") {
  const double Y = 0.246;
  const auto osc = lin_coulomb(0.2, Y);
  const double w_threshold = std::sqrt(fs / (m1 * Y));
  ContinuationOptions co;
  co.hb = hb(9);
  const auto branch = continue_in_frequency(osc, 0.2 * wn, 0.7 * wn, co);
  int at_rest = 0;
  for (const PeriodicSolution& p : branch) {
    INFO("omega = " << p.w << ", Z = " << p.Z << ", stuck " << p.stick_fraction);
    if (p.w < w_threshold * (1 - 1e-9)) {
      CHECK_FALSE(p.moving);
      ++at_rest;
    } else if (p.w > 1.02 * w_threshold) {
      CHECK(p.moving);
    }
  }
  CHECK(at_rest >= 1);
  const SteadyState end = steady_state(lin_coulomb(0.7, Y), accurate());
  CHECK(relative(branch.back().Z, end.Z) < 0.01);
}

TEST_CASE("a velocity-weakening set-valued law (Stribeck) gets exact stick-slip HB with no HB code of its own") {
  Oscillator osc(m1, Forces(LinearViscous{c1, Power::harvested}, StribeckFriction{0.7, 0.5, 0.05}), LinearSpring{k1},
                 HarmonicBase{0.246, 0.5 * wn, 0.0});
  const SteadyState exact = steady_state(osc, accurate());
  REQUIRE(exact.stick_fraction > 0.05);
  const PeriodicSolution s = solve_multi_harmonic(osc, hb(25));
  WARN("Stribeck, Omega 0.5: HB (H = 25) Z " << s.Z << " m, stuck " << s.stick_fraction << "; time integration "
       << exact.Z << " m, stuck " << exact.stick_fraction);
  CHECK(relative(s.Z, exact.Z) < 0.02);
  CHECK(relative(s.P_harvest, exact.P_harvest) < 0.04);
  CHECK(std::abs(s.stick_fraction - exact.stick_fraction) < 0.05);
}

TEST_CASE("stick-slip orbits: the monodromy has the zero multiplier of sticking; powers balance") {
  const PeriodicSolution s = solve_multi_harmonic(lin_coulomb(0.5, 0.246), hb(15));
  REQUIRE(s.stick_fraction > 0.0);
  REQUIRE(s.stability_computed);
  const double smallest = std::min(std::abs(s.floquet_multipliers[0]), std::abs(s.floquet_multipliers[1]));
  CHECK(smallest < 1e-12);  // a perturbed mass sticks too: its velocity is forgotten
  CHECK(s.max_floquet_multiplier < 1.0);
  CHECK(s.stable);
  CHECK(std::abs(s.P_in - s.P_harvest - s.P_loss) < 1e-8 * s.P_in);
}

TEST_CASE("multi-harmonic HB of a law with internal states (Dahl pre-sliding) matches time integration") {
  // pre-sliding distance 5 mm against a response of a few cm: the loop has a visible elastic part
  Oscillator osc(m1, Forces(LinearViscous{0.5, Power::harvested}, DahlFriction{0.5, 0.005}), LinearSpring{k1},
                 HarmonicBase{0.05, 0.8 * wn, 0.0});
  const SteadyState exact = steady_state(osc, accurate());
  const PeriodicSolution s = solve_multi_harmonic(osc, hb(9));
  WARN("Dahl (z_ps 5 mm), Omega 0.8: HB (H = 9) Z " << s.Z << " m, P_loss " << s.P_loss
       << " W; time integration Z " << exact.Z << " m, P_loss " << exact.P_loss << " W");
  CHECK(relative(s.Z, exact.Z) < 2e-3);
  CHECK(relative(s.P_loss, exact.P_loss) < 5e-3);
  CHECK(relative(s.P_harvest, exact.P_harvest) < 5e-3);
  CHECK(s.stability_computed);  // with the states' variational equations (test_friction_memory compares the multipliers)
  CHECK(s.stable == exact.stable);
}

TEST_CASE("continuous sliding: saltation multipliers equal the limit of stiff tanh friction") {
  // Omega 0.64 at Y = 0.246 m: the exact motion slides the whole period (reverses without sticking)
  const auto osc = lin_coulomb(0.64, 0.246);
  REQUIRE(steady_state(osc, accurate()).stick_fraction == 0.0);
  const PeriodicSolution exact = solve_multi_harmonic(osc, hb(15));
  MultiHarmonicOptions o = hb(15);
  o.friction = HbFriction::tanh;
  o.eps_relative = 1e-3;
  const PeriodicSolution smooth = solve_multi_harmonic(osc, o);
  REQUIRE(exact.stability_computed);
  REQUIRE(smooth.stability_computed);
  WARN("continuous sliding, Omega 0.64: max |multiplier| exact friction (saltation) " << exact.max_floquet_multiplier
       << ", tanh (eps " << smooth.eps << " m/s) " << smooth.max_floquet_multiplier);
  const double smallest = std::min(std::abs(exact.floquet_multipliers[0]), std::abs(exact.floquet_multipliers[1]));
  CHECK(smallest > 1e-3);  // no spurious sticking collapses the velocity
  // measured 6.5 % apart: the reversal is placed at a sample boundary (T / 256 here) and the
  // two orbits are different approximations. Without the physical check of the stuck runs the
  // samples classed stuck at each reversal would collapse the velocity (a zero multiplier).
  CHECK(relative(exact.max_floquet_multiplier, smooth.max_floquet_multiplier) < 0.1);
  CHECK(exact.stable);
}
