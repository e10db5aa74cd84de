// The ball-screw test rig of Sections 3-4 of the seed paper, built from its
// physical constants (not from pre-computed coefficients):
//
//   M z'' + c_g z' + fs sgn(z') + k z = -m y''                          (eq. 9)
//   M   = m + (2 pi / l)^2 J,  J = J_bs + J_g + J_c                     (eq. 10)
//   c_e = (2 pi / l)^2 alpha Kt^2 / (Ri + Rl)     (electrical, load circuit; eq. 11-12)
//   c_g = c'm + c_e                                                      (eq. 11, 16)
//   of c_e the fraction Rl / (Ri + Rl) is dissipated in the load Rl (harvested,
//   eq. 13) and Ri / (Ri + Rl) in the generator's internal resistance (lost).
//
// Why c_e = G / (Ri + Rl) with G = (2 pi/l)^2 alpha Kt^2: the generator turns at
// theta' = (2 pi / l) z', its back-EMF Kt theta' drives a current
// i = Kt theta' / (Ri + Rl) per phase through the series resistances; the torque
// alpha Kt i reflected through the screw is the force (2 pi / l) alpha Kt i. The
// electrical power alpha i^2 (Ri + Rl) splits in proportion to the resistances.
// Open circuit: no current, c_e = 0.
//
// ---------------------------------------------------------------------------
// The seed's printed numbers against its own constants (values computed by
// `nlh-rig --out DIR`, which also writes them to rig.json):
//
//  * eq. 10, M = 12.84 kg: the three inertias are not printed. RigConstants
//    holds their sum J (reflected_inertia) chosen as 4.84 kg * (l / 2 pi)^2 =
//    4.9040e-5 kg m^2 so that M = 12.84 kg; M is then computed from m, l, J.
//  * eq. 12 prints (2 pi/l)^2 alpha Kt^2/(Ri+Rl) = 255 N s/m; the printed
//    constants (l = 0.02 m, alpha = 3, Kt = 0.0232 N m/A, Ri + Rl = 0.6 ohm)
//    give 265.6 N s/m (+4.2 %). (255 would need Kt = 0.02273 N m/A, or
//    Rl = 0.525 ohm.) The library uses the computed 265.6.
//  * eq. 16 prints c_g = 425 N s/m = 170 + 255; from the constants c_g =
//    170 + 265.6 = 435.6 N s/m. The library uses 435.6.
//  * eq. 17 prints zeta_load = 3.76: that is 425 / (2 M 2 pi 0.7 Hz), i.e. the
//    printed c_g with the rounded fn. With the exact wn = sqrt(k/M) and c_g =
//    425 it is 3.75; with the computed c_g = 435.6 it is 3.84. The library
//    uses 3.84.
//  * eq. 17 prints zeta_open = 1.5; computed 1.500 (agrees).
//  * Section 4 prints fn = 0.7 Hz; computed sqrt(k/M)/(2 pi) = 0.7023 Hz (agrees
//    at the printed precision).
//  * eq. 9 writes the damping as (c_m + c_{e-Ri} + c_{e-Ri}) (Ri twice); eq. 11
//    and 17 write (c_m + c_{e-Rl} + c_{e-Ri}). The library uses the latter, with
//    c_{e-Rl} + c_{e-Ri} = alpha Kt^2 / (Ri + Rl) split as above, which is also
//    what eq. 13 (load power 1/2 (2pi/l)^2 3 Rl Kt^2/(Ri+Rl)^2 w^2 Z^2) implies.
// ---------------------------------------------------------------------------
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "../excitation.hpp"
#include "../forces.hpp"
#include "../forces/coulomb_friction.hpp"
#include "../forces/linear_spring.hpp"
#include "../forces/linear_viscous.hpp"
#include "../harmonic_balance/first_harmonic.hpp"
#include "../oscillator.hpp"
#include "../steady_state.hpp"

namespace nlh::rig {

/// Physical constants of the rig; defaults are the paper's (Sections 3-4).
struct RigConstants {
  double m = 8.0;                 // kg, seismic mass (the mass the base accelerates)
  double lead = 0.02;             // m per revolution, ball-screw lead l
  // kg m^2, J_bs + J_g + J_c (ball screw, generator, coupling). Not printed in
  // the paper: chosen so that M = 12.84 kg (eq. 10) with the default m and l.
  double reflected_inertia = 4.84 * (0.02 / (2.0 * pi)) * (0.02 / (2.0 * pi));
  double k = 250.0;               // N/m, the two springs together
  double Kt = 0.0232;             // N m/A, generator torque (= back-EMF) constant
  double Ri = 0.1;                // ohm, generator internal resistance
  double Rl = 0.5;                // ohm, load resistance
  double alpha = 3.0;             // phases
  double cm_prime = 170.0;        // N s/m, mechanical damping reflected to the mass, c'm = (2pi/l)^2 c_m (eq. 16)
  double fs = 8.37;               // N, Coulomb (static) friction (eq. 14-15)
  double g = 9.81;                // m/s^2, for the static friction check

  void validate() const {
    require_positive("m", m);
    require_positive("lead", lead);
    require_nonnegative("reflected_inertia", reflected_inertia);
    require_positive("k", k);
    require_nonnegative("Kt", Kt);
    require_nonnegative("Ri", Ri);
    require_positive("Rl", Rl);
    require_positive("alpha", alpha);
    require_nonnegative("cm_prime", cm_prime);
    require_nonnegative("fs", fs);
    require_positive("g", g);
  }
};

enum class Circuit { open, load };
inline const char* to_string(Circuit c) { return c == Circuit::open ? "open" : "load"; }

/// (2 pi / l): rad of generator rotation per m of relative travel.
inline double screw_ratio(const RigConstants& r) { return 2.0 * pi / r.lead; }

/// G = (2 pi/l)^2 alpha Kt^2 [N s ohm / m]: electrical damping times the circuit resistance.
inline double electrical_constant(const RigConstants& r) {
  const double n = screw_ratio(r);
  return n * n * r.alpha * r.Kt * r.Kt;
}

/// Damping coefficients [N s/m] of one circuit condition, by where the power goes.
struct RigDamping {
  double mechanical = 0.0;   // c'm (lost)
  double internal = 0.0;     // electrical, dissipated in Ri (lost)
  double load = 0.0;         // electrical, dissipated in Rl (harvested)
  double electrical() const { return internal + load; }
  double total() const { return mechanical + internal + load; }
};

/// Damping of the rig with load resistance `Rl` (open circuit: electrical parts zero).
inline RigDamping rig_damping(const RigConstants& r, Circuit circuit, double Rl) {
  RigDamping d;
  d.mechanical = r.cm_prime;
  if (circuit == Circuit::load) {
    require_positive("Rl", Rl);
    const double R = r.Ri + Rl, G = electrical_constant(r);
    d.load = G * Rl / (R * R);
    d.internal = G * r.Ri / (R * R);
  }
  return d;
}
inline RigDamping rig_damping(const RigConstants& r, Circuit circuit) { return rig_damping(r, circuit, r.Rl); }

/// Every derived quantity of Sections 3-4.
struct RigDerived {
  double screw_ratio = 0;           // rad/m, 2 pi / l
  double reflected_mass = 0;        // kg, (2 pi/l)^2 J
  double M = 0;                     // kg, effective mass (eq. 10)
  double electrical_constant = 0;   // N s ohm/m, G
  double c_electrical = 0;          // N s/m, G / (Ri + Rl) (eq. 12)
  double c_electrical_load = 0;     // N s/m, part dissipated in Rl
  double c_electrical_internal = 0; // N s/m, part dissipated in Ri
  double c_mechanical = 0;          // N s/m, c'm
  double c_mechanical_rotational = 0;  // N m s/rad, c_m = c'm / (2 pi/l)^2
  double c_total_load = 0;          // N s/m, c_g (eq. 11, 16)
  double omega_n = 0;               // rad/s, sqrt(k / M)
  double f_n = 0;                   // Hz
  double c_critical = 0;            // N s/m, 2 M omega_n
  double zeta_open = 0;             // eq. 17
  double zeta_load = 0;             // eq. 17
};

inline RigDerived derive(const RigConstants& r) {
  r.validate();
  RigDerived d;
  d.screw_ratio = screw_ratio(r);
  d.reflected_mass = d.screw_ratio * d.screw_ratio * r.reflected_inertia;
  d.M = r.m + d.reflected_mass;
  d.electrical_constant = electrical_constant(r);
  const RigDamping load = rig_damping(r, Circuit::load);
  d.c_electrical = load.electrical();
  d.c_electrical_load = load.load;
  d.c_electrical_internal = load.internal;
  d.c_mechanical = r.cm_prime;
  d.c_mechanical_rotational = r.cm_prime / (d.screw_ratio * d.screw_ratio);
  d.c_total_load = load.total();
  d.omega_n = std::sqrt(r.k / d.M);
  d.f_n = d.omega_n / (2.0 * pi);
  d.c_critical = 2.0 * d.M * d.omega_n;
  d.zeta_open = r.cm_prime / d.c_critical;
  d.zeta_load = d.c_total_load / d.c_critical;
  return d;
}

/// A value the paper prints next to the one its constants give.
struct PrintedVsComputed {
  std::string quantity;   // e.g. "eq. 12 electrical damping"
  std::string unit;
  double printed = 0;
  double computed = 0;
  double relative_difference = 0;   // (computed - printed) / printed
  bool agrees = false;              // equal at the printed precision
  std::string used;                 // which the library uses, and why
};

/// The seed's printed values against the default constants (see the comment block above).
inline std::vector<PrintedVsComputed> paper_consistency(const RigConstants& r = {}) {
  const RigDerived d = derive(r);
  // agreement at printed precision: |computed - printed| <= half a unit of the last printed digit
  auto item = [](std::string q, std::string unit, double printed, double computed, double half_ulp,
                 std::string used) {
    PrintedVsComputed p{std::move(q), std::move(unit), printed, computed, (computed - printed) / printed,
                        std::abs(computed - printed) <= half_ulp * (1 + 1e-12), std::move(used)};
    return p;
  };
  std::vector<PrintedVsComputed> v;
  v.push_back(item("eq. 10 effective mass M", "kg", 12.84, d.M, 0.005,
                   "computed; the unprinted inertia sum is chosen to give 12.84 kg"));
  v.push_back(item("eq. 12 electrical damping (2pi/l)^2 alpha Kt^2/(Ri+Rl)", "N s/m", 255.0, d.c_electrical, 0.5,
                   "computed from l, alpha, Kt, Ri, Rl"));
  v.push_back(item("eq. 16 total damping c_g (load circuit)", "N s/m", 425.0, d.c_total_load, 0.5,
                   "computed: c'm + computed electrical damping"));
  v.push_back(item("eq. 17 damping ratio, load circuit", "-", 3.76, d.zeta_load, 0.005,
                   "computed; the printed 3.76 is 425 / (2 M 2pi 0.7 Hz)"));
  v.push_back(item("eq. 17 damping ratio, open circuit", "-", 1.5, d.zeta_open, 0.05, "computed"));
  v.push_back(item("Section 4 natural frequency", "Hz", 0.7, d.f_n, 0.05, "computed sqrt(k/M)/(2 pi)"));
  return v;
}

// ---- the rig as an Oscillator ----

/// Damping laws, in order: mechanical c'm (lost), electrical in Ri (lost),
/// electrical in Rl (harvested), Coulomb friction (lost).
using RigLaws = Forces<LinearViscous, LinearViscous, LinearViscous, CoulombFriction>;
using RigOscillator = Oscillator<RigLaws, LinearSpring, HarmonicBase>;

inline RigLaws rig_laws(const RigConstants& r, Circuit circuit, double Rl) {
  const RigDamping d = rig_damping(r, circuit, Rl);
  return RigLaws(LinearViscous{d.mechanical, Power::lost}, LinearViscous{d.internal, Power::lost},
                 LinearViscous{d.load, Power::harvested}, CoulombFriction{r.fs, Power::lost});
}

/// The rig driven by y = Y sin(w t - phi): P_harvest of its steady state is the power in Rl.
inline RigOscillator rig_oscillator(const RigConstants& r, Circuit circuit, HarmonicBase base, double Rl) {
  const RigDerived d = derive(r);
  return RigOscillator(r.m, rig_laws(r, circuit, Rl), LinearSpring{r.k}, base, d.M);
}
inline RigOscillator rig_oscillator(const RigConstants& r, Circuit circuit, HarmonicBase base) {
  return rig_oscillator(r, circuit, base, r.Rl);
}

/// The rig with one more law (e.g. a CubicViscous damper, Figure 11) in parallel.
template <class Extra>
Oscillator<Forces<RigLaws, Extra>, LinearSpring, HarmonicBase> rig_oscillator_with(const RigConstants& r,
                                                                                  Circuit circuit,
                                                                                  HarmonicBase base, Extra extra) {
  const RigDerived d = derive(r);
  return Oscillator<Forces<RigLaws, Extra>, LinearSpring, HarmonicBase>(
      r.m, Forces<RigLaws, Extra>(rig_laws(r, circuit, r.Rl), std::move(extra)), LinearSpring{r.k}, base, d.M);
}

/// Eq. 13: average power in Rl for a harmonic relative motion of amplitude Z at w.
inline double load_power_harmonic(const RigConstants& r, double Rl, double w, double Z) {
  return 0.5 * rig_damping(r, Circuit::load, Rl).load * w * w * Z * Z;
}

// ---- friction from static equilibrium (eq. 14-15) ----

/// Result of eq. 14-15. x1: rest position (spring extension, down positive)
/// after releasing the mass above equilibrium (friction holds it up: fs + k x1 = m g);
/// x2: after releasing it below (friction holds it down: k x2 = fs + m g).
struct StaticFriction {
  double fs = 0;                 // N, k (x2 - x1) / 2
  double weight_from_rest = 0;   // N, k (x1 + x2) / 2: the weight the two positions imply
  double weight = 0;             // N, m g
  double weight_mismatch = 0;    // (weight_from_rest - weight) / weight: consistency of x1, x2, k and m
};

inline StaticFriction friction_from_rest_positions(double k, double x1, double x2, double m, double g = 9.81) {
  require_positive("k", k);
  require_finite("x1", x1);
  require_finite("x2", x2);
  require_positive("m", m);
  require_positive("g", g);
  if (!(x2 >= x1))
    throw InvalidParameter("rest positions: x2 (released below) must be >= x1 (released above), got x1 = " +
                           std::to_string(x1) + " m, x2 = " + std::to_string(x2) + " m");
  StaticFriction s;
  s.fs = 0.5 * k * (x2 - x1);
  s.weight_from_rest = 0.5 * k * (x1 + x2);
  s.weight = m * g;
  s.weight_mismatch = (s.weight_from_rest - s.weight) / s.weight;
  return s;
}

// ---- load tuning ----
//
// Closed form for the linear, frictionless rig (fs = 0) at frequency w. With
// R = Ri + Rl, G = (2pi/l)^2 alpha Kt^2, A = k - M w^2, F0 = m w^2 Y:
//   Z^2 = F0^2 / (A^2 + w^2 (c'm + G/R)^2),  P_load = 1/2 (G Rl / R^2) w^2 Z^2
//   => P_load ∝ Rl / D(R),  D(R) = a R^2 + b R + c,
//      a = A^2 + w^2 c'm^2,  b = 2 w^2 c'm G,  c = w^2 G^2.
// dP/dRl = 0  <=>  D(R) = Rl D'(R)  <=>  a Ri^2 + b Ri + c = a Rl^2, so
//   Rl_opt = sqrt(Ri^2 + w^2 G (G + 2 c'm Ri) / ((k - M w^2)^2 + w^2 c'm^2)),
// unique (P -> 0 at Rl -> 0 and Rl -> inf). With Ri = 0 this is the familiar
// match of the electrical damping G/Rl to the mechanical impedance
// |k - M w^2 + i w c'm| / w. When a = 0 (c'm = 0 at resonance) P grows without
// bound in Rl and there is no optimum (returns +inf).

inline double optimal_load_linear(const RigConstants& r, double w) {
  r.validate();
  require_positive("omega", w);
  const RigDerived d = derive(r);
  const double G = d.electrical_constant, A = r.k - d.M * w * w;
  const double a = A * A + w * w * r.cm_prime * r.cm_prime;
  // a = 0 up to rounding of k - M w^2: no finite optimum
  if (!(a > 1e-24 * r.k * r.k)) return std::numeric_limits<double>::infinity();
  return std::sqrt(r.Ri * r.Ri + w * w * G * (G + 2.0 * r.cm_prime * r.Ri) / a);
}

/// Power in Rl of the linear frictionless rig (closed form, first harmonic exact).
inline double load_power_linear(const RigConstants& r, double Y, double w, double Rl) {
  const RigDerived d = derive(r);
  const RigDamping c = rig_damping(r, Circuit::load, Rl);
  const double F0 = r.m * w * w * Y;
  const double Z = F0 / std::hypot(r.k - d.M * w * w, w * c.total());
  return 0.5 * c.load * w * w * Z * Z;
}

enum class PowerModel {
  first_harmonic,   // describing functions (eq. 5 with the rig's laws); fast, smooth
  time_domain       // periodic steady state with exact stick-slip
};

struct LoadTuningOptions {
  PowerModel model = PowerModel::time_domain;
  double Rl_min = 1e-3;   // ohm, search interval
  double Rl_max = 1e3;    // ohm
  int scan_points = 25;   // log-spaced coarse scan, also the reported curve
  double tol = 1e-6;      // relative tolerance on Rl of the golden-section refinement
  SteadyStateOptions steady{};
  void validate() const {
    require_positive("Rl_min", Rl_min);
    require_positive("Rl_max", Rl_max);
    if (!(Rl_max > Rl_min)) throw InvalidParameter("parameter 'Rl_max' must be > Rl_min");
    if (scan_points < 3) throw InvalidParameter("parameter 'scan_points' must be >= 3");
    require_positive("tol", tol);
    steady.validate();
  }
};

struct LoadPoint {
  double Rl = 0;        // ohm
  double Z = 0;         // m, response amplitude
  double P_load = 0;    // W, power in Rl
  double P_internal = 0;// W, power in Ri (electrical loss); with time_domain: all lost power
};

struct LoadTuning {
  LoadPoint optimum;
  std::vector<LoadPoint> curve;   // the coarse scan, increasing Rl
  int evaluations = 0;
};

/// Power in Rl for the excitation (Y, w) in the load circuit.
inline LoadPoint load_power(const RigConstants& r, double Y, double w, double Rl,
                            const LoadTuningOptions& o = {}) {
  LoadPoint p;
  p.Rl = Rl;
  const RigOscillator osc = rig_oscillator(r, Circuit::load, HarmonicBase{Y, w, 0.0}, Rl);
  if (o.model == PowerModel::first_harmonic) {
    const FirstHarmonic fh = solve_first_harmonic(osc);
    const RigDamping c = rig_damping(r, Circuit::load, Rl);
    p.Z = fh.Z;
    p.P_load = 0.5 * c.load * w * w * fh.Z * fh.Z;
    p.P_internal = 0.5 * c.internal * w * w * fh.Z * fh.Z;
  } else {
    const SteadyState s = steady_state(osc, o.steady);
    p.Z = s.Z;
    p.P_load = s.P_harvest;
    p.P_internal = s.P_loss;
  }
  return p;
}

/// Rl in [Rl_min, Rl_max] maximising the power in Rl: a log-spaced scan finds the
/// best bracket (robust against the flat P = 0 region where friction holds the
/// mass), then golden-section search on log Rl refines it.
inline LoadTuning optimal_load(const RigConstants& r, double Y, double w, const LoadTuningOptions& o = {}) {
  r.validate();
  o.validate();
  require_positive("Y", Y);
  require_positive("omega", w);
  LoadTuning t;
  const double u0 = std::log(o.Rl_min), u1 = std::log(o.Rl_max);
  const int n = o.scan_points;
  std::size_t best = 0;
  for (int i = 0; i < n; ++i) {
    const double u = u0 + (u1 - u0) * i / (n - 1);
    t.curve.push_back(load_power(r, Y, w, std::exp(u), o));
    ++t.evaluations;
    if (t.curve.back().P_load > t.curve[best].P_load) best = std::size_t(i);
  }
  if (!(t.curve[best].P_load > 0)) {
    t.optimum = t.curve[best];   // never moves: no load matters
    return t;
  }
  const double du = (u1 - u0) / (n - 1);
  double a = u0 + du * std::max<double>(0.0, double(best) - 1.0);
  double b = u0 + du * std::min<double>(n - 1.0, double(best) + 1.0);
  const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - gr * (b - a), x2 = a + gr * (b - a);
  LoadPoint p1 = load_power(r, Y, w, std::exp(x1), o), p2 = load_power(r, Y, w, std::exp(x2), o);
  t.evaluations += 2;
  while (b - a > o.tol) {   // log Rl: an absolute interval in u is a relative one in Rl
    if (p1.P_load >= p2.P_load) {
      b = x2; x2 = x1; p2 = p1;
      x1 = b - gr * (b - a);
      p1 = load_power(r, Y, w, std::exp(x1), o);
    } else {
      a = x1; x1 = x2; p1 = p2;
      x2 = a + gr * (b - a);
      p2 = load_power(r, Y, w, std::exp(x2), o);
    }
    ++t.evaluations;
  }
  t.optimum = p1.P_load >= p2.P_load ? p1 : p2;
  if (t.curve[best].P_load > t.optimum.P_load) t.optimum = t.curve[best];
  return t;
}

}  // namespace nlh::rig
