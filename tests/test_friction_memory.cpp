// Friction with memory (Dahl, LuGre, Maxwell-slip) and Bouc-Wen hysteresis: force laws with internal
// states, checked against known answers through time integration, steady state,
// the energy balance and identification.
#include <catch2/catch.hpp>

#include <nlharvest/harmonic_balance.hpp>

#include "support/identify_fixture.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

using namespace nlh;
using namespace nlh::test;

namespace {
static_assert(check_force_law<DahlFriction>());
static_assert(check_force_law<LuGreFriction>());
static_assert(check_force_law<MaxwellSlipFriction<>>());
static_assert(check_force_law<BoucWenHysteresis>());
static_assert(check_force_law<Switchable<DahlFriction>>());
static_assert(check_force_law<Switchable<MaxwellSlipFriction<3>>>());
static_assert(total_state_count_v<Forces<LinearViscous, DahlFriction, Forces<MaxwellSlipFriction<4>, LuGreFriction>>> ==
              6);
static_assert(state_count_v<LinearSpring> == 0 && state_count_v<CoulombFriction> == 0);

// Dahl under monotone motion in direction s from (z0, F0): the closed form.
double dahl_closed_form(double fc, double z_ps, double F0, double z0, double z, double s) {
  return fc * s * (1.0 - (1.0 - F0 * s / fc) * std::exp(-std::abs(z - z0) / z_ps));
}

constexpr double m1 = 1.0, wn = 2.0 * pi, k1 = m1 * wn * wn;

template <class Osc>
SteadyState settle(const Osc& osc, double rtol = 1e-10) {
  SteadyStateOptions o;
  o.integration.rtol = rtol;
  o.settle_tol = 1e-9;
  return steady_state(osc, o);
}

// Every analytic derivative of a law with states against central differences at (z, v, s).
template <class L>
void check_derivatives(const L& law, double z, double v, std::vector<double> s) {
  constexpr int n = state_count_v<L>;
  double d_dz[n], d_dv[n], d_ds[n * n], df[n];
  law.state_jacobian(z, v, s.data(), d_dz, d_dv, d_ds);
  law.dforce_ds(z, v, s.data(), df);
  auto rate = [&](double zz, double vv, const std::vector<double>& ss, int i) {
    double ds[n];
    law.state_derivative(zz, vv, ss.data(), ds);
    return ds[i];
  };
  const double hv = 1e-7 * std::abs(v), hz = 1e-9;
  for (int i = 0; i < n; ++i) {
    const double scale = std::abs(v) + 1e-12;
    CHECK(std::abs((rate(z + hz, v, s, i) - rate(z - hz, v, s, i)) / (2 * hz) - d_dz[i]) <= 1e-6 * scale / hz);
    CHECK(std::abs((rate(z, v + hv, s, i) - rate(z, v - hv, s, i)) / (2 * hv) - d_dv[i]) <= 1e-5);
    for (int j = 0; j < n; ++j) {
      auto sp = s, sm = s;
      const double hs = 1e-7 * std::abs(s[std::size_t(j)]);
      sp[std::size_t(j)] += hs;
      sm[std::size_t(j)] -= hs;
      CHECK(std::abs((rate(z, v, sp, i) - rate(z, v, sm, i)) / (2 * hs) - d_ds[i * n + j]) <= 1e-5 * scale / std::abs(s[std::size_t(j)]));
      if (i == 0) {
        const double fd = (law.force(z, v, sp.data()) - law.force(z, v, sm.data())) / (2 * hs);
        CHECK(std::abs(fd - df[j]) <= 1e-6 * std::abs(df[j]) + 1e-9);
      }
    }
  }
  const double fv = (law.force(z, v + hv, s.data()) - law.force(z, v - hv, s.data())) / (2 * hv);
  CHECK(std::abs(fv - law.dforce_dv(z, v, s.data())) <= 1e-5 * (std::abs(fv) + 1.0));
}
}  // namespace

TEST_CASE("laws with memory: analytic Jacobians equal finite differences") {
  const DahlFriction dahl{2.0, 1e-3};
  const LuGreFriction lugre{1.0, 0.5, 0.01, 2e-4, 30.0};
  const MaxwellSlipFriction<4> maxwell{3.0, 2e-3};
  for (double v : {0.013, -0.021}) {
    const double sg = v > 0 ? 1 : -1;
    check_derivatives(dahl, 0.1, v, {0.4e-3 * sg});
    check_derivatives(dahl, 0.1, v, {-0.4e-3 * sg});
    check_derivatives(lugre, 0.0, v, {1.1e-4 * sg});
    check_derivatives(maxwell, 0.0, v, {0.2e-3 * sg, -0.7e-3 * sg, 0.9e-3 * sg, 1.5e-3 * sg});
  }
}

TEST_CASE("Bouc-Wen: analytic Jacobians equal finite differences, for n = 1, 1.5 and 3, either unloading shape") {
  for (double n_excess : {0.0, 0.5, 2.0})
    for (double u : {0.3, 1.0, 2.5}) {
      INFO("n = " << 1 + n_excess << ", u = " << u);
      const BoucWenHysteresis bw{2.0, 1e-3, n_excess, u};
      for (double v : {0.013, -0.021})
        for (double r : {0.4e-3, -0.7e-3, 0.99e-3}) check_derivatives(bw, 0.1, v, {r});
    }
}

TEST_CASE("Bouc-Wen: a model refuses n <= 1, u <= 0 and z_y <= 0, naming the parameter") {
  auto build = [](const BoucWenHysteresis& bw) {
    return Oscillator(m1, Forces(LinearViscous{0.1}, bw), LinearSpring{k1}, HarmonicBase{0.01, wn, 0.0});
  };
  CHECK_NOTHROW(build(BoucWenHysteresis{1.0, 1e-3, 1e-9, 1e-9}));
  CHECK_THROWS_WITH(build(BoucWenHysteresis{1.0, 1e-3, 0.0, 1.0}), Catch::Contains("'bouc_wen_hysteresis.n_excess' must be > 0"));
  CHECK_THROWS_AS(build(BoucWenHysteresis{1.0, 1e-3, -0.5, 1.0}), InvalidParameter);
  CHECK_THROWS_WITH(build(BoucWenHysteresis{1.0, 1e-3, 1.0, 0.0}), Catch::Contains("'bouc_wen_hysteresis.u'"));
  CHECK_THROWS_WITH(build(BoucWenHysteresis{1.0, 0.0, 1.0, 1.0}), Catch::Contains("'bouc_wen_hysteresis.z_y'"));
  CHECK_THROWS_WITH(build(BoucWenHysteresis{-1.0, 1e-3, 1.0, 1.0}), Catch::Contains("'bouc_wen_hysteresis.fy' must be >= 0"));
}

TEST_CASE("Bouc-Wen with n = 1, u = 1 is Dahl friction, along a motion to round-off") {
  const double fc = 0.8, z_ps = 1.5e-3;
  const DahlFriction dahl{fc, z_ps};
  const BoucWenHysteresis bw{fc, z_ps, 0.0, 1.0};
  const StateStepper<DahlFriction> dahl_steps(dahl);
  const StateStepper<BoucWenHysteresis> bw_steps(bw);
  // two tones, so that the reversals stop at different points of the loop
  auto motion = [](double t) {
    return std::pair<double, double>{4e-3 * std::sin(3 * t) + 1e-3 * std::sin(11 * t),
                                     12e-3 * std::cos(3 * t) + 11e-3 * std::cos(11 * t)};
  };
  std::array<double, 1> sd{0.0}, sb{0.0}, Sd{1.0}, Sb{1.0};
  double worst = 0.0;
  for (int k = 0; k < 4000; ++k) {
    dahl_steps.step(motion, k * 1e-3, 1e-3, sd, Sd);
    bw_steps.step(motion, k * 1e-3, 1e-3, sb, Sb);
    const auto [z, v] = motion((k + 1) * 1e-3);
    worst = std::max(worst, std::abs(bw.force(z, v, sb.data()) - dahl.force(z, v, sd.data())));
    double dd[1], db[1];
    dahl.state_derivative(z, v, sb.data(), dd);
    bw.state_derivative(z, v, sb.data(), db);
    CHECK(db[0] == Approx(dd[0]).margin(1e-15));
  }
  CHECK(worst <= 1e-12 * fc);
  CHECK(bw.stored_energy(sb.data()) == Approx(dahl.stored_energy(sd.data())).epsilon(1e-10));
  CHECK(exact_force(bw, 0.0, -0.1) == exact_force(dahl, 0.0, -0.1));
}

TEST_CASE("Bouc-Wen with n = 2 follows its closed-form branches: tanh on loading, saturating at z_y; tan on unloading") {
  // n = 2 from r = 0: loading dr/dz = 1 - rho^2 gives rho = tanh(z / z_y); unloading from rho_1 at z_1,
  // dr/dz = 1 + u rho^2, gives atan(sqrt(u) rho) = atan(sqrt(u) rho_1) + sqrt(u) (z - z_1) / z_y
  const double fy = 1.2, z_y = 2e-3, u = 0.4, w = 2.0, Z = 5 * z_y;
  const BoucWenHysteresis bw{fy, z_y, 1.0, u};
  const StateStepper<BoucWenHysteresis> steps(bw);
  auto motion = [&](double t) { return std::pair<double, double>{Z * std::sin(w * t), Z * w * std::cos(w * t)}; };
  std::array<double, 1> s{0.0}, S{1.0};
  const int n = 20000;
  const double h = (pi / w) / n;  // loading to z = Z at t = pi / (2 w), then unloading to z = 0
  double worst_loading = 0.0, worst_unloading = 0.0;
  for (int k = 0; k < n; ++k) {
    steps.step(motion, k * h, h, s, S);
    const double z = motion((k + 1) * h).first, rho = s[0] / z_y;
    const double q = std::sqrt(u), theta1 = std::atan(q * std::tanh(Z / z_y));
    const double z_cross = Z - z_y * theta1 / q;  // where unloading brings r back to 0
    if (k < n / 2)
      worst_loading = std::max(worst_loading, std::abs(rho - std::tanh(z / z_y)));
    else if (z > z_cross)
      worst_unloading = std::max(worst_unloading, std::abs(rho - std::tan(theta1 + q * (z - Z) / z_y) / q));
    else  // loading the other way from r = 0
      worst_loading = std::max(worst_loading, std::abs(rho + std::tanh((z_cross - z) / z_y)));
    CHECK(std::abs(s[0]) <= z_y * (1 + 1e-12));
  }
  WARN("Bouc-Wen n = 2, u = 0.4 against its closed forms: worst |rho - tanh| " << worst_loading
       << " on loading, |rho - atan branch| " << worst_unloading << " on unloading");
  CHECK(worst_loading < 5e-8);  // SDIRK, order 2, on 10000 steps per branch
  CHECK(worst_unloading < 5e-8);
  // saturated on loading: the sliding state is the fixed point r = z_y, where the force is fy
  double r[1], dr[1];
  bw.sliding_state(0.0, 0.3, r);
  bw.state_derivative(0.0, 0.3, r, dr);
  CHECK(r[0] == z_y);
  CHECK(dr[0] == Approx(0.0).margin(1e-15));
  CHECK(exact_force(bw, 0.0, 0.3) == Approx(fy).epsilon(1e-14));
  CHECK(exact_force(bw, 0.0, -0.3) == Approx(-fy).epsilon(1e-14));
}

TEST_CASE("steady sliding: Dahl is Coulomb, LuGre the Stribeck curve, Maxwell-slip the total slide force") {
  const DahlFriction dahl{2.0, 1e-3};
  const LuGreFriction lugre{1.0, 0.5, 0.01, 2e-4, 30.0};
  const StribeckFriction stribeck{1.0, 0.5, 0.01};
  const MaxwellSlipFriction<4> maxwell{3.0, 2e-3};
  for (double v : {-0.05, -0.004, 0.002, 0.03}) {
    CHECK(exact_force(dahl, 0.0, v) == Approx(v > 0 ? 2.0 : -2.0).epsilon(1e-12));
    CHECK(exact_force(lugre, 0.0, v) == Approx(exact_force(stribeck, 0.0, v)).epsilon(1e-12));
    CHECK(exact_force(maxwell, 0.0, v) == Approx(v > 0 ? 3.0 : -3.0).epsilon(1e-12));
    // the sliding state is a fixed point of the state equation
    double s[4], ds[4];
    maxwell.sliding_state(0.0, v, s);
    maxwell.state_derivative(0.0, v, s, ds);
    for (double d : ds) CHECK(std::abs(d) <= 1e-12 * std::abs(v));
    lugre.sliding_state(0.0, v, s);
    lugre.state_derivative(0.0, v, s, ds);
    CHECK(std::abs(ds[0]) <= 1e-12 * std::abs(v));
  }
}

TEST_CASE("Dahl in time integration follows the closed form on every branch of its hysteresis loop") {
  const double fc = 0.5, z_ps = 2e-3, w = 1.2 * wn, Y = 6e-3;
  const DahlFriction dahl{fc, z_ps};
  Oscillator osc(m1, Forces(LinearViscous{0.2}, dahl), LinearSpring{k1}, HarmonicBase{Y, w, 0.0});
  IntegrationOptions o;
  o.rtol = 1e-10;
  TimeIntegrator<decltype(osc)> integrator(osc, o);
  integrator.set_reference_frequency(w);
  integrator.track_extrema(true);
  double z0 = 0.0, F0 = 0.0;  // the last reversal point (from rest at first)
  int reversals = 0;
  integrator.on_extremum = [&](double, double z) {
    z0 = z;
    F0 = dahl.force(z, 0.0, integrator.state().data() + LAW_STATES);
    ++reversals;
  };
  integrator.reset(0.0, 0.0, 0.0);
  double worst = 0.0, z_min = 0.0, z_max = 0.0;
  const double T = 2 * pi / w;
  for (int i = 1; i <= 4000; ++i) {
    const auto& y = integrator.advance_to(8 * T * i / 4000.0);
    if (y[V_] == 0.0) continue;
    const double F = dahl.force(y[Z_], y[V_], y.data() + LAW_STATES);
    const double exact = dahl_closed_form(fc, z_ps, F0, z0, y[Z_], y[V_] > 0 ? 1.0 : -1.0);
    worst = std::max(worst, std::abs(F - exact) / fc);
    if (i > 3000) z_min = std::min(z_min, y[Z_]), z_max = std::max(z_max, y[Z_]);
  }
  WARN("Dahl loop (Z = " << 0.5 * (z_max - z_min) << " m, z_ps = " << z_ps << " m, " << reversals
                         << " reversals): worst |F - closed form| / fc = " << worst);
  CHECK(reversals >= 14);
  CHECK(0.5 * (z_max - z_min) < 3 * z_ps);  // a small-amplitude (pre-sliding) cycle, not saturated sliding
  CHECK(worst < 1e-6);
}

TEST_CASE("Dahl describing function from its periodic states equals the closed-form loop") {
  // Symmetric loop under z = Z cos: top force a fc with a = tanh(Z / z_ps); the energy per
  // cycle is W = 2 fc (2 Z - (1 + a) z_ps (1 - exp(-2 Z / z_ps))) and c_eq = W / (pi w Z^2).
  const double fc = 1.5, z_ps = 1e-3, w = 3.0;
  double worst = 0.0;
  for (double Z : {1e-4, 1e-3, 1e-2}) {
    const double a = std::tanh(Z / z_ps);
    const double W = 2 * fc * (2 * Z - (1 + a) * z_ps * (1 - std::exp(-2 * Z / z_ps)));
    const Describing d = DahlFriction{fc, z_ps}.describing(Z, w);
    const double rel = std::abs(d.damping - W / (pi * w * Z * Z)) / (W / (pi * w * Z * Z));
    worst = std::max(worst, rel);
    CHECK(std::abs(d.offset) < 1e-9 * fc);
  }
  WARN("Dahl describing damping vs closed form, Z / z_ps = 0.1, 1, 10: worst relative error " << worst);
  CHECK(worst < 1e-4);
}

// The rate is half an order: at a reversal the velocity passes zero linearly, so the
// travel z_ps over which the friction force turns round takes a time ~ sqrt(z_ps / acceleration),
// and the amplitude error is of that order.
TEST_CASE("Dahl tends to Coulomb friction as the pre-sliding distance shrinks, at half order") {
  // Den Hartog's non-stop case (r = 1.8, F = 0.3 F0): exact stick-slip Coulomb is the limit.
  const double w = 1.8 * wn, Y = 0.1, F = 0.3 * m1 * w * w * Y;
  const SteadyState coulomb = settle(Oscillator(m1, CoulombFriction{F}, LinearSpring{k1}, HarmonicBase{Y, w, 0.0}));
  std::vector<double> errors;
  for (double ratio : {1e-2, 1e-3, 1e-4}) {
    const Oscillator osc(m1, DahlFriction{F, ratio * coulomb.Z}, LinearSpring{k1}, HarmonicBase{Y, w, 0.0});
    // rtol 1e-10: at 1e-9 the stiffest orbits (z_ps / Z <= 1e-3) settle only to ~1e-6 of Z
    // (the stopped-falling rule), and that non-periodicity shows in the energy balance
    const SteadyState s = settle(osc, 1e-10);
    errors.push_back(std::abs(s.Z - coulomb.Z) / coulomb.Z);
    CHECK(s.energy_imbalance < 1e-6);
  }
  const double rate1 = std::log10(errors[0] / errors[1]), rate2 = std::log10(errors[1] / errors[2]);
  WARN("Dahl -> Coulomb, z_ps / Z = 1e-2, 1e-3, 1e-4: relative error in Z " << errors[0] << ", " << errors[1] << ", "
                                                                           << errors[2] << "; decades per decade "
                                                                           << rate1 << ", " << rate2);
  CHECK(rate1 > 0.4);
  CHECK(rate1 < 0.6);
  CHECK(rate2 > 0.4);
  CHECK(rate2 < 0.6);
  CHECK(errors[2] < 1e-2);
}

TEST_CASE("LuGre tends to Stribeck friction (with exact stick-slip) as the bristle deflection shrinks") {
  const double w = 1.8 * wn, Y = 0.1, F0 = m1 * w * w * Y;
  const StribeckFriction stribeck{0.2 * F0, 0.1 * F0, 0.05};
  const SteadyState limit =
      settle(Oscillator(m1, Forces(LinearViscous{0.5}, stribeck), LinearSpring{k1}, HarmonicBase{Y, w, 0.0}));
  INFO("Stribeck limit: Z = " << limit.Z << " m, stick fraction " << limit.stick_fraction);
  std::vector<double> errors;
  for (double ratio : {1e-2, 1e-3, 1e-4}) {
    const LuGreFriction lugre{stribeck.fc, stribeck.fs_excess, stribeck.vs, ratio * limit.Z, 0.0};
    const Oscillator osc(m1, Forces(LinearViscous{0.5}, lugre), LinearSpring{k1}, HarmonicBase{Y, w, 0.0});
    const SteadyState s = settle(osc, 1e-9);
    errors.push_back(std::abs(s.Z - limit.Z) / limit.Z);
    CHECK(s.energy_imbalance < 1e-6);
  }
  const double rate1 = std::log10(errors[0] / errors[1]), rate2 = std::log10(errors[1] / errors[2]);
  WARN("LuGre -> Stribeck, z_ps / Z = 1e-2, 1e-3, 1e-4: relative error in Z " << errors[0] << ", " << errors[1]
                                                                             << ", " << errors[2]
                                                                             << "; decades per decade " << rate1
                                                                             << ", " << rate2);
  CHECK(rate1 > 0.3);
  CHECK(rate2 > 0.3);
  CHECK(errors[2] < 1e-2);
}

TEST_CASE("LuGre on a slow force ramp sticks (pre-slides), breaks away at the static level and drops to Coulomb") {
  const double fc = 1.0, fs_excess = 0.5, fs = fc + fs_excess, z_ps = 1e-5, M = 1.0, rate = 0.1;  // N/s
  LuGreFriction lugre{fc, fs_excess, 1e-3, z_ps, 0.0};
  lugre.sigma1 = std::sqrt(lugre.sigma0() * M);  // bristle damping ratio 1/2
  const double t_end = 20.0;
  const Oscillator osc(M, Forces(lugre), LinearSpring{0.0}, SampledForce{SampledSignal({0.0, t_end}, {0.0, rate * t_end})});
  IntegrationOptions o;
  o.rtol = 1e-8;
  o.z_scale = z_ps;
  o.v_scale = 1e-3;
  TimeIntegrator<decltype(osc)> integrator(osc, o);
  integrator.reset(0.0, 0.0, 0.0);
  double peak = 0.0, breakaway_force = -1.0, friction = 0.0, v = 0.0;
  for (int i = 1; i <= 2000; ++i) {
    const double t = t_end * i / 2000.0;
    const auto& y = integrator.advance_to(t);
    v = y[V_];
    friction = lugre.force(y[Z_], v, y.data() + LAW_STATES);
    peak = std::max(peak, friction);
    if (rate * t <= 0.5 * fs) {  // sticking: the motion is the bristle deflection, below z_ps
      CHECK(std::abs(y[Z_]) <= z_ps);
      CHECK(std::abs(v) < 1e-2 * lugre.vs);
    }
    if (breakaway_force < 0 && v > lugre.vs) breakaway_force = rate * t;
  }
  WARN("LuGre ramp: breakaway at applied force " << breakaway_force << " N (static level " << fs << " N), peak friction "
                                                  << peak << " N, friction at v = " << v << " m/s: " << friction << " N");
  CHECK(breakaway_force > 0.95 * fs);
  CHECK(breakaway_force < 1.05 * fs);
  CHECK(peak > 0.95 * fs);
  CHECK(peak < 1.01 * fs);
  CHECK(v > 100 * lugre.vs);
  CHECK(std::abs(friction - fc) < 1e-3 * fc);  // the Stribeck drop: sliding friction is back at fc
}

TEST_CASE("multi-harmonic HB stability carries the law states: its Floquet multipliers are time integration's") {
  // Dahl pre-sliding (5 mm) on a response of a few cm: the friction force is the state's alone, so
  // without the state rows the monodromy would be the bare linear oscillator's
  const double c = 0.5, w = 0.8 * wn;
  const Oscillator osc(m1, Forces(LinearViscous{c, Power::harvested}, DahlFriction{0.5, 0.005}), LinearSpring{k1},
                       HarmonicBase{0.05, w, 0.0});
  const SteadyState exact = settle(osc, 1e-10);
  MultiHarmonicOptions o;
  o.harmonics = 15;
  const PeriodicSolution hb = solve_multi_harmonic(osc, o);
  REQUIRE(exact.stability_computed);
  REQUIRE(hb.stability_computed);
  REQUIRE(exact.floquet_multipliers.size() == 3);
  auto by_modulus = exact.floquet_multipliers;
  std::sort(by_modulus.begin(), by_modulus.end(), [](auto a, auto b) { return std::abs(a) > std::abs(b); });
  const double bare = std::exp(-c / (2 * m1) * 2 * pi / w);   // |mu| of the linear oscillator alone
  WARN("Floquet multipliers, Dahl oscillator: time integration " << by_modulus[0] << ", " << by_modulus[1] << ", "
       << by_modulus[2] << "; multi-harmonic HB (H = 15) " << hb.floquet_multipliers[0] << ", "
       << hb.floquet_multipliers[1] << "; linear oscillator alone |mu| = " << bare);
  CHECK(hb.stable);
  CHECK(exact.stable);
  for (int k = 0; k < 2; ++k) CHECK(std::abs(hb.floquet_multipliers[std::size_t(k)] - by_modulus[std::size_t(k)]) < 1e-2 * exact.floquet_max);
  CHECK(std::abs(hb.max_floquet_multiplier - bare) > 0.05 * bare);   // the states do change the stability
}

TEST_CASE("energy balance with internal states closes to 1e-6; dissipation never decreases") {
  // Every law with memory, and exact stick-slip Coulomb friction in the same oscillator.
  const double w = 0.8 * wn, Y = 0.04;
  const Oscillator osc(m1,
                       Forces(LinearViscous{0.3}, CoulombFriction{0.2}, DahlFriction{0.3, 1e-3},
                              LuGreFriction{0.2, 0.1, 0.01, 5e-4, 0.0}, MaxwellSlipFriction<4>{0.3, 2e-3}),
                       LinearSpring{k1}, HarmonicBase{Y, w, 0.0});
  IntegrationOptions o;
  o.rtol = 1e-10;
  TimeIntegrator<decltype(osc)> integrator(osc, o);
  integrator.set_reference_frequency(w);
  integrator.reset(0.0, 0.0, 0.0);
  const double T = 2 * pi / w;
  double dissipated = 0.0, worst_drop = 0.0, worst_imbalance = 0.0, worst_spring = 0.0, e_in = 0.0;
  for (int i = 1; i <= 1200; ++i) {
    const auto& y = integrator.advance_to(6 * T * i / 1200.0);
    const auto held = integrator.state_energy();  // bristle energy: all these laws are losses
    CHECK(held[0] == 0.0);
    CHECK(held[2] == 0.0);
    const double now = y[E_LOST] - held[1];  // dissipated = int f v dt - change of the stored bristle energy
    worst_drop = std::max(worst_drop, dissipated - now);
    dissipated = now;
    // independent pieces: kinetic and spring energy from the state, the rest integrated with the motion
    const double kinetic = 0.5 * m1 * y[V_] * y[V_], spring = 0.5 * k1 * y[Z_] * y[Z_];
    e_in = std::max(e_in, std::abs(y[E_IN]));
    worst_spring = std::max(worst_spring, std::abs(y[E_STORED] - spring));
    const double balance = y[E_IN] - kinetic - y[E_HARVESTED] - dissipated - held[1] - spring;
    worst_imbalance = std::max(worst_imbalance, std::abs(balance));
  }
  worst_imbalance /= e_in;  // of the energy put in over the run
  CHECK(worst_spring <= 1e-8 * e_in);  // the integrated spring energy is 1/2 k z^2
  WARN("energy balance with Dahl, LuGre, Maxwell-slip and Coulomb over 6 periods from rest: worst |imbalance| / E_in = "
       << worst_imbalance << ", largest fall of the dissipated energy " << worst_drop << " J (of " << dissipated
       << " J); " << integrator.switches() << " stick-slip switches, stuck " << integrator.stuck_time() << " s");
  CHECK(worst_imbalance < 1e-6);
  CHECK(worst_drop <= 1e-9 * dissipated);
  CHECK(integrator.stuck_time() > 0.0);  // exact stick-slip of the Coulomb law took part
  const SteadyState s = settle(osc, 1e-9);
  WARN("its steady state: Z = " << s.Z << " m, P_loss = " << s.P_loss << " W, energy imbalance " << s.energy_imbalance
                                << ", stick fraction " << s.stick_fraction << ", " << s.periods << " periods");
  CHECK(s.energy_imbalance < 1e-6);
}

TEST_CASE("a switched-off law with memory exerts no force and holds its states at rest") {
  const double w = 1.1 * wn;
  const DahlFriction dahl{0.4, 1e-3};
  Switchable<DahlFriction> off, on;
  off.law = on.law = dahl;
  off.active = false;
  const std::vector<double> times{0.0, 0.3, 0.7, 1.3, 2.0};
  auto run = [&](const auto& damping) {
    const Oscillator osc(m1, damping, LinearSpring{k1}, HarmonicBase{0.01, w, 0.0});
    return simulate(osc, times, 0.0, 0.0);
  };
  const Trajectory none = run(LinearViscous{0.5}), absent = run(Forces(LinearViscous{0.5}, off));
  const Trajectory plain = run(Forces(LinearViscous{0.5}, dahl)), present = run(Forces(LinearViscous{0.5}, on));
  for (std::size_t i = 0; i < times.size(); ++i) {
    // the same motion to the integrator's tolerance (held states change CVODE's error norm, not the physics)
    CHECK(std::abs(absent.z[i] - none.z[i]) <= 1e-6 * 0.05);
    CHECK(present.z[i] == plain.z[i]);
  }
  CHECK(std::abs(plain.z.back() - none.z.back()) > 1e-4 * std::abs(none.z.back()));  // Dahl does act
  double s[1] = {0.3e-3}, ds[1];
  off.state_derivative(0.0, 0.2, s, ds);
  CHECK(ds[0] == 0.0);
  CHECK(off.force(0.0, 0.2, s) == 0.0);
  CHECK(exact_force(on, 0.0, 0.2) == Approx(0.4));
  CHECK(Switchable<LuGreFriction>::replaces.size() == 2);
  CHECK(Switchable<DahlFriction>::replaces[0] == "coulomb_friction");
}

namespace {
constexpr double fc_true = 1.0, z_ps_true = 4e-3;
// Records of a rig whose friction has pre-sliding (Dahl, 4 mm), as in the issue.
std::vector<Record> dahl_rig_records(unsigned seed) {
  return virtual_stepped_sine(m_true, M_true, Forces(LinearViscous{c1_true}, DahlFriction{fc_true, z_ps_true}),
                              LinearSpring{k_true}, stepped_sine_plan({4, 5, 6}, {0.002, 0.004}, 10, 300, 2), Noise{},
                              seed);
}
}  // namespace

TEST_CASE("identify: output error fits a declared Dahl friction to within 3 standard errors") {
  IdentifyOptions o;
  o.start_laws = {"linear_damping", "dahl_friction", "linear_stiffness"};
  o.max_effects = 0;  // the fit of the declared model only
  const auto id = identify<DefaultModel<>>(make_dataset(dahl_rig_records(22)), o);
  INFO(summary(id));
  WARN("declared Dahl: held-out NRMSE " << id.before.errors.holdout << "%, dahl_friction.fc = "
                                        << id.before.parameters.at("dahl_friction.fc").value << " +- "
                                        << id.before.parameters.at("dahl_friction.fc").standard_error
                                        << ", z_ps = " << id.before.parameters.at("dahl_friction.z_ps").value << " +- "
                                        << id.before.parameters.at("dahl_friction.z_ps").standard_error << ", "
                                        << id.seconds << " s");
  for (const auto& [name, value] : std::map<std::string, double>{{"M", M_true}, {"linear_damping.c1", c1_true},
                                                                 {"linear_stiffness.k", k_true},
                                                                 {"dahl_friction.fc", fc_true},
                                                                 {"dahl_friction.z_ps", z_ps_true}}) {
    const auto& p = id.before.parameters.at(name);
    INFO(name << " = " << p.value << " +- " << p.standard_error << " (true " << value << ")");
    CHECK(std::abs(p.value - value) <= 3.0 * p.standard_error);
  }
}

namespace {
// A rig with Bouc-Wen hysteresis: a smooth yield (n = 2) and an unloading softer than Dahl's (u < 1).
const std::map<std::string, double> bouc_wen_truth{{"bouc_wen_hysteresis.fy", 1.0},
                                                   {"bouc_wen_hysteresis.z_y", 2e-3},
                                                   {"bouc_wen_hysteresis.n_excess", 1.0},
                                                   {"bouc_wen_hysteresis.u", 0.4}};

// The declared Bouc-Wen model fitted by output error to records of that rig; the estimates of
// every parameter, with the rig's linear ones, against the truth.
struct BoucWenFit {
  std::map<std::string, ParameterEstimate> estimates;
  std::map<std::string, double> truth;
};
BoucWenFit fit_bouc_wen_rig(const Noise& noise, unsigned seed) {
  const auto& t = bouc_wen_truth;
  const BoucWenHysteresis bw{t.at("bouc_wen_hysteresis.fy"), t.at("bouc_wen_hysteresis.z_y"),
                             t.at("bouc_wen_hysteresis.n_excess"), t.at("bouc_wen_hysteresis.u")};
  const auto records = virtual_stepped_sine(m_true, M_true, Forces(LinearViscous{c1_true}, bw), LinearSpring{k_true},
                                            stepped_sine_plan({4, 5, 6}, {0.002, 0.004}, 10, 300, 2), noise, seed);
  IdentifyOptions o;
  o.start_laws = {"linear_damping", "bouc_wen_hysteresis", "linear_stiffness"};
  o.max_effects = 0;  // the fit of the declared model only
  const auto id = identify<DefaultModel<>>(make_dataset(records), o);
  BoucWenFit out{id.before.parameters, bouc_wen_truth};
  out.truth.insert({{"M", M_true}, {"linear_damping.c1", c1_true}, {"linear_stiffness.k", k_true}});
  std::ostringstream fitted;
  for (const auto& [name, value] : out.truth) {
    const auto& p = out.estimates.at(name);
    fitted << "\n  " << name << " = " << p.value << " +- " << p.standard_error << " (true " << value << ")";
  }
  WARN("declared Bouc-Wen, sensor noise z " << noise.z_m << " m: held-out NRMSE " << id.before.errors.holdout << "%, "
                                            << id.seconds << " s" << fitted.str());
  return out;
}
}  // namespace

TEST_CASE("identify: output error fits a declared Bouc-Wen hysteresis by name: every parameter within 3 se") {
  // Records without sensor noise: what is left is the integrators' error, so the standard errors are
  // small and the check is sharp - a truth 1% off is refuted.
  const BoucWenFit f = fit_bouc_wen_rig(Noise{0.0, 0.0, 0.0}, 24);
  for (const auto& [name, value] : f.truth) {
    const auto& p = f.estimates.at(name);
    INFO(name << " = " << p.value << " +- " << p.standard_error << " (true " << value << ")");
    CHECK(std::abs(p.value - value) <= 3.0 * p.standard_error);
    CHECK(std::abs(p.value - 1.01 * value) > 3.0 * p.standard_error);
  }
}

// Under this rig's sensor noise the shape parameters come out biased beyond their standard errors,
// which count the noise's scatter, not the bias it brings to this non-smooth loop (zero without
// noise, growing with it, still there with the accelerometer's noise off). Over seeds 24-26:
// n_excess +1.7 to +4.5 %, u -3.4 to +10 %, z_y -0.3 to +0.9 %, 2 to 5 se. So 5 % is allowed on top
// of 3 se for the shape parameters; the amplitude fy and the linear parameters get none.
TEST_CASE("identify: a declared Bouc-Wen hysteresis under sensor noise: within 3 se, the shapes within 3 se + 5%") {
  const BoucWenFit f = fit_bouc_wen_rig(Noise{}, 24);
  for (const auto& [name, value] : f.truth) {
    const auto& p = f.estimates.at(name);
    const bool shape = name == "bouc_wen_hysteresis.z_y" || name == "bouc_wen_hysteresis.n_excess" ||
                       name == "bouc_wen_hysteresis.u";
    INFO(name << " = " << p.value << " +- " << p.standard_error << " (true " << value << ")");
    CHECK(std::abs(p.value - value) <= 3.0 * p.standard_error + (shape ? 0.05 * std::abs(value) : 0.0));
    CHECK(p.standard_error <= 0.03 * std::abs(value));  // identified, not merely not refuted
  }
}

namespace {
// Records of a rig whose friction is LuGre: pre-sliding, the Stribeck drop (breakaway 1.5 x sliding)
// and bristle damping.
constexpr double lugre_fc = 1.0, lugre_fs_excess = 0.5, lugre_vs = 0.05, lugre_z_ps = 1e-3, lugre_sigma1 = 5.0;
std::vector<Record> lugre_rig_records(const SteppedSinePlan& plan, unsigned seed) {
  return virtual_stepped_sine(m_true, M_true,
                              Forces(LinearViscous{c1_true}, LuGreFriction{lugre_fc, lugre_fs_excess, lugre_vs, lugre_z_ps, lugre_sigma1}),
                              LinearSpring{k_true}, plan, Noise{}, seed);
}
// Few short records: the loop tries every candidate of the default model, so the record length
// sets the test's cost.
SteppedSinePlan short_plan() { return stepped_sine_plan({4, 5, 6}, {0.003}, 6, 200, 1); }

// The loop as a user runs it (default model, default start, nothing declared): the friction law
// must be named, put in place of the Coulomb term it generalises, and every parameter of the
// final model must hold the truth within 3 standard errors.
void check_found_in_place_of_coulomb(const std::vector<Record>& records, const std::string& law,
                                     const std::map<std::string, double>& truth, const IdentifyOptions& options = {}) {
  const auto id = identify<DefaultModel<>>(make_dataset(records), options);
  INFO(summary(id));
  std::string replaced;
  for (const Step& s : id.steps)
    if (s.accepted && s.action == "replace") replaced = s.decision.substr(0, s.decision.find(':'));
  WARN(law << " from a Coulomb start: " << (replaced.empty() ? "no replacement" : replaced) << "; effects added "
           << id.effects_added.size() << ", held-out NRMSE " << id.before.errors.holdout << "% -> " << id.after.errors.holdout
           << "%, " << id.seconds << " s, " << id.simulations << " simulations");
  CHECK(replaced == "replaced coulomb_friction by " + law);
  REQUIRE(id.effects_added.size() == 1);
  CHECK(id.terms_dropped == std::vector<std::string>{"coulomb_friction"});
  check_found(id, law, truth);
  for (const auto& [name, value] : truth) {
    const auto& p = id.after.parameters.at(name);
    INFO(name << " = " << p.value << " +- " << p.standard_error << " (true " << value << ")");
    CHECK(p.standard_error <= 0.2 * std::abs(value));  // and identified, not merely not refuted
  }
}
}  // namespace

TEST_CASE("identify: an undeclared Dahl friction (pre-sliding) replaces the Coulomb start with parameters within 3 se") {
  // Shorter than the 4 mm: on dahl_rig_records (4 mm) the start model's Coulomb level fits
  // to zero (the pre-sliding spring takes it) and is dropped before Dahl is added; here Dahl replaces it.
  const double z_ps = 1e-3;
  check_found_in_place_of_coulomb(virtual_stepped_sine(m_true, M_true, Forces(LinearViscous{c1_true}, DahlFriction{fc_true, z_ps}),
                                                       LinearSpring{k_true}, short_plan(), Noise{}, 21),
                                  "dahl_friction",
                                  {{"M", M_true}, {"linear_damping.c1", c1_true}, {"linear_stiffness.k", k_true},
                                   {"dahl_friction.fc", fc_true}, {"dahl_friction.z_ps", z_ps}});
}

const std::map<std::string, double> lugre_truth{
    {"M", M_true}, {"linear_damping.c1", c1_true}, {"linear_stiffness.k", k_true}, {"lugre_friction.fc", lugre_fc},
    {"lugre_friction.fs_excess", lugre_fs_excess}, {"lugre_friction.vs", lugre_vs}, {"lugre_friction.z_ps", lugre_z_ps},
    {"lugre_friction.sigma1", lugre_sigma1}};

// It once failed: the equation error, which gives the candidates' starts, took a law with states at
// its steady-sliding force, blind to z_ps and sigma1, so the LuGre fit started far off and ended in
// Dahl's optimum (the Stribeck excess not found). The equation error now integrates the states
// along the measured motion (law_force_column). Still undeclared (every law of the default model a
// candidate), but in one round with the laws with memory tried from the start: the default loop
// (the next test) first runs a round without them and, after LuGre, a round that finds nothing,
// each simulation stiff - 85 s of CPU against this one's.
TEST_CASE("identify: an undeclared LuGre friction replaces the Coulomb start with parameters within 3 se") {
  IdentifyOptions o;
  o.memory_laws = IdentifyOptions::MemoryLaws::always;
  o.max_effects = 1;
  check_found_in_place_of_coulomb(lugre_rig_records(short_plan(), 23), "lugre_friction", lugre_truth, o);
}

// The same with the loop's default options. Hidden ([.]): 85 s of CPU.
TEST_CASE("identify: an undeclared LuGre friction is found by the default loop", "[.]") {
  check_found_in_place_of_coulomb(lugre_rig_records(short_plan(), 23), "lugre_friction", lugre_truth);
}

// The same rig under an excitation the method was not built with (a random base motion, 2-10 Hz).
// Hidden ([.]): exploratory, several minutes of CPU.
TEST_CASE("identify: an undeclared LuGre friction under random base excitation", "[.]") {
  BroadbandPlan plan;
  plan.kind = ExcitationKind::random;
  plan.f_min_hz = 2;
  plan.f_max_hz = 10;
  plan.amplitude = 1e-3;
  plan.records = 3;
  plan.duration_s = 6;
  plan.sample_rate_hz = 200;
  plan.ramp_s = 1;
  check_found_in_place_of_coulomb(
      virtual_broadband(m_true, M_true,
                        Forces(LinearViscous{c1_true}, LuGreFriction{lugre_fc, lugre_fs_excess, lugre_vs, lugre_z_ps, lugre_sigma1}),
                        LinearSpring{k_true}, plan, Noise{}, 31),
      "lugre_friction", lugre_truth);
}

namespace {
// The loop's note on the laws with internal states for the start model alone (no rounds).
std::string memory_note(const std::vector<Record>& records) {
  IdentifyOptions o;
  o.max_effects = 0;
  const auto id = identify<DefaultModel<>>(make_dataset(records), o);
  for (const std::string& n : id.notes)
    if (n.find("(laws with internal states;") != std::string::npos) return n;
  return "";
}
}  // namespace

TEST_CASE("the laws with memory are tried when the model without them leaves the residual unexplained, only then") {
  const auto records = [&](const auto& damping) {
    return virtual_stepped_sine(m_true, M_true, damping, LinearSpring{k_true}, short_plan(), Noise{}, 29);
  };
  const std::string clean = memory_note(records(Forces(LinearViscous{c1_true}, CoulombFriction{fc_true})));
  const std::string dahl = memory_note(records(Forces(LinearViscous{c1_true}, DahlFriction{fc_true, 1e-3})));
  WARN("Coulomb rig: " << clean << "\nDahl rig: " << dahl);
  CHECK(clean.rfind("not tried: dahl_friction, lugre_friction, maxwell_slip_friction, bouc_wen_hysteresis (", 0) == 0);
  CHECK(dahl.rfind("tried after the laws without states: dahl_friction, lugre_friction, maxwell_slip_friction, "
                   "bouc_wen_hysteresis (", 0) == 0);
}

namespace {
// Worst |F_along - F_integrated| / fc of a law with memory: its force from its states integrated
// by the time integrator, against IdentifiedModel::total_force_along from the sampled z, z' alone.
template <class L>
double force_along_error(const L& law, double fc, const std::map<std::string, double>& parameters) {
  const double w = 1.3 * wn, Y = 0.01, fs = 1000;
  const Oscillator osc(m1, Forces(LinearViscous{0.3}, law), LinearSpring{k1}, HarmonicBase{Y, w, 0.0});
  IntegrationOptions o;
  o.rtol = 1e-10;
  TimeIntegrator<decltype(osc)> integrator(osc, o);
  integrator.reset(0.0, 0.0, 0.0);
  std::vector<double> t, z, v, F;
  for (int i = 0; i <= int(3 * fs); ++i) {
    const auto& y = integrator.advance_to(i / fs);
    t.push_back(i / fs), z.push_back(y[Z_]), v.push_back(y[V_]);
    F.push_back(law.force(y[Z_], y[V_], y.data() + LAW_STATES));
  }
  IdentifiedModel<L> model;
  model.set_active(0, true);
  for (const auto& [name, value] : parameters) REQUIRE(model.set_value(name, value));
  const std::vector<double> along = model.total_force_along(t, z, v);
  double worst = 0;
  for (std::size_t k = 0; k < t.size(); ++k) worst = std::max(worst, std::abs(along[k] - F[k]) / fc);
  return worst;
}
}  // namespace

TEST_CASE("inverse dynamics of laws with memory: the states integrated along the sampled motion give the force") {
  const double dahl = force_along_error(DahlFriction{0.5, 1e-3}, 0.5, {{"dahl_friction.fc", 0.5}, {"dahl_friction.z_ps", 1e-3}});
  const double lugre = force_along_error(LuGreFriction{0.5, 0.3, 0.02, 1e-3, 2.0}, 0.8,
                                         {{"lugre_friction.fc", 0.5}, {"lugre_friction.fs_excess", 0.3}, {"lugre_friction.vs", 0.02},
                                          {"lugre_friction.z_ps", 1e-3}, {"lugre_friction.sigma1", 2.0}});
  const double maxwell = force_along_error(MaxwellSlipFriction<4>{0.5, 2e-3}, 0.5,
                                           {{"maxwell_slip_friction.fc", 0.5}, {"maxwell_slip_friction.z_ps", 2e-3}});
  WARN("force along 3 s of sampled motion (1 kHz) against the time integrator's states: worst error / fc: Dahl "
       << dahl << ", LuGre " << lugre << ", Maxwell-slip " << maxwell);
  CHECK(dahl < 1e-3);
  CHECK(lugre < 1e-3);
  CHECK(maxwell < 1e-3);
}
