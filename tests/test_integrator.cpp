// Time integrators (Dormand-Prince and CVODE, the automatic choice between them) and
// the Floquet stability of time-integration steady states.
#include <catch2/catch.hpp>

#include <nlharvest/simulate.hpp>

#include <cmath>
#include <complex>
#include <vector>

using namespace nlh;

namespace {
constexpr double m1 = 1.0, wn = 2.0 * pi, k1 = m1 * wn * wn;

/// y'' = -y with y(0) = 0, y'(0) = 1; roots watch y (both directions).
struct HarmonicProblem {
  void rhs(double, const double* y, double* yd) const { yd[0] = y[1], yd[1] = -y[0]; }
  void roots(double, const double* y, double* g) const { g[0] = y[0]; }
};

/// HarmonicProblem with a running integral q = int y^2 dt (q never enters the right-hand side).
struct HarmonicWithIntegral {
  void rhs(double, const double* y, double* yd) const { yd[0] = y[1], yd[1] = -y[0], yd[2] = y[0] * y[0]; }
  void roots(double, const double*, double*) const {}
};

SteadyStateOptions with_stepper(Stepper stepper, FrictionTreatment friction = FrictionTreatment::exact_stick_slip()) {
  SteadyStateOptions o;
  o.integration.stepper = stepper;
  o.integration.friction = friction;
  o.integration.rtol = 1e-10;
  o.settle_tol = 1e-10;
  return o;
}
}  // namespace

TEST_CASE("Dormand-Prince: step ends, dense output and located roots match the exact harmonic oscillator") {
  HarmonicProblem p;
  const double atol[2] = {1e-12, 1e-12};
  Dopri5<HarmonicProblem, 2> stepper(p, 1e-11, atol);
  const int directions[1] = {0};
  stepper.set_roots(1, directions);
  const double y0[2] = {0.0, 1.0};
  stepper.reinit(0.0, y0);
  double worst = 0.0, t = 0.0, y[2];
  int roots = 0;
  for (int i = 1; i <= 400; ++i) {  // output points between step ends exercise the dense output
    const double tout = 0.05 * i;
    while (true) {
      const bool root = stepper.advance(tout, t, y);
      worst = std::max({worst, std::abs(y[0] - std::sin(t)), std::abs(y[1] - std::cos(t))});
      if (!root) break;
      ++roots;
      CHECK(std::abs(t - roots * pi) < 1e-9);  // y = sin t crosses zero at k pi
    }
    CHECK(t == tout);
  }
  CHECK(roots == 6);  // k pi < 20 for k = 1..6
  CHECK(worst < 1e-8);
  WARN("Dormand-Prince, rtol 1e-11 over 20 s: worst error " << worst << " with " << stepper.steps() << " steps");
}

TEST_CASE("Dormand-Prince: a quadrature left out of the stage states gives the same integral as a carried state") {
  HarmonicWithIntegral p;
  const double atol[3] = {1e-12, 1e-12, 1e-12};
  Dopri5<HarmonicWithIntegral, 3> carried(p, 1e-11, atol);
  Dopri5<HarmonicWithIntegral, 3, 2, 3> quadrature(p, 1e-11, atol);
  const double y0[3] = {0.0, 1.0, 0.0};
  carried.reinit(0.0, y0);
  quadrature.reinit(0.0, y0);
  double t = 0.0, a[3], b[3], worst = 0.0;
  for (int i = 1; i <= 200; ++i) {  // output points between step ends: the quadrature's dense output too
    const double tout = 0.1 * i;
    carried.advance(tout, t, a);
    quadrature.advance(tout, t, b);
    for (int k = 0; k < 3; ++k) CHECK(a[k] == b[k]);  // the same arithmetic on every component read
    worst = std::max(worst, std::abs(b[2] - (0.5 * t - 0.25 * std::sin(2 * t))));  // int sin^2
  }
  CHECK(quadrature.steps() == carried.steps());
  CHECK(worst < 1e-8);
}

TEST_CASE("Dormand-Prince and CVODE give the same steady states on the six paper-type models") {
  const double Y = 0.246;
  for (double Omega : {0.5, 1.0, 1.7}) {
    const HarmonicBase base{Y, Omega * wn, 0.0};
    const Oscillator lin(m1, LinearViscous{1.55}, LinearSpring{k1}, base);
    const Oscillator cub(m1, CubicViscous{0.052}, LinearSpring{k1}, base);
    const Oscillator lc(m1, Forces(LinearViscous{1.347}, CoulombFriction{1.0}), LinearSpring{k1}, base);
    const Oscillator pc(m1, Forces(LinearViscous{0.77, Power::lost}, CubicViscous{0.0195}, CoulombFriction{1.0}),
                        LinearSpring{k1}, base);
    auto compare = [](const auto& osc, FrictionTreatment f) {
      const SteadyState a = steady_state(osc, with_stepper(Stepper::explicit_rk, f));
      const SteadyState b = steady_state(osc, with_stepper(Stepper::cvode, f));
      CHECK(a.integrator == "dopri5");
      CHECK(b.integrator == "cvode-bdf");
      CHECK(std::abs(a.Z - b.Z) <= 1e-7 * b.Z);
      CHECK(std::abs(a.P_harvest - b.P_harvest) <= 1e-6 * std::abs(b.P_harvest));
      CHECK(std::abs(a.stick_fraction - b.stick_fraction) <= 1e-6);
      CHECK(a.energy_imbalance < 1e-6);
    };
    compare(lin, FrictionTreatment::exact_stick_slip());
    compare(cub, FrictionTreatment::exact_stick_slip());
    compare(lc, FrictionTreatment::exact_stick_slip());
    compare(pc, FrictionTreatment::exact_stick_slip());
    compare(lc, FrictionTreatment::tanh(1e-2));
  }
}

TEST_CASE("simulate: Dormand-Prince and CVODE agree on a stick-slip record; automatic picks Dormand-Prince") {
  std::vector<double> t, a;
  for (int i = 0; i <= 2000; ++i) {  // 10 s at 200 Hz
    t.push_back(i / 200.0);
    a.push_back(3.0 * std::sin(2 * pi * 0.7 * t.back()) + 2.0 * std::sin(2 * pi * 1.3 * t.back() + 0.4));
  }
  const Oscillator osc(m1, Forces(LinearViscous{1.347}, CoulombFriction{1.0}), LinearSpring{k1},
                       SampledBaseAcceleration{SampledSignal(t, a)});
  IntegrationOptions o;
  o.rtol = 1e-10;
  o.z_scale = 0.05;
  o.v_scale = 0.2;
  const Trajectory automatic = simulate(osc, t, 0.0, 0.0, o);
  o.stepper = Stepper::cvode;
  const Trajectory cvode = simulate(osc, t, 0.0, 0.0, o);
  CHECK(automatic.integrator == "dopri5");
  CHECK(cvode.integrator == "cvode-bdf");
  double worst = 0.0, stuck_samples = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    worst = std::max(worst, std::abs(automatic.z[i] - cvode.z[i]));
    stuck_samples += cvode.v[i] == 0.0;
  }
  CHECK(stuck_samples > 10);  // the record does stick
  CHECK(worst < 1e-6 * o.z_scale);
  WARN("stick-slip record: largest |z_dopri5 - z_cvode| = " << worst << " m");
}

TEST_CASE("a model whose friction is off starts a force pulse from rest as the model without friction does") {
  // at rest under exactly no force, with every stick limit 0: no stick band to hold the mass
  std::vector<double> t, f;
  for (int i = 0; i <= 4000; ++i) {   // 0.4 s at 10 kHz, a 2 ms pulse at 0.2 s
    t.push_back(i / 10000.0);
    const double s = (t.back() - 0.2) / 0.002;
    f.push_back(s > 0 && s < 1 ? 500.0 * (1 - std::cos(2 * pi * s)) : 0.0);
  }
  const SampledForce pulse{SampledSignal(t, f)};
  const Oscillator off(m1, Forces(LinearViscous{0.5}, CoulombFriction{0.0}), LinearSpring{k1}, pulse);
  const Oscillator none(m1, LinearViscous{0.5}, LinearSpring{k1}, pulse);
  IntegrationOptions o;
  o.rtol = 1e-9;
  o.z_scale = 0.1;
  o.v_scale = 1.0;
  const Trajectory with_law = simulate(off, t, 0.0, 0.0, o), without = simulate(none, t, 0.0, 0.0, o);
  double peak = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    peak = std::max(peak, std::abs(without.z[i]));
    worst = std::max(worst, std::abs(with_law.z[i] - without.z[i]));
  }
  CHECK(peak > 0.1);          // the impulse of 1 N s moves the 1 kg mass at about 1 m/s
  CHECK(worst < 1e-6 * peak);
}

TEST_CASE("automatic choice: CVODE BDF for pre-sliding states and for nearly-stuck small-eps tanh") {
  const HarmonicBase base{0.05, 0.7 * wn, 0.0};
  SECTION("a law with live internal states integrates with BDF from the start") {
    const Oscillator osc(m1, Forces(LinearViscous{0.2}, DahlFriction{0.5, 2e-3}), LinearSpring{k1}, base);
    std::vector<double> times;
    for (int i = 0; i <= 100; ++i) times.push_back(0.01 * i);
    CHECK(simulate(osc, times, 0.0, 0.0).integrator == "cvode-bdf");
  }
  SECTION("a stiff smooth law (overdamped, c / M = 1e4 1/s): the stiffness test hands over, same answer") {
    const Oscillator osc(m1, LinearViscous{1e4}, LinearSpring{k1}, base);
    std::vector<double> times;
    for (int i = 0; i <= 100; ++i) times.push_back(0.05 * i);
    IntegrationOptions o;
    o.z_scale = 1e-6;
    const Trajectory a = simulate(osc, times, 0.0, 0.0, o);
    o.stepper = Stepper::cvode;
    const Trajectory b = simulate(osc, times, 0.0, 0.0, o);
    CHECK(a.integrator == "dopri5+cvode-bdf");
    TimeIntegrator<std::decay_t<decltype(osc)>> integrator(osc, IntegrationOptions{[] {
      IntegrationOptions q;
      q.z_scale = 1e-6;
      return q;
    }()});
    integrator.reset(0.0, 0.0, 0.0);
    integrator.advance_to(times.back());
    CHECK(integrator.hand_overs() == 1);
    CHECK(integrator.hand_backs() == 0);   // BDF's steps are far longer: it keeps the job
    double z_max = 0.0, worst = 0.0;
    for (std::size_t i = 0; i < times.size(); ++i)
      z_max = std::max(z_max, std::abs(b.z[i])), worst = std::max(worst, std::abs(a.z[i] - b.z[i]));
    CHECK(worst < 1e-6 * z_max);  // both are within 1e-7 z_max of an rtol-1e-12 reference
  }
  SECTION("tanh with eps 1e-5 while sticking: BDF by the regularisation rule, same answer") {
    const Oscillator osc(m1, Forces(LinearViscous{0.3}, CoulombFriction{0.8}), LinearSpring{k1}, base);
    SteadyStateOptions o = with_stepper(Stepper::automatic, FrictionTreatment::tanh(1e-5));
    o.integration.rtol = 1e-8;
    o.settle_tol = 1e-8;
    const SteadyState a = steady_state(osc, o);
    o.integration.stepper = Stepper::cvode;
    const SteadyState b = steady_state(osc, o);
    WARN("tanh eps 1e-5: " << a.integrator << " " << a.rhs_evaluations << " rhs evaluations, CVODE alone " << b.rhs_evaluations);
    CHECK(a.integrator == "cvode-bdf");  // lambda T = 0.8 / 1e-5 x 1.43 s = 1.1e5 > 1.65e4: BDF from the start
    CHECK(std::abs(a.Z - b.Z) <= 1e-5 * b.Z);
  }
}

TEST_CASE("Floquet multipliers of a linear oscillator equal exp((-zeta wn +- i wd) T)") {
  for (double zeta : {0.02, 0.1, 0.3}) {
    const double w = 1.3 * wn, T = 2 * pi / w, wd = wn * std::sqrt(1 - zeta * zeta);
    const Oscillator osc(m1, LinearViscous{2 * zeta * wn * m1}, LinearSpring{k1}, HarmonicBase{0.1, w, 0.0});
    const SteadyState s = steady_state(osc, with_stepper(Stepper::automatic));
    REQUIRE(s.stability_computed);
    REQUIRE(s.floquet_multipliers.size() == 2);
    const std::complex<double> exact = std::exp(std::complex<double>(-zeta * wn, wd) * T);
    for (const auto& mu : s.floquet_multipliers) {
      const std::complex<double> nearest = std::abs(mu - exact) < std::abs(mu - std::conj(exact)) ? exact
                                                                                                  : std::conj(exact);
      CHECK(std::abs(mu - nearest) < 1e-6);
    }
    CHECK(s.floquet_max == Approx(std::exp(-zeta * wn * T)).epsilon(1e-6));
    CHECK(s.stable);
  }
}

TEST_CASE("bistable harvester: steady_state returns the stable cross-well orbit, not the saddle orbit") {
  // m 1 kg, k -10 N/m, k3 10 N/m^3, c1 0.5 N s/m, Coulomb 0.2 N, w 4 rad/s, Y 0.5 m.
  const Oscillator osc(1.0, Forces(LinearViscous{0.5}, CoulombFriction{0.2}), Forces(LinearSpring{-10}, CubicSpring{10}),
                       HarmonicBase{0.5, 4.0, 0.0});
  SteadyStateOptions o;
  const SteadyState attractor = steady_state(osc, o);
  CHECK(attractor.Z == Approx(2.072).margin(5e-4));
  CHECK(attractor.stable);
  CHECK(attractor.floquet_max < 1.0);
  o.start = SteadyStateOptions::Start::rest;
  CHECK(steady_state(osc, o).Z == Approx(attractor.Z).epsilon(1e-6));
  WARN("bistable: Z = " << attractor.Z << " m, max |mu| = " << attractor.floquet_max
                        << (attractor.restarted_without_shooting ? " (shooting had found an unstable orbit)" : ""));
}

TEST_CASE("Duffing through the fold: shooting finds the unstable middle orbit only when asked, flagged unstable") {
  // Hardening Duffing at Omega = 1.5: first-harmonic HB has three orbits, Z = 0.182, 1.733 (middle), 1.882.
  const double k3 = 20.0, c = 0.3, Y = 0.1, w = 1.5 * wn;
  const Oscillator osc(m1, LinearViscous{c}, Forces(LinearSpring{k1}, CubicSpring{k3}), HarmonicBase{Y, w, 0.0});
  auto start_on = [&](double Z) {  // the first-harmonic orbit of amplitude Z: z = Z sin(w t - lag)
    const double lag = std::atan2(c * w, k1 + 0.75 * k3 * Z * Z - m1 * w * w);
    SteadyStateOptions o;
    o.start = SteadyStateOptions::Start::given;
    o.z0 = Z * std::sin(-lag);
    o.v0 = Z * w * std::cos(-lag);
    return o;
  };
  SteadyStateOptions o = start_on(1.733);
  o.attractor_only = false;
  const SteadyState middle = steady_state(osc, o);
  CHECK(middle.Z == Approx(1.733).epsilon(0.04));
  CHECK(!middle.stable);
  CHECK(middle.floquet_max > 1.0);
  o = start_on(1.882);
  o.attractor_only = false;
  const SteadyState upper = steady_state(osc, o);
  CHECK(upper.Z == Approx(1.882).epsilon(0.04));
  CHECK(upper.Z > middle.Z * 1.02);
  CHECK(upper.stable);
  const SteadyState lower = steady_state(osc, start_on(0.182));
  CHECK(lower.Z == Approx(0.182).epsilon(0.04));
  CHECK(lower.stable);
  // By default an unstable orbit is no result: from the middle start the motion goes to an attractor.
  const SteadyState from_middle = steady_state(osc, start_on(1.733));
  CHECK(from_middle.stable);
  CHECK((std::abs(from_middle.Z - upper.Z) < 1e-6 * upper.Z || std::abs(from_middle.Z - lower.Z) < 1e-6 * lower.Z));
  WARN("Duffing fold: Z = " << lower.Z << ", " << middle.Z << " (max |mu| " << middle.floquet_max << "), " << upper.Z
                            << "; from the middle start by default: " << from_middle.Z);
}

namespace {
/// The period map's monodromy at the settled boundary of `osc` (exact stick-slip): from the
/// variational equations with their saltation matrices, and by central differences of whole
/// perturbed periods (each locating its own switches), for the test below to set side by side.
template <class Osc>
void monodromy_two_ways(const Osc& osc, double A_var[2][2], double A_fd[2][2]) {
  IntegrationOptions o;
  o.rtol = 1e-11;
  o.z_scale = 1e-1;
  o.v_scale = 1e-1 * osc.excitation.w;
  const double T = osc.excitation.period();
  TimeIntegrator<Osc> plain(osc, o);
  plain.set_reference_frequency(osc.excitation.w);
  plain.reset(0.0, 0.0, 0.0);
  const int settle = 60;
  const auto y = plain.advance_to(settle * T);
  auto period_map = [&](double z, double v, double* out) {
    plain.reset(settle * T, z, v);
    const auto& e = plain.advance_to((settle + 1) * T);
    out[0] = e[Z_], out[1] = e[V_];
  };
  const double h[2] = {1e-5, 1e-5 * osc.excitation.w};
  for (int j = 0; j < 2; ++j) {
    double p[2], m[2];
    period_map(y[Z_] + (j == 0 ? h[0] : 0.0), y[V_] + (j == 1 ? h[1] : 0.0), p);
    period_map(y[Z_] - (j == 0 ? h[0] : 0.0), y[V_] - (j == 1 ? h[1] : 0.0), m);
    for (int i = 0; i < 2; ++i) A_fd[i][j] = (p[i] - m[i]) / (2 * h[j]);
  }
  using Variational = TimeIntegrator<Osc, true>;
  Variational var(osc, o);
  var.set_reference_frequency(osc.excitation.w);
  typename Variational::State s{};
  s[Z_] = y[Z_], s[V_] = y[V_];
  s[Variational::VARIATIONAL] = 1.0;      // column 0: d/dz0
  s[Variational::VARIATIONAL + 3] = 1.0;  // column 1: d/dv0
  var.reset(settle * T, s);
  const auto& e = var.advance_to((settle + 1) * T);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) A_var[i][j] = e[std::size_t(Variational::VARIATIONAL + 2 * j + i)];
}
}  // namespace

TEST_CASE("variational monodromy with saltation matrices equals finite differences of stick-slip periods") {
  // Viscous + Coulomb: at Omega = 0.5 the mass sticks twice a period (saltation into the stick, zero
  // velocity row); at Omega = 1 with little friction it reverses without sticking (velocity row a+ / a-).
  struct Case { double Omega, fs; bool sticks; };
  for (const Case c : {Case{0.5, 1.0, true}, Case{1.0, 0.5, false}}) {
    const double w = c.Omega * wn;
    const Oscillator osc(m1, Forces(LinearViscous{0.8}, CoulombFriction{c.fs}), LinearSpring{k1},
                         HarmonicBase{0.2, w, 0.0});
    const SteadyState s = steady_state(osc);
    CHECK((s.stick_fraction > 0.05) == c.sticks);
    double A_var[2][2], A_fd[2][2];
    monodromy_two_ways(osc, A_var, A_fd);
    const double scale = std::abs(A_fd[0][0]) + std::abs(A_fd[1][1]) + std::abs(A_fd[0][1] * w) + std::abs(A_fd[1][0] / w);
    CHECK(std::abs(A_var[0][0] - A_fd[0][0]) < 1e-5 * scale);
    CHECK(std::abs(A_var[1][1] - A_fd[1][1]) < 1e-5 * scale);
    CHECK(std::abs(A_var[0][1] - A_fd[0][1]) * w < 1e-5 * scale);
    CHECK(std::abs(A_var[1][0] - A_fd[1][0]) / w < 1e-5 * scale);
    const double det = A_var[0][0] * A_var[1][1] - A_var[0][1] * A_var[1][0];
    // a stick collapses every perturbation onto one state: one multiplier is zero
    if (c.sticks) CHECK(std::abs(det) < 1e-9 * scale * scale);
    else CHECK(std::abs(det) > 1e-3 * scale * scale);
    CHECK(s.stability_computed);
    CHECK(s.stable);
    WARN("Omega " << c.Omega << ": stick fraction " << s.stick_fraction << ", max |mu| " << s.floquet_max
                  << ", monodromy (variational) " << A_var[0][0] << " " << A_var[0][1] << " / " << A_var[1][0] << " "
                  << A_var[1][1] << ", (differences) " << A_fd[0][0] << " " << A_fd[0][1] << " / " << A_fd[1][0]
                  << " " << A_fd[1][1]);
  }
}
