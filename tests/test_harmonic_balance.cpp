// Multi-harmonic harmonic balance, pseudo-arclength continuation and Floquet
// stability, checked against exact solutions, first-harmonic HB and time integration.
#include <catch2/catch.hpp>

#include <nlharvest/harmonic_balance.hpp>
#include <nlharvest/simulate.hpp>

#include "support/hb_derivative_checks.hpp"

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

using namespace nlh;
using nlh::test::check_hb_derivatives;

namespace {
constexpr double m1 = 1.0, wn = 2.0 * pi, k1 = m1 * wn * wn;

SteadyStateOptions accurate(FrictionTreatment friction = FrictionTreatment::exact_stick_slip()) {
  SteadyStateOptions o;
  o.integration.friction = friction;
  o.integration.rtol = 1e-10;
  o.settle_tol = 1e-10;
  return o;
}

// A hardening Duffing harvester with a clear fold in 0.5 wn .. 2 wn.
auto duffing(double w) {
  return Oscillator(m1, LinearViscous{0.5}, Forces(LinearSpring{k1}, CubicSpring{200.0}), HarmonicBase{0.02, w, 0.0});
}

// Smallest singular value over the largest of the HB Jacobian at a solution.
template <class Osc>
double jacobian_conditioning(const Osc& osc, const MultiHarmonicOptions& options, const PeriodicSolution& s) {
  MultiHarmonicSolver<Osc> solver(osc, options);
  solver.set_frequency(s.w);
  solver.set_amplitude(s.Y);
  solver.evaluate(s.coefficients, true);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(solver.jacobian());
  const auto& sv = svd.singularValues();
  return sv[sv.size() - 1] / sv[0];
}
}  // namespace

TEST_CASE("H = 1 multi-harmonic HB equals first-harmonic HB for smooth laws") {
  double worst = 0.0;
  for (double c1 : {0.0, 0.77}) {
    const double c3 = c1 > 0 ? 0.0263 : 0.052;  // Table 3: cubic and polynomial
    for (double Omega : {0.5, 0.9, 1.0, 1.2, 2.0}) {
      Oscillator osc(m1, Forces(LinearViscous{c1, Power::lost}, CubicViscous{c3}), LinearSpring{k1},
                     HarmonicBase{0.246, Omega * wn, 0.4});
      const FirstHarmonic fh = solve_first_harmonic(osc);
      REQUIRE(fh.moving);
      MultiHarmonicOptions o;
      o.harmonics = 1;
      // start away from the answer so Newton has work to do
      MultiHarmonicSolver<decltype(osc)> solver(osc, o);
      const Eigen::VectorXd guess = 1.3 * solver.first_harmonic_guess();
      const PeriodicSolution s = solve_multi_harmonic(osc, o, guess);
      CHECK(s.iterations > 0);
      const double rel = std::abs(s.Z1 - fh.Z) / fh.Z;
      worst = std::max(worst, rel);
      CHECK(rel < 1e-10);
      CHECK(std::abs(s.Z - s.Z1) < 1e-12 * s.Z1);
      CHECK(std::abs(s.coefficients[0]) < 1e-12 * s.Z1);  // symmetric laws: no offset
      CHECK(std::abs(std::remainder(s.phase1 - fh.phase, 2 * pi)) < 1e-9);
      // the harvested power of a single harmonic is the paper's eq. 6 (3/8 c3 w^4 Z^4)
      const double w = Omega * wn;
      CHECK(std::abs(s.P_harvest - 0.375 * c3 * std::pow(w * s.Z, 4)) < 1e-9 * s.P_harvest);
      CHECK(std::abs(s.P_loss - 0.5 * c1 * w * w * s.Z * s.Z) < 1e-9 * (s.P_loss + s.P_harvest));
      // energy balance holds to the residual: compare with the power scale F0 w Z
      CHECK(std::abs(s.P_in - s.P_harvest - s.P_loss) < 1e-8 * m1 * w * w * 0.246 * w * s.Z);
    }
  }
  WARN("H = 1 vs first-harmonic HB: worst relative difference in Z = " << worst);
}

TEST_CASE("linear system: multi-harmonic HB equals the exact transmissibility, Floquet multipliers exact") {
  const double c1 = 1.55, Y = 0.246;
  for (double Omega : {0.3, 0.95, 1.0, 1.7, 3.0}) {
    const double w = Omega * wn;
    Oscillator osc(m1, LinearViscous{c1}, LinearSpring{k1}, HarmonicBase{Y, w, 0.3});
    MultiHarmonicOptions o;
    o.harmonics = 5;
    const PeriodicSolution s = solve_multi_harmonic(osc, o);
    REQUIRE(s.converged);
    const double exact = m1 * w * w / std::hypot(k1 - m1 * w * w, c1 * w);
    CHECK(std::abs(s.Z / Y - exact) < 1e-12 * exact);
    CHECK(std::abs(s.Z1 - s.Z) < 1e-12 * s.Z);
    CHECK(std::abs(s.phase1 - std::atan2(c1 * w, k1 - m1 * w * w)) < 1e-12);
    CHECK(std::abs(s.P_harvest - 0.5 * c1 * w * w * s.Z * s.Z) < 1e-12 * s.P_harvest);
    CHECK(std::abs(s.P_in - s.P_harvest) < 1e-12 * s.P_in);
    // free vibration decays as exp(-c t / 2m): |mu| = exp(-c T / 2m) for both multipliers
    const double mu = std::exp(-c1 / (2 * m1) * 2 * pi / w);
    CHECK(s.stable);
    CHECK(std::abs(std::abs(s.floquet_multipliers[0]) - mu) < 1e-8);
    CHECK(std::abs(std::abs(s.floquet_multipliers[1]) - mu) < 1e-8);
  }
}

TEST_CASE("analytic Jacobian and parameter derivatives equal finite differences") {
  Oscillator osc(m1, Forces(LinearViscous{0.3}, CubicViscous{0.05}, CoulombFriction{0.5}, QuadraticViscous{0.2}),
                 Forces(LinearSpring{k1}, CubicSpring{20.0}, ForceOffset{0.7}), HarmonicBase{0.1, 0.8 * wn, 0.3});
  MultiHarmonicOptions o;
  o.harmonics = 4;
  o.friction = HbFriction::tanh;
  o.eps = 0.2;
  o.time_samples = 64;
  MultiHarmonicSolver<decltype(osc)> solver(osc, o);
  Eigen::VectorXd x(9);
  x << 0.01, 0.08, -0.05, 0.02, 0.01, -0.01, 0.004, 0.002, -0.003;
  check_hb_derivatives(solver, x, 0.8 * wn, 0.1, 1e-6, 1e-7);
}

TEST_CASE("asymmetric laws: the constant term carries the offset; powers balance") {
  Oscillator osc(m1, Forces(LinearViscous{0.5}, QuadraticViscous{0.3}), Forces(LinearSpring{k1}, ForceOffset{2.0}),
                 HarmonicBase{0.05, 0.9 * wn, 0.0});
  MultiHarmonicOptions o;
  o.harmonics = 9;
  const PeriodicSolution s = solve_multi_harmonic(osc, o);
  const SteadyState t = steady_state(osc, accurate());
  CHECK(std::abs(s.coefficients[0] + 2.0 / k1) < 1e-3 * s.Z);  // static deflection -f0/k
  CHECK(std::abs(s.Z - t.Z) < 1e-6 * t.Z);
  CHECK(std::abs(s.z_mean - t.z_mean) < 1e-6 * t.Z);
  CHECK(std::abs(s.P_harvest - t.P_harvest) < 1e-6 * t.P_harvest);
  CHECK(std::abs(s.P_in - s.P_harvest - s.P_loss) < 1e-8 * s.P_in);
}

TEST_CASE("Coulomb friction as tanh, stick-slip: HB converges to time integration as H grows") {
  // Omega = 0.5, fs = 1 N, c1 = 0.3: the exact motion sticks 13% of the period and
  // first-harmonic HB underestimates Z by ~14%.
  Oscillator osc(m1, Forces(LinearViscous{0.3}, CoulombFriction{1.0}), LinearSpring{k1},
                 HarmonicBase{0.246, 0.5 * wn, 0.0});
  const FirstHarmonic fh = solve_first_harmonic(osc);
  const SteadyState exact = steady_state(osc, accurate());
  REQUIRE(exact.stick_fraction > 0.05);
  std::vector<PeriodicSolution> hb;
  for (int H : {1, 3, 7, 15}) {
    MultiHarmonicOptions o;
    o.harmonics = H;
    o.friction = HbFriction::tanh;
    hb.push_back(solve_multi_harmonic(osc, o));
  }
  const double eps = hb.back().eps;
  for (const auto& s : hb) REQUIRE(s.eps == eps);  // the same regularisation at every H
  const SteadyState tanh = steady_state(osc, accurate(FrictionTreatment::tanh(eps)));
  std::ostringstream table;
  table << "Coulomb stick-slip, Omega = 0.5, eps = " << eps << " m/s; Z_time(tanh) = " << tanh.Z
        << " m, Z_time(exact stick-slip) = " << exact.Z << " m\n  H   Z_HB [m]      |Z_HB - Z_tanh|/Z   |Z_HB - Z_exact|/Z\n"
        << "  FH  " << fh.Z << "   " << std::abs(fh.Z - tanh.Z) / tanh.Z << "   " << std::abs(fh.Z - exact.Z) / exact.Z << "\n";
  double previous = 1e300;
  for (const auto& s : hb) {
    const double err = std::abs(s.Z - tanh.Z) / tanh.Z;
    table << "  " << s.harmonics << "   " << s.Z << "   " << err << "   " << std::abs(s.Z - exact.Z) / exact.Z << "\n";
    CHECK(err < previous);
    previous = err;
    CHECK(std::abs(s.P_in - s.P_harvest - s.P_loss) < 1e-8 * s.P_in);
    CHECK(s.stable);
  }
  WARN(table.str());
  const double fh_error = std::abs(fh.Z - tanh.Z) / tanh.Z;
  CHECK(previous < fh_error / 30.0);
  CHECK(std::abs(hb.back().P_loss - tanh.P_loss) < 5e-3 * tanh.P_loss);
  CHECK(std::abs(hb.back().Z - exact.Z) < 0.3 * std::abs(fh.Z - exact.Z));
}

TEST_CASE("below the first-harmonic threshold, where the mass still slips, HB finds the motion") {
  // cubic + Coulomb at resonance, m w^2 Y = 1.24 N: above fs = 1 N (stick-slip) but below 4 fs / pi
  Oscillator osc(m1, Forces(CubicViscous{0.046}, CoulombFriction{1.0}), LinearSpring{k1},
                 HarmonicBase{0.0315085, wn, 0.0});
  REQUIRE_FALSE(solve_first_harmonic(osc).moving);
  MultiHarmonicOptions o;
  o.harmonics = 15;
  o.friction = HbFriction::tanh;
  const PeriodicSolution s = solve_multi_harmonic(osc, o);  // needs the eps homotopy from the zero guess
  const SteadyState t = steady_state(osc, accurate(FrictionTreatment::tanh(s.eps)));
  CHECK(s.Z > 0.0);
  CHECK(std::abs(s.Z - t.Z) < 0.15 * t.Z);
  WARN("below the first-harmonic threshold: HB (H = 15) Z = " << s.Z << " m, time integration (tanh, same eps) "
       << t.Z << " m");
}

TEST_CASE("cubic stiffness: HB converges fast to time integration as H grows") {
  Oscillator osc(m1, LinearViscous{1.0}, Forces(LinearSpring{k1}, CubicSpring{400.0}), HarmonicBase{0.1, 0.4 * wn, 0.0});
  const SteadyState t = steady_state(osc, accurate());
  const FirstHarmonic fh = solve_first_harmonic(osc);
  std::ostringstream table;
  table << "Duffing (k3 = 400 N/m^3), Omega = 0.4: Z_time = " << t.Z << " m\n  FH  " << fh.Z << "  "
        << std::abs(fh.Z - t.Z) / t.Z << "\n";
  double previous = 1e300;
  for (int H : {1, 3, 7, 15}) {
    MultiHarmonicOptions o;
    o.harmonics = H;
    const PeriodicSolution s = solve_multi_harmonic(osc, o);
    const double err = std::abs(s.Z - t.Z) / t.Z;
    table << "  " << H << "   " << s.Z << "  " << err << "\n";
    if (err > 1e-8) CHECK(err < previous);  // below 1e-8 the time integration's own error dominates
    previous = err;
  }
  WARN(table.str());
  CHECK(previous < 1e-7);
}

TEST_CASE("continuation follows a Duffing fold; middle branch unstable; turning points located") {
  auto osc = duffing(0.5 * wn);
  ContinuationOptions o;
  o.hb.harmonics = 5;
  const auto branch = continue_in_frequency(osc, 0.5 * wn, 2.0 * wn, o);
  REQUIRE(branch.front().w == Approx(0.5 * wn));
  REQUIRE(branch.back().w == Approx(2.0 * wn).epsilon(1e-12));
  const auto folds = turning_points(branch);
  REQUIRE(folds.size() == 2);
  const std::size_t f1 = folds[0], f2 = folds[1];
  const double w_up = branch[f1].w, w_down = branch[f2].w;
  CHECK(w_up > w_down);  // hardening: the upper fold is at the higher frequency
  // sign change of dw/ds around each fold, and the HB Jacobian singular there
  CHECK(branch[f1 - 1].dparam_ds > 0);
  CHECK(branch[f1 + 1].dparam_ds < 0);
  CHECK(branch[f2 - 1].dparam_ds < 0);
  CHECK(branch[f2 + 1].dparam_ds > 0);
  CHECK(jacobian_conditioning(osc, o.hb, branch[f1]) < 1e-7);
  CHECK(jacobian_conditioning(osc, o.hb, branch[f2]) < 1e-7);
  // three coexisting solutions at a frequency between the folds
  const double w_mid = 0.5 * (w_up + w_down);
  int crossings = 0;
  for (std::size_t i = 0; i + 1 < branch.size(); ++i)
    if ((branch[i].w - w_mid) * (branch[i + 1].w - w_mid) < 0) ++crossings;
  CHECK(crossings == 3);
  // stability: outer branches stable, middle unstable
  int unstable_outer = 0, stable_middle = 0;
  for (std::size_t i = 0; i < branch.size(); ++i) {
    if (i == f1 || i == f2) continue;
    REQUIRE(branch[i].stability_computed);
    if (i > f1 && i < f2) stable_middle += branch[i].stable;
    else unstable_outer += !branch[i].stable;
  }
  CHECK(f2 - f1 > 3);
  CHECK(stable_middle == 0);
  CHECK(unstable_outer == 0);
  WARN("Duffing fold (H = 5): " << branch.size() << " points, turning points at Omega = " << w_up / wn << " (Z = "
       << branch[f1].Z << " m) and " << w_down / wn << " (Z = " << branch[f2].Z << " m), "
       << f2 - f1 - 1 << " unstable points between them");
}

TEST_CASE("H = 1 continuation folds equal the first-harmonic fold equations") {
  // G(Z, w) = Z^2 [(k + 3/4 k3 Z^2 - m w^2)^2 + (c w)^2] - (m w^2 Y)^2 = 0 and dG/dZ = 0
  const double c = 0.5, k3 = 200.0, Y = 0.02;
  auto G = [&](double Z, double w) {
    const double a = k1 + 0.75 * k3 * Z * Z - m1 * w * w;
    return Z * Z * (a * a + c * c * w * w) - std::pow(m1 * w * w * Y, 2);
  };
  auto GZ = [&](double Z, double w) {
    const double a = k1 + 0.75 * k3 * Z * Z - m1 * w * w;
    return 2 * Z * (a * a + c * c * w * w) + Z * Z * 2 * a * 1.5 * k3 * Z;
  };
  ContinuationOptions o;
  o.hb.harmonics = 1;
  const auto branch = continue_in_frequency(duffing(0.5 * wn), 0.5 * wn, 2.0 * wn, o);
  const auto folds = turning_points(branch);
  REQUIRE(folds.size() == 2);
  for (std::size_t f : folds) {
    double Z = branch[f].Z, w = branch[f].w;
    for (int it = 0; it < 50; ++it) {  // 2-D Newton with difference derivatives
      const double hz = 1e-7 * Z, hw = 1e-7 * w;
      const double a = (G(Z + hz, w) - G(Z - hz, w)) / (2 * hz), b = (G(Z, w + hw) - G(Z, w - hw)) / (2 * hw);
      const double cz = (GZ(Z + hz, w) - GZ(Z - hz, w)) / (2 * hz), d = (GZ(Z, w + hw) - GZ(Z, w - hw)) / (2 * hw);
      const double g = G(Z, w), gz = GZ(Z, w), det = a * d - b * cz;
      Z -= (d * g - b * gz) / det;
      w -= (-cz * g + a * gz) / det;
    }
    CHECK(std::abs(branch[f].w - w) < 1e-8 * w);
    CHECK(std::abs(branch[f].Z - Z) < 1e-6 * Z);
  }
}

TEST_CASE("stability agrees with time integration between the Duffing folds") {
  ContinuationOptions o;
  o.hb.harmonics = 9;
  const auto branch = continue_in_frequency(duffing(0.5 * wn), 0.5 * wn, 2.0 * wn, o);
  const auto folds = turning_points(branch);
  REQUIRE(folds.size() == 2);
  const double w = 0.5 * (branch[folds[0]].w + branch[folds[1]].w);
  auto osc = duffing(w);
  // the three solutions at w, each from the nearest branch point on its segment
  auto at_w = [&](std::size_t lo, std::size_t hi) {
    std::size_t best = lo;
    for (std::size_t i = lo; i <= hi; ++i)
      if (std::abs(branch[i].w - w) < std::abs(branch[best].w - w)) best = i;
    return solve_multi_harmonic(osc, o.hb, branch[best]);
  };
  const PeriodicSolution lower = at_w(folds[1], branch.size() - 1);
  const PeriodicSolution middle = at_w(folds[0], folds[1]);
  const PeriodicSolution upper = at_w(0, folds[0]);
  REQUIRE(lower.Z < middle.Z);
  REQUIRE(middle.Z < upper.Z);
  CHECK(lower.stable);
  CHECK(upper.stable);
  CHECK_FALSE(middle.stable);
  CHECK(middle.max_floquet_multiplier > 1.01);

  // steady_state (started on the first-harmonic smallest root) settles on a stable orbit
  const SteadyState t = steady_state(osc, accurate());
  CHECK(std::abs(t.Z - lower.Z) < 1e-6 * lower.Z);
  CHECK(std::abs(t.Z - middle.Z) > 0.05 * middle.Z);

  // perturbed starts: the stable orbits attract, the unstable one repels
  const double T = 2 * pi / w;
  const int periods = 40;
  auto distance_after = [&](const PeriodicSolution& s, double perturbation) {
    const double z0 = s.displacement(0) * (1 + perturbation), v0 = s.velocity(0);
    IntegrationOptions io;
    io.rtol = 1e-10;
    const Trajectory tr = simulate(osc, {0.0, periods * T}, z0, v0, io);
    return std::hypot(tr.z.back() - s.displacement(0), (tr.v.back() - s.velocity(0)) / w);
  };
  const double d_upper = distance_after(upper, 1e-3), d_lower = distance_after(lower, 1e-3);
  const double d_middle = distance_after(middle, 1e-6);
  CHECK(d_upper < 1e-3 * 1e-3 * upper.Z);  // contracted by at least 1e3 (|mu| < 0.85 per period)
  CHECK(d_lower < 1e-3 * 1e-3 * lower.Z);
  // the unstable orbit repels at the rate its largest multiplier predicts
  const double d0_middle = 1e-6 * std::abs(middle.displacement(0));
  const double growth = std::pow(d_middle / d0_middle, 1.0 / periods);
  CHECK(d_middle > 100 * d0_middle);
  CHECK(std::abs(growth - middle.max_floquet_multiplier) < 0.03 * middle.max_floquet_multiplier);
  WARN("Duffing at Omega = " << w / wn << ": Z = " << lower.Z << " (max|mu| = " << lower.max_floquet_multiplier
       << "), " << middle.Z << " (" << middle.max_floquet_multiplier << "), " << upper.Z << " ("
       << upper.max_floquet_multiplier << "); steady_state Z = " << t.Z << "; distance after " << periods
       << " periods from perturbed starts: " << d_lower << ", " << d_middle << ", " << d_upper
       << " m; growth per period on the middle orbit " << growth);
}

TEST_CASE("continuation in Y follows a fold of the level curve; sweeps equal single solves") {
  // above the linear resonance a hardening oscillator jumps up as Y grows
  auto osc = duffing(1.3 * wn);
  ContinuationOptions o;
  o.hb.harmonics = 3;
  const auto branch = continue_in_amplitude(osc, 0.005, 0.1, o);
  REQUIRE(branch.back().Y == Approx(0.1).epsilon(1e-12));
  const auto folds = turning_points(branch);
  REQUIRE(folds.size() == 2);
  CHECK(branch[folds[0]].Y > branch[folds[1]].Y);
  for (std::size_t i = folds[0] + 1; i < folds[1]; ++i) CHECK_FALSE(branch[i].stable);

  // a level curve with Coulomb friction through the break-out threshold (m w^2 Y = 4 fs / pi
  // at Y = 0.032 m): the regularised branch is smooth there, Z grows with Y, all stable
  Oscillator coulomb(m1, Forces(LinearViscous{1.347}, CoulombFriction{1.0}), LinearSpring{k1},
                     HarmonicBase{0.246, wn, 0.0});
  ContinuationOptions co;
  co.hb.harmonics = 3;
  co.hb.friction = HbFriction::tanh;
  const auto level = continue_in_amplitude(coulomb, 0.01, 0.246, co);
  CHECK(turning_points(level).empty());
  for (std::size_t i = 1; i < level.size(); ++i) {
    CHECK(level[i].Y > level[i - 1].Y);
    CHECK(level[i].Z > level[i - 1].Z);
    CHECK(level[i].stable);
  }
  const SteadyState top = steady_state(coulomb, accurate());
  CHECK(std::abs(level.back().Z - top.Z) < 1e-2 * top.Z);
  WARN("Coulomb level curve (H = 3): " << level.size() << " points, Z(Y = 0.246 m) = " << level.back().Z
       << " m, exact stick-slip time integration " << top.Z << " m");

  // natural-parameter sweep on a single-valued response equals independent solves
  Oscillator cubic(m1, Forces(LinearViscous{0.3}, CoulombFriction{0.5}), LinearSpring{k1}, HarmonicBase{0.1, wn, 0.0});
  MultiHarmonicOptions ho;
  ho.harmonics = 5;
  const std::vector<double> ws = {0.6 * wn, 0.8 * wn, 1.0 * wn, 1.4 * wn};
  const auto sweep = sweep_frequency(cubic, ws, ho);
  REQUIRE(sweep.size() == ws.size());
  for (std::size_t i = 0; i < ws.size(); ++i) {
    auto single = cubic;
    single.excitation.w = ws[i];
    const PeriodicSolution s = solve_multi_harmonic(single, ho);
    CHECK(sweep[i].w == ws[i]);
    CHECK(std::abs(sweep[i].Z - s.Z) < 1e-8 * s.Z);
  }
}

TEST_CASE("bad input throws, naming the parameter; non-convergence says where and what to try") {
  auto osc = duffing(1.2 * wn);
  auto message = [&](auto f) {
    try {
      f();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  MultiHarmonicOptions o;
  o.harmonics = 0;
  CHECK_THAT(message([&] { solve_multi_harmonic(osc, o); }), Catch::Contains("harmonics"));
  o = {};
  o.tolerance = 0.0;
  CHECK_THAT(message([&] { solve_multi_harmonic(osc, o); }), Catch::Contains("tolerance"));
  o = {};
  o.time_samples = 8;
  CHECK_THAT(message([&] { solve_multi_harmonic(osc, o); }), Catch::Contains("time_samples"));
  o = {};
  o.max_iterations = 0;
  CHECK_THAT(message([&] { solve_multi_harmonic(osc, o); }), Catch::Contains("max_iterations"));
  o = {};
  o.eps = -1.0;
  CHECK_THAT(message([&] { solve_multi_harmonic(osc, o); }), Catch::Contains("eps"));
  o = {};
  CHECK_THAT(message([&] { solve_multi_harmonic(osc, o, Eigen::VectorXd::Zero(4)); }), Catch::Contains("guess"));
  ContinuationOptions c;
  c.max_step = 1e-3;
  CHECK_THAT(message([&] { continue_in_frequency(osc, wn, 2 * wn, c); }), Catch::Contains("max_step"));
  c = {};
  CHECK_THAT(message([&] { continue_in_frequency(osc, -1.0, 2 * wn, c); }), Catch::Contains("omega"));
  CHECK_THAT(message([&] { continue_in_amplitude(osc, 0.01, 0.01, c); }), Catch::Contains("Y_start"));

  // a far-off guess and one iteration cannot converge: the error says where and what to try
  o = {};
  o.max_iterations = 1;
  Eigen::VectorXd wild = Eigen::VectorXd::Zero(11);
  wild[1] = 3.0;
  const std::string m = message([&] { solve_multi_harmonic(osc, o, wild); });
  CHECK_THAT(m, Catch::Contains("did not converge"));
  CHECK_THAT(m, Catch::Contains("omega = "));
  CHECK_THAT(m, Catch::Contains("Y = "));
  CHECK_THAT(m, Catch::Contains("after 1 Newton iterations"));
  CHECK_THAT(m, Catch::Contains("relative residual"));
  CHECK_THAT(m, Catch::Contains("Try"));
  CHECK_THROWS_AS(solve_multi_harmonic(osc, o, wild), HarmonicBalanceError);
}
