// The six harvester models of Section 2 of the paper and their equivalent-linear
// calibration (Tables 3 and 4).
//
// Every model is forced to reach Z = Zmax at resonance (w = wn) when driven at
// Y = Ymax. At resonance k - m wn^2 = 0, so first-harmonic HB (eq. 5) reduces to
//   wn * c_eq(Zmax) * Zmax = m wn^2 Ymax   =>   c_eq(Zmax) = c1eq = m wn Ymax / Zmax,
// where c_eq is the sum of the describing-function dampings of the laws:
//   c1 + 3/4 c3 wn^2 Zmax^2 (eq. 8) + 4 fs / (pi wn Zmax) (eq. 4).
// Each model spends that budget differently:
//   linear      c1 = c1eq - c_fric
//   cubic       c3 = (c1eq - c_fric) / (3/4 wn^2 Zmax^2)
//   polynomial  c1 = c1_polynomial (half of the friction-free c1eq, the SAME value with and
//               without friction), c3 = (c1eq - c1_polynomial - c_fric) / (3/4 wn^2 Zmax^2)
// with c_fric = 0 without friction (Table 3) and 4 fs / (pi wn Zmax) with it (Table 4).
//
// How the printed numbers come about (checked in tests/test_paper.cpp): the
// paper evaluated these formulas with its ROUNDED c1eq = 1.55 (exact: 2 pi * 0.246
// = 1.5457) and with the polynomial c1 = 0.77 (half the exact c1eq, 0.7729, to two
// digits). Only that reproduces every entry: e.g. Lin + Coulomb 1.55 - 0.2026 =
// 1.347 (the exact c1eq gives 1.343), Cub + Coulomb 0.0455 -> 0.046 (exact: 0.045),
// Polyn 0.0263 and Polyn + Coulomb 0.0195 need c1 = 0.77, not 0.775.
// `paper_printed_inputs` gives those rounded inputs; `exact_inputs` gives the
// unrounded ones, for which HB returns Z = Zmax at (wn, Ymax) to machine precision.
//
// Stiffness: the paper prints k = 4 pi N/m but also wn = 2 pi rad/s with m = 1 kg.
// Only k = m wn^2 = 4 pi^2 = 39.48 N/m is consistent with Tables 3 and 4: with
// k = 4 pi the resonance is at wn = sqrt(4 pi) = 3.545 rad/s and c1eq = m wn Ymax /
// Zmax = 0.872 N s/m, not the printed 1.55 (and evaluating at w = 2 pi with k = 4 pi is
// far off resonance: HB gives Z = 0.34 m, not 1 m). So the "4 pi" lost a square.
// `stiffness_consistency` computes both readings.
#pragma once
#include <array>
#include <cmath>
#include <string>

#include "../forces.hpp"
#include "../forces/coulomb_friction.hpp"
#include "../forces/cubic_viscous.hpp"
#include "../forces/linear_spring.hpp"
#include "../forces/linear_viscous.hpp"
#include "../harmonic_balance/first_harmonic.hpp"

namespace nlh::paper {

/// The simulation parameters of Section 2 (k = m wn^2, see the header comment).
struct Section2Parameters {
  double m = 1.0;             // kg
  double wn = 2.0 * pi;       // rad/s
  double Ymax = 0.246;        // m, maximum operational base amplitude
  double Zmax = 1.0;          // m, relative amplitude required at (wn, Ymax)
  double fs = 1.0;            // N, Coulomb friction of the "with friction" models
  double k() const { return m * wn * wn; }  // N/m
  /// The equivalent linear damping: c_eq(Zmax) that HB needs at resonance.
  double c1eq() const { return m * wn * Ymax / Zmax; }
  void validate() const {
    require_positive("m", m);
    require_positive("wn", wn);
    require_positive("Ymax", Ymax);
    require_positive("Zmax", Zmax);
    require_nonnegative("fs", fs);
  }
};

enum class Damping { linear, cubic, polynomial };
inline const char* to_string(Damping d) {
  static const char* names[] = {"linear", "cubic", "polynomial"};   // in Damping's order, as Model::name()
  return names[int(d)];
}

/// One of the six models: damping kind, with or without Coulomb friction, and its coefficients.
struct Model {
  Damping damping = Damping::linear;
  bool friction = false;
  double c1 = 0.0;     // N s/m
  double c3 = 0.0;     // N s^3/m^3
  double fs = 0.0;     // N
  /// The linear term is harvested in the linear model and lost in the polynomial one (Tables 1, 2).
  Power c1_power() const { return damping == Damping::polynomial ? Power::lost : Power::harvested; }
  std::string name() const {
    static const char* plain[] = {"Linear", "Cubic", "Polynomial"};
    static const char* coulomb[] = {"Lin + Coulomb", "Cub + Coulomb", "Polyn + Coulomb"};
    return (friction ? coulomb : plain)[int(damping)];
  }
  /// A short identifier for CSV column names: linear, cubic_coulomb, ...
  std::string key() const { return std::string(to_string(damping)) + (friction ? "_coulomb" : ""); }
  /// The damping laws; all three laws always present (zero coefficients allowed), so
  /// the six models share one type.
  Forces<LinearViscous, CubicViscous, CoulombFriction> damping_laws() const {
    return Forces(LinearViscous{c1, c1_power()}, CubicViscous{c3, Power::harvested}, CoulombFriction{fs});
  }
};

/// What the calibration is given besides the parameters: the equivalent damping
/// to match and the linear share of the polynomial models.
struct CalibrationInputs {
  double c1eq = 0.0;            // N s/m
  double c1_polynomial = 0.0;   // N s/m
};

/// Unrounded inputs: c1eq = m wn Ymax / Zmax, polynomial c1 = c1eq / 2.
inline CalibrationInputs exact_inputs(const Section2Parameters& p) { return {p.c1eq(), 0.5 * p.c1eq()}; }

/// Rounds to `digits` significant digits (how the paper's printed inputs came about).
inline double round_significant(double x, int digits) {
  if (x == 0.0 || !std::isfinite(x)) return x;
  const double scale = std::pow(10.0, digits - 1 - int(std::floor(std::log10(std::abs(x)))));
  return std::round(x * scale) / scale;
}

/// The paper's rounded inputs: c1eq to 3 digits (1.55), polynomial c1 = c1eq/2 to 2 digits (0.77).
inline CalibrationInputs paper_printed_inputs(const Section2Parameters& p) {
  return {round_significant(p.c1eq(), 3), round_significant(0.5 * p.c1eq(), 2)};
}

/// The six models in the paper's order: Table 3 (no friction) then Table 4 (with friction).
using SixModels = std::array<Model, 6>;

inline SixModels calibrate(const Section2Parameters& p, const CalibrationInputs& in) {
  p.validate();
  require_positive("c1eq", in.c1eq);
  require_nonnegative("c1_polynomial", in.c1_polynomial);
  const double cubic_per_c3 = 0.75 * p.wn * p.wn * p.Zmax * p.Zmax;  // eq. 8
  SixModels out;
  for (int f = 0; f < 2; ++f) {
    const bool friction = f == 1;
    const double fs = friction ? p.fs : 0.0;
    const double c_fric = CoulombFriction{fs}.describing(p.Zmax, p.wn).damping;  // 4 fs / (pi wn Zmax)
    const double budget = in.c1eq - c_fric;
    if (!(budget > 0.0))
      throw InvalidParameter("calibration: friction fs = " + std::to_string(fs) +
                             " N alone exceeds the equivalent damping c1eq = " + std::to_string(in.c1eq) +
                             " N s/m at Zmax; no model can reach Zmax");
    if (!(budget - in.c1_polynomial > 0.0))
      throw InvalidParameter("calibration: c1_polynomial = " + std::to_string(in.c1_polynomial) +
                             " N s/m leaves no damping for the cubic term of the polynomial model");
    Model lin{Damping::linear, friction, budget, 0.0, fs};
    Model cub{Damping::cubic, friction, 0.0, budget / cubic_per_c3, fs};
    Model pol{Damping::polynomial, friction, in.c1_polynomial, (budget - in.c1_polynomial) / cubic_per_c3, fs};
    out[3 * f + 0] = lin;
    out[3 * f + 1] = cub;
    out[3 * f + 2] = pol;
  }
  return out;
}

/// First-harmonic HB amplitude of a model at (w, Y) with k = m wn^2 (0 when HB has no motion).
inline FirstHarmonic first_harmonic(const Section2Parameters& p, const Model& model, double w, double Y) {
  const auto laws = Forces(model.damping_laws(), LinearSpring{p.k()});
  return solve_first_harmonic(laws, p.m, w, p.m * w * w * Y);
}

/// Both readings of the printed stiffness, to show which one the tables imply.
struct StiffnessReading {
  double k = 0.0;             // N/m
  double wn = 0.0;            // rad/s, sqrt(k / m)
  double c1eq = 0.0;          // N s/m, m wn Ymax / Zmax at that resonance
  double Z_at_2pi = 0.0;      // m, HB amplitude of the linear model with c1 = 1.55 at w = 2 pi, Y = Ymax
};
inline std::array<StiffnessReading, 2> stiffness_consistency(const Section2Parameters& p,
                                                              double printed_c1eq = 1.55) {
  std::array<StiffnessReading, 2> r;
  const double ks[2] = {4.0 * pi, 4.0 * pi * pi};
  for (int i = 0; i < 2; ++i) {
    r[i].k = ks[i];
    r[i].wn = std::sqrt(ks[i] / p.m);
    r[i].c1eq = p.m * r[i].wn * p.Ymax / p.Zmax;
    const double w = 2.0 * pi;
    r[i].Z_at_2pi = solve_first_harmonic(Forces(LinearViscous{printed_c1eq}, LinearSpring{ks[i]}), p.m, w,
                                         p.m * w * w * p.Ymax).Z;
  }
  return r;
}

}  // namespace nlh::paper
