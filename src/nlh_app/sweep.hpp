// Sweeps of periodic steady states for nlh-sweep, nlh-level and nlh-paper:
// a model built from the common flags, one method per sweep (first-harmonic HB,
// multi-harmonic HB, or time integration with exact or tanh-regularised friction), points run in
// parallel with results in input order, CSV out. nlh-sweep and nlh-level write
// every HB solution found at a point (hb_branches.hpp: all roots of the
// first-harmonic equation, and the intra-well orbits of a bistable spring), each
// solved independently (no continuation; the library's continue_in_frequency
// follows a branch through its folds); time integration gives the attractor
// reached from the first-harmonic start. The linear stiffness may be of either
// sign (k <= 0 with k3 > 0); Omega = w / wn is defined only for k > 0, so
// frequencies can be given in Hz.
//
// The flags pick the composition at run time while the library's Oscillator is
// typed at compile time, so every sweep uses ONE oscillator type that covers all
// flags: the paper's laws c1 z' + c3 z'^3 + fs sgn(z') + k z + k3 z^3 (zero
// coefficients allowed: a zero term's force, describing function and power are
// exactly zero), then every other law of the list without internal states behind
// an off switch (an inactive law returns zero at once), switched on when --law
// names one of its parameters. Laws with internal states are refused: the
// harmonic-balance methods have no states to carry.
#pragma once
#include <CLI/CLI.hpp>

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlharvest/harmonic_balance/multi_harmonic.hpp>
#include <nlharvest/harmonic_balance.hpp>
#include <nlharvest/identify/model.hpp>  // Switchable: laws switched on by --law
#include <nlharvest/simulate.hpp>

#include "atomic_file.hpp"
#include "cli.hpp"
#include "csv.hpp"
#include "errors.hpp"
#include "hb_branches.hpp"
#include "law_flags.hpp"
#include "parallel.hpp"

namespace nlh::app {

/// The paper's laws, unswitched and first: their order is the order the forces are summed in.
template <class... Switched>
using SweepDampingWith = Forces<LinearViscous, CubicViscous, CoulombFriction, Switchable<Switched>...>;
using SweepStiffness = Forces<LinearSpring, CubicSpring>;
/// The laws of Laws a sweep holds behind a switch: all without internal states but the paper's.
template <class Laws>
using SweepSwitchedLaws = without_laws_t<filter_t<Laws, without_states>,
                                         LawList<LinearViscous, CubicViscous, CoulombFriction, LinearSpring, CubicSpring>>;
template <class Laws = AllLaws>
using SweepDampingOf = apply_t<SweepDampingWith, SweepSwitchedLaws<Laws>>;
template <class Laws = AllLaws>
using SweepOscillatorOf = Oscillator<SweepDampingOf<Laws>, SweepStiffness>;
using SweepDamping = SweepDampingOf<>;
using SweepOscillator = SweepOscillatorOf<>;

/// The model flags shared by nlh-sweep and nlh-level (SI units).
struct ModelFlags {
  double mass = std::numeric_limits<double>::quiet_NaN();            // kg, required
  double effective_mass = std::numeric_limits<double>::quiet_NaN();  // kg, default: mass
  double stiffness = std::numeric_limits<double>::quiet_NaN();       // N/m, required
  double c1 = 0.0, c3 = 0.0, k3 = 0.0, fs = 0.0;
  std::string c1_role = "auto";  // harvested | lost | auto (harvested unless c3 > 0)
  std::vector<std::string> laws;       // --law NAME.PARAM=VALUE values
  std::vector<std::string> shorthand;  // "law.param" of the short flags given (a --law naming one is ambiguous)
};

template <class Laws = AllLaws>
void add_model_flags(CLI::App& app, ModelFlags& f) {
  // records which law parameter a short flag set, so --law cannot set it a second time
  auto sets = [&f](const char* parameter) {
    return [&f, parameter](const std::string&) { f.shorthand.emplace_back(parameter); };
  };
  app.add_option("--mass", f.mass, "mass m the base accelerates [kg]")->required();
  app.add_option("--effective-mass", f.effective_mass, "moving mass M [kg] (default: --mass)")
      ->check([](const std::string& s) {  // NaN is the "not given" marker, so a typed nan must be refused here
        return std::isnan(std::strtod(s.c_str(), nullptr)) ? "must be a finite number > 0, got '" + s + "'" : std::string();
      });
  app.add_option("--stiffness", f.stiffness,
                 "linear stiffness k [N/m], either sign: k <= 0 needs --k3 > 0 (k < 0: bistable, wells at "
                 "+-sqrt(-k/k3))")->required()->each(sets("linear_stiffness.k"));
  app.add_option("--c1", f.c1, "linear viscous damping c1 [N s/m]")->capture_default_str()->each(sets("linear_damping.c1"));
  app.add_option("--c3", f.c3, "cubic viscous damping c3 [N s^3/m^3] (harvested)")
      ->capture_default_str()
      ->each(sets("cubic_damping.c3"));
  app.add_option("--k3", f.k3, "cubic stiffness k3 [N/m^3] (Duffing; < 0 softening)")
      ->capture_default_str()
      ->each(sets("cubic_stiffness.k3"));
  app.add_option("--fs", f.fs, "Coulomb friction force fs [N] (lost)")->capture_default_str()->each(sets("coulomb_friction.fs"));
  app.add_option("--c1-role", f.c1_role,
                 "power role of the c1 term: harvested, lost, or auto = harvested if c3 == 0 else lost "
                 "(the paper's polynomial convention)")
      ->capture_default_str();
  app.add_option("--law", f.laws,
                 "NAME.PARAM=VALUE (repeatable): a parameter of any law, switching the law on; the short flags "
                 "above set the same parameters. Laws and parameters: " +
                     law_parameter_list<filter_t<Laws, without_states>>());
}

/// Switches a law of the sweep model on or off; the paper's laws have no switch (zero is off).
template <class L> void set_switch(L&, bool) {}
template <class L> void set_switch(Switchable<L>& law, bool on) { law.active = on; }

/// Checks the --law values (a law with internal states cannot be swept) and applies them to `osc`.
template <class Laws, class Osc>
void apply_sweep_laws(Osc& osc, const ModelFlags& f) {
  const std::vector<std::string> with_memory = list_law_names<filter_t<Laws, with_states>>();
  for (const std::string& text : f.laws) {
    const LawSetting s = parse_law_setting("--law", text);
    for (const std::string& name : with_memory)
      if (s.law == name)
        throw InputError("--law " + text + ": " + name + " has internal states (friction with memory, hysteresis), which the "
                         "sweep's harmonic-balance methods cannot carry; nlh-virtual-rig simulates it");
  }
  apply_law_settings("--law", f.laws, f.shorthand, [](auto& law) { set_switch(law, true); }, osc.damping,
                     osc.stiffness);
}

/// The power role --c1-role gives the linear damper of a model whose cubic damping is c3.
inline Power c1_power(const std::string& role, double c3) {
  if (role == "harvested") return Power::harvested;
  if (role == "lost") return Power::lost;
  if (role == "auto") return c3 > 0 ? Power::lost : Power::harvested;
  throw InputError("--c1-role: expected harvested, lost or auto, got '" + role + "'");
}

/// The flag that set a law parameter ("cubic_stiffness.k3"): the --law value naming it, else `short_flag`.
inline std::string flag_setting(const ModelFlags& f, const std::string& parameter, const std::string& short_flag) {
  for (const std::string& text : f.laws)
    if (parse_law_setting("--law", text).full_name() == parameter) return "--law " + text;
  return short_flag;
}

/// Refuses a spring with no restoring force at large amplitude (k <= 0 without k3 > 0): no bounded motion.
template <class Osc>
void require_bounded_spring(const Osc& osc, const ModelFlags& f) {
  const double k = std::get<LinearSpring>(osc.stiffness.laws).k, k3 = std::get<CubicSpring>(osc.stiffness.laws).k3;
  if (k > 0 || k3 > 0) return;
  throw InputError(flag_setting(f, "linear_stiffness.k", "--stiffness") + " with " +
                   flag_setting(f, "cubic_stiffness.k3", "--k3") + ": a linear stiffness k = " + number_text(k) +
                   " N/m <= 0 needs a hardening cubic stiffness k3 > 0, got k3 = " + number_text(k3) +
                   " N/m^3: without it the spring has no restoring force at large amplitude, so no motion is bounded");
}

/// Checks the flags (errors name the flag) and builds the oscillator (Y = 0).
template <class Laws = AllLaws>
SweepOscillatorOf<Laws> make_oscillator(const ModelFlags& f) {
  require_flag("--mass", f.mass, Bound::positive);
  if (!std::isnan(f.effective_mass)) require_flag("--effective-mass", f.effective_mass, Bound::positive);
  require_flag("--stiffness", f.stiffness, Bound::any);
  require_flag("--c1", f.c1, Bound::nonnegative);
  require_flag("--c3", f.c3, Bound::nonnegative);
  require_flag("--k3", f.k3, Bound::any);
  require_flag("--fs", f.fs, Bound::nonnegative);
  c1_power(f.c1_role, 0.0);  // refuses a bad role before any other work
  const double M = std::isnan(f.effective_mass) ? f.mass : f.effective_mass;
  SweepDampingOf<Laws> damping;
  for_each_law(damping, [](auto& law) { set_switch(law, false); });
  std::get<LinearViscous>(damping.laws).c1 = f.c1;
  std::get<CubicViscous>(damping.laws) = CubicViscous{f.c3, Power::harvested};
  std::get<CoulombFriction>(damping.laws) = CoulombFriction{f.fs};
  SweepOscillatorOf<Laws> osc(f.mass, damping, SweepStiffness(LinearSpring{f.stiffness}, CubicSpring{f.k3}),
                              HarmonicBase{0.0, 1.0, 0.0}, M);
  apply_sweep_laws<Laws>(osc, f);
  require_bounded_spring(osc, f);
  // after --law, which may set c3
  std::get<LinearViscous>(osc.damping.laws).power =
      c1_power(f.c1_role, std::get<CubicViscous>(osc.damping.laws).c3);
  return osc;
}

/// Natural frequency sqrt(k / M) [rad/s] of the linear part (Omega = w / wn); 0 when k <= 0, which has none.
template <class Osc>
double natural_frequency(const Osc& osc) {
  const double k = std::get<LinearSpring>(osc.stiffness.laws).k;
  return k > 0 ? std::sqrt(k / osc.M) : 0.0;
}

/// How a steady state is computed.
struct Method {
  enum Kind { first_harmonic, multi_harmonic, time_integration } kind = first_harmonic;
  FrictionTreatment friction = FrictionTreatment::exact_stick_slip();  // time integration only
  MultiHarmonicOptions harmonic{};                                     // multi-harmonic HB only
  std::string text = "hb";
};

/// "hb" | "hb:H=<n>" | "time:exact" | "time:tanh=<eps>".
inline Method parse_method(const std::string& flag, const std::string& text) {
  Method m;
  m.text = text;
  if (text == "hb") return m;
  const std::string mh = "hb:H=";
  if (text.compare(0, mh.size(), mh) == 0) {
    std::string s = text.substr(mh.size());
    const std::string tanh_suffix = ",tanh=";  // hb:H=<n>,tanh=<eps>: regularised instead of exact friction
    const auto comma = s.find(tanh_suffix);
    if (comma != std::string::npos) {
      const std::string e = s.substr(comma + tanh_suffix.size());
      char* end = nullptr;
      const double eps = std::strtod(e.c_str(), &end);
      if (e.empty() || end != e.c_str() + e.size() || !std::isfinite(eps) || !(eps > 0))
        throw InputError(flag + ": tanh velocity scale must be a positive number, got '" + e + "'");
      m.harmonic.friction = HbFriction::tanh;
      m.harmonic.eps = eps;
      s = s.substr(0, comma);
    }
    char* end = nullptr;
    const long H = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || end != s.c_str() + s.size() || H < 1 || H > 1000)
      throw InputError(flag + ": the harmonic count H must be an integer from 1 to 1000, got '" + s + "'");
    m.kind = Method::multi_harmonic;
    m.harmonic.harmonics = int(H);
    return m;
  }
  m.kind = Method::time_integration;
  if (text == "time:exact") return m;
  const std::string tanh = "time:tanh=";
  if (text.compare(0, tanh.size(), tanh) == 0) {
    const std::string s = text.substr(tanh.size());
    char* end = nullptr;
    const double eps = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(eps) || !(eps > 0))
      throw InputError(flag + ": tanh velocity scale must be a positive number, got '" + s + "'");
    m.friction = FrictionTreatment::tanh(eps);
    return m;
  }
  throw InputError(flag + ": unknown method '" + text +
                   "' (expected hb, hb:H=<n>, hb:H=<n>,tanh=<eps>, time:exact or time:tanh=<eps>)");
}

/// Time-integration accuracy of sweeps.
struct SweepAccuracy {
  double rtol = 1e-9;        // CVODE relative tolerance
  double settle_tol = 1e-8;  // steady-state settling tolerance (relative to the amplitude)
};

/// One steady state of a sweep.
struct SweepPoint {
  double Omega = 0, w = 0, Y = 0;  // Omega = w / wn, 0 when k <= 0 (no natural frequency)
  double Z = 0;               // m, half peak-to-peak (HB: the harmonic amplitude)
  double Z1 = 0;              // m, first-harmonic amplitude
  double z_mean = 0;          // m, centre (max + min) / 2 of the orbit: 0 for an orbit centred at z = 0
  double P_harvest = 0, P_loss = 0;  // W
  double stick_fraction = 0;  // of the period spent stuck (first-harmonic HB: 0 when moving, 1 when not;
                              // multi-harmonic HB: exact friction sticks; -1 with tanh, which never sticks)
  int moving = 0;             // 1 if the mass moves
  int stable = -1;            // 1 stable, 0 unstable (Floquet), -1 not determined (first-harmonic HB, k > 0)
  double floquet_max = -1;    // max |Floquet multiplier|, -1 when not determined
  int periodic = 1;           // 0: time integration found no periodic steady state; the row then
                              // summarises the last periods of the motion (sub-harmonic, chaotic, ...)
  int periods = 0;            // periods integrated (time integration)
  int solution = 1;           // which of the HB solutions found at this (w, Y), from 1 (time integration: 1)
};

/// Oscillator `base` driven at (w, Y).
template <class Osc>
Osc at(const Osc& base, double w, double Y) {
  Osc osc = base;
  osc.excitation = HarmonicBase{Y, w, 0.0};
  osc.excitation.validate();
  return osc;
}

template <class Osc>
SweepPoint first_harmonic_point(const Osc& osc) {
  SweepPoint p;
  p.w = osc.excitation.w;
  p.Y = osc.excitation.Y;
  const FirstHarmonic fh = solve_first_harmonic(osc);
  p.moving = fh.moving;
  p.Z = p.Z1 = fh.moving ? fh.Z : 0.0;
  const HarmonicPower hp = harmonic_power_split(osc.damping, p.Z, p.w);
  p.P_harvest = hp.harvested;
  p.P_loss = hp.lost;
  p.stick_fraction = fh.moving ? 0.0 : 1.0;
  return p;
}

/// Multi-harmonic HB from `guess` (the first-harmonic solution without one). When Newton fails
/// near a friction threshold the tanh velocity scale is widened (x4, twice) before giving up
/// with the solver's message.
template <class Osc>
PeriodicSolution solve_multi_harmonic_widening(const Osc& osc, const MultiHarmonicOptions& options,
                                               const Eigen::VectorXd* guess = nullptr) {
  MultiHarmonicOptions o = options;
  for (int attempt = 0;; ++attempt) {
    try {
      return guess ? solve_multi_harmonic(osc, o, *guess) : solve_multi_harmonic(osc, o);
    } catch (const HarmonicBalanceError&) {
      if (attempt == 2 || o.eps > 0) throw;
      o.eps_relative *= 4.0;
    }
  }
}

/// The measures of an orbit that a periodic solution and a settled steady state both give.
template <class Orbit>
void set_orbit_measures(SweepPoint& p, const Orbit& s) {
  p.Z = s.Z, p.Z1 = s.Z1, p.z_mean = s.z_mean;
  p.P_harvest = s.P_harvest, p.P_loss = s.P_loss;
  p.stick_fraction = s.stick_fraction;
  p.stable = s.stability_computed ? int(s.stable) : -1;   // from the orbit's Floquet multipliers
}

/// A sweep point from a multi-harmonic HB solution.
inline SweepPoint periodic_point(const PeriodicSolution& s) {
  SweepPoint p;
  p.w = s.w, p.Y = s.Y;
  set_orbit_measures(p, s);
  p.moving = s.moving;
  if (s.stability_computed) p.floquet_max = s.max_floquet_multiplier;
  return p;
}

/// Multi-harmonic HB from the first-harmonic guess, independently per point (so results do
/// not depend on the thread count or shard).
template <class Osc>
SweepPoint multi_harmonic_point(const Osc& osc, const MultiHarmonicOptions& options) {
  return periodic_point(solve_multi_harmonic_widening(osc, options));
}

/// Every HB solution found at the excitation of `osc` (hb_branches.hpp), numbered from 1.
/// First-harmonic balance: the describing-function roots, as first_harmonic_point, when k > 0
/// (orbits centred at 0); with k <= 0 orbits need not be centred, so it is solved with the
/// constant term (multi-harmonic HB with H = 1), with its stability.
template <class Osc>
std::vector<SweepPoint> hb_branch_points(const Osc& osc, const Method& method) {
  std::vector<SweepPoint> out;
  const bool centred_only = std::get<LinearSpring>(osc.stiffness.laws).k > 0;
  if (method.kind == Method::first_harmonic && centred_only) {
    const SweepPoint at_rest = first_harmonic_point(osc);
    for (const OrbitGuess& g : first_harmonic_guesses(osc)) {
      SweepPoint p = at_rest;
      p.Z = p.Z1 = g.Z;
      const HarmonicPower hp = harmonic_power_split(osc.damping, g.Z, p.w);
      p.P_harvest = hp.harvested, p.P_loss = hp.lost;
      p.moving = 1, p.stick_fraction = 0.0;
      out.push_back(p);
    }
    if (out.empty()) out.push_back(at_rest);  // below the break-out threshold
  } else {
    MultiHarmonicOptions o = method.harmonic;
    if (method.kind == Method::first_harmonic) o = MultiHarmonicOptions{}, o.harmonics = 1;  // as hb:H=1
    const auto solve_from = [&](const Eigen::VectorXd& guess, bool persist) {
      return persist ? solve_multi_harmonic_widening(osc, o, &guess) : solve_multi_harmonic(osc, o, guess);
    };
    for (const PeriodicSolution& s : all_hb_solutions(osc, solve_from)) out.push_back(periodic_point(s));
  }
  for (std::size_t i = 0; i < out.size(); ++i) out[i].solution = int(i) + 1;
  return out;
}

/// Per-thread state of a time-integration sweep: one re-used steady-state solver.
template <class Osc>
class TimeSweepWorker {
 public:
  TimeSweepWorker(const Osc& base, const Method& method, const SweepAccuracy& acc)
      : solver_(base, options(base, method, acc)) {}
  SweepPoint solve(const Osc& osc) {
    const SteadyState s = solver_.solve(osc);
    SweepPoint p;
    p.w = osc.excitation.w, p.Y = osc.excitation.Y;
    set_orbit_measures(p, s);
    p.moving = s.moving();
    if (s.stability_computed) p.floquet_max = s.floquet_max;
    p.periodic = int(s.periodic);
    p.periods = s.periods;
    return p;
  }

 private:
  static SteadyStateOptions options(const Osc& base, const Method& method, const SweepAccuracy& acc) {
    SteadyStateOptions o;
    o.integration.rtol = acc.rtol;
    o.settle_tol = acc.settle_tol;
    o.integration.friction = method.friction;
    o.unsettled = SteadyStateOptions::Unsettled::summarise;  // one such point must not cost the others
    // With no friction force (fs = 0, other set-valued laws off) the friction laws are
    // present in the type but exert no force: a stick limit of zero is a zero slip force
    // for every set-valued law of the list. Their tanh form is then exactly zero, so
    // integrating it "regularised" is exact and avoids a stick-slip event at every velocity zero.
    if (base.stick_limit(+1) == 0.0 && base.stick_limit(-1) == 0.0) o.integration.friction = FrictionTreatment::tanh(1.0);
    return o;
  }
  SteadyStateSolver<Osc> solver_;
};

/// Steady states at the (w, Y) pairs, in order, computed on `threads` threads.
/// Results do not depend on the thread count: every point is solved from scratch.
template <class Osc>
std::vector<SweepPoint> run_sweep(const Osc& base, const std::vector<std::pair<double, double>>& wY,
                                         const Method& method, unsigned threads, const SweepAccuracy& acc = {},
                                         const char* label = "sweep") {
  const double wn = natural_frequency(base);
  std::vector<SweepPoint> out;
  if (method.kind == Method::first_harmonic) {
    out = parallel_map<SweepPoint>(
        wY.size(), threads, [] { return 0; },
        [&](int, std::size_t i) { return first_harmonic_point(at(base, wY[i].first, wY[i].second)); }, label);
  } else if (method.kind == Method::multi_harmonic) {
    out = parallel_map<SweepPoint>(
        wY.size(), threads, [] { return 0; },
        [&](int, std::size_t i) {
          return multi_harmonic_point(at(base, wY[i].first, wY[i].second), method.harmonic);
        },
        label);
  } else {
    out = parallel_map<SweepPoint>(
        wY.size(), threads, [&] { return std::make_unique<TimeSweepWorker<Osc>>(base, method, acc); },
        [&](std::unique_ptr<TimeSweepWorker<Osc>>& worker, std::size_t i) {
          return worker->solve(at(base, wY[i].first, wY[i].second));
        },
        label);
  }
  for (SweepPoint& p : out) {
    p.Omega = wn > 0 ? p.w / wn : 0.0;
    if (!p.periodic)
      std::fprintf(stderr,
                   "%s: no periodic steady state at f = %.6g Hz, Y = %.6g m after %d periods (sub-harmonic, "
                   "quasi-periodic or chaotic motion?): its row has periodic = 0 and summarises the last periods\n",
                   label, p.w / (2 * pi), p.Y, p.periods);
  }
  return out;
}

/// As run_sweep, but HB methods give every solution they find at a point (hb_branch_points),
/// one row each, in input order; time integration gives one (the attractor).
template <class Osc>
std::vector<SweepPoint> run_branch_sweep(const Osc& base, const std::vector<std::pair<double, double>>& wY,
                                         const Method& method, unsigned threads, const SweepAccuracy& acc = {}) {
  if (method.kind == Method::time_integration) return run_sweep(base, wY, method, threads, acc);
  const std::vector<std::vector<SweepPoint>> per_point = parallel_map<std::vector<SweepPoint>>(
      wY.size(), threads, [] { return 0; },
      [&](int, std::size_t i) { return hb_branch_points(at(base, wY[i].first, wY[i].second), method); }, "sweep");
  const double wn = natural_frequency(base);
  std::vector<SweepPoint> out;
  for (const std::vector<SweepPoint>& solutions : per_point)
    for (SweepPoint p : solutions) {
      p.Omega = wn > 0 ? p.w / wn : 0.0;
      out.push_back(p);
    }
  return out;
}

/// The CSV columns; Omega only where it is defined (k > 0).
inline std::vector<std::string> sweep_columns(bool with_Omega) {
  std::vector<std::string> c = {"f_hz",       "omega_rad_s", "Y_m",      "Z_m",         "Z_over_Y",
                                "P_harvest_W", "P_loss_W",   "Z1_m",     "z_mean_m",    "stick_fraction",
                                "moving",      "stable",     "floquet_max", "periodic", "periods",  "solution"};
  if (with_Omega) c.insert(c.begin(), "Omega");
  return c;
}
inline std::vector<double> sweep_row(const SweepPoint& p, bool with_Omega) {
  std::vector<double> row{p.w / (2 * pi), p.w, p.Y, p.Z, p.Y > 0 ? p.Z / p.Y : 0.0, p.P_harvest, p.P_loss, p.Z1,
                          p.z_mean, p.stick_fraction, double(p.moving), double(p.stable), p.floquet_max,
                          double(p.periodic), double(p.periods), double(p.solution)};
  if (with_Omega) row.insert(row.begin(), p.Omega);
  for (std::size_t i = 0; i < row.size(); ++i)  // never write inf/NaN as a result
    if (!std::isfinite(row[i])) {
      char where[96];
      std::snprintf(where, sizeof where, " at f = %.6g Hz, Y = %.6g m", p.w / (2 * pi), p.Y);
      throw std::runtime_error("non-finite " + sweep_columns(with_Omega)[i] + where +
                               " (overflow: check the magnitudes of the parameters)");
    }
  return row;
}

/// "K/N": run the K-th of N contiguous pieces of the points (1 <= K <= N).
struct Shard {
  std::size_t index = 1, count = 1;
  /// [begin, end) of the piece of n points; pieces differ in size by at most one.
  std::pair<std::size_t, std::size_t> range(std::size_t n) const {
    return {n * (index - 1) / count, n * index / count};
  }
};
inline Shard parse_shard(const std::string& flag, const std::string& text) {
  const auto slash = text.find('/');
  auto integer = [&](const std::string& s) {
    char* end = nullptr;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || end != s.c_str() + s.size() || v < 1)
      throw InputError(flag + ": expected K/N with integers 1 <= K <= N, got '" + text + "'");
    return std::size_t(v);
  };
  if (slash == std::string::npos) throw InputError(flag + ": expected K/N, got '" + text + "'");
  Shard s{integer(text.substr(0, slash)), integer(text.substr(slash + 1))};
  if (s.index > s.count) throw InputError(flag + ": K must be <= N, got '" + text + "'");
  return s;
}

/// The drive frequencies w [rad/s] of exactly one of --Omega (ratios to wn) and --frequency-hz,
/// one VALUE unless `range` (then MIN:MAX:COUNT too). Errors name the flag.
inline std::vector<double> drive_frequencies(const std::string& omega_text, const std::string& hz_text, double wn,
                                             bool range) {
  if (omega_text.empty() == hz_text.empty())
    throw InputError("--Omega / --frequency-hz: give the frequencies by exactly one of them (" +
                     std::string(omega_text.empty() ? "neither was given" : "both were given") + ")");
  const std::string flag = omega_text.empty() ? "--frequency-hz" : "--Omega";
  if (!omega_text.empty() && !(wn > 0))
    throw InputError("--Omega: Omega = w / wn needs the natural frequency wn = sqrt(k / M), which a linear stiffness "
                     "k <= 0 does not have; give the frequencies by --frequency-hz");
  const std::vector<double> values = parse_range(flag, omega_text.empty() ? hz_text : omega_text, true);
  if (!range && values.size() != 1) throw InputError(flag + ": expected one VALUE");
  std::vector<double> w;
  for (double v : values) {
    if (!(v > 0)) throw InputError(flag + ": must be > 0, got " + number_text(v));
    w.push_back(omega_text.empty() ? 2 * pi * v : v * wn);
  }
  return w;
}

/// The CSV text of a sweep: the header (when `header`), then one row per point.
inline std::string sweep_csv(const std::vector<SweepPoint>& points, bool with_Omega, bool header) {
  const std::vector<std::string> columns = sweep_columns(with_Omega);
  std::ostringstream scratch;
  CsvWriter csv(scratch, columns);  // always writes a header
  for (const SweepPoint& p : points) csv.row(sweep_row(p, with_Omega));
  const std::string s = scratch.str();
  return header ? s : s.substr(s.find('\n') + 1);
}

/// The shared main of nlh-sweep (`over_frequency`) and nlh-level (over Y), over the laws of Laws.
template <class Laws = AllLaws>
int sweep_main(int argc, char** argv, bool over_frequency) {
  ModelFlags model;
  std::string omega_text, hz_text, y_text, method_text = "hb", out_path, shard_text = "1/1";
  unsigned threads = default_threads();
  SweepAccuracy acc;
  const std::string equation =
      "M z'' + c1 z' + c3 z'^3 + fs sgn(z') + k z + k3 z^3 + (laws named by --law) = m w^2 Y sin(w t)";
  const std::string description =
      over_frequency
          ? "Frequency response of a base-excited harvester  " + equation +
                ": steady states over the drive frequency (--Omega = w / wn, wn = sqrt(k / M), or --frequency-hz) "
                "at one base amplitude Y. HB methods give every solution they find at a frequency, one row each."
          : "Level curve of a base-excited harvester  " + equation +
                ": steady states over the base amplitude Y at one drive frequency (--Omega or --frequency-hz). "
                "HB methods give every solution they find at an amplitude, one row each.";
  return run(
      argc, argv, description,
      [&](CLI::App& app) {
        add_model_flags<Laws>(app, model);
        if (over_frequency) {
          app.add_option("--Y", y_text, "base displacement amplitude Y [m]")->required();
          app.add_option("--Omega", omega_text,
                         "MIN:MAX:COUNT (endpoints included) or VALUE; Omega = w / wn (k > 0 only)");
          app.add_option("--frequency-hz", hz_text,
                         "MIN:MAX:COUNT (endpoints included) or VALUE: drive frequency f = w / (2 pi) [Hz] "
                         "(instead of --Omega)");
        } else {
          app.add_option("--Omega", omega_text, "frequency ratio Omega = w / wn (one VALUE; k > 0 only)");
          app.add_option("--frequency-hz", hz_text, "drive frequency f = w / (2 pi) [Hz] (one VALUE; instead of --Omega)");
          app.add_option("--Y", y_text, "base amplitudes [m]: MIN:MAX:COUNT (endpoints included) or VALUE")
              ->required();
        }
        app.add_option("--method", method_text,
                       "hb (first-harmonic balance; with k <= 0 with the constant term and Floquet stability) | "
                       "hb:H=<n> (multi-harmonic balance with n harmonics, AFT, "
                       "exact stick-slip friction by the dynamic Lagrangian, Floquet stability) | hb:H=<n>,tanh=<eps> "
                       "(the same with sgn(v) -> tanh(v/eps)) | time:exact "
                       "(time integration, exact stick-slip) | time:tanh=<eps> (sgn(v) -> tanh(v/eps), eps in m/s)")
            ->capture_default_str();
        app.add_option("--out", out_path, "CSV file (written atomically); stdout without it");
        app.add_option("--threads", threads, "worker threads (default: all cores)");
        app.add_option("--shard", shard_text,
                       "K/N: compute only the K-th of N contiguous pieces of the points; the header is written "
                       "by shard 1 only, so concatenating the N outputs in order equals one full run")
            ->capture_default_str();
        app.add_option("--rtol", acc.rtol, "time integration: CVODE relative tolerance")->capture_default_str();
        app.add_option("--settle-tol", acc.settle_tol, "time integration: steady-state settling tolerance")
            ->capture_default_str();
      },
      [&]() -> int {
        const SweepOscillatorOf<Laws> base = make_oscillator<Laws>(model);
        const Method method = parse_method("--method", method_text);
        const Shard shard = parse_shard("--shard", shard_text);
        require_flag("--rtol", acc.rtol, Bound::positive);
        require_flag("--settle-tol", acc.settle_tol, Bound::positive);
        if (threads < 1) throw InputError("--threads: must be >= 1");
        const double wn = natural_frequency(base);
        const std::vector<double> ws = drive_frequencies(omega_text, hz_text, wn, over_frequency);
        const std::vector<double> ys = parse_range("--Y", y_text, true);
        if (over_frequency && ys.size() != 1) throw InputError("--Y: expected one VALUE");
        for (double y : ys)
          if (!(y > 0)) throw InputError("--Y: must be > 0, got " + number_text(y));
        std::vector<std::pair<double, double>> wY;
        for (double w : ws)
          for (double y : ys) wY.emplace_back(w, y);
        const auto [begin, end] = shard.range(wY.size());
        const std::vector<std::pair<double, double>> piece(wY.begin() + long(begin), wY.begin() + long(end));
        const std::string text = sweep_csv(run_branch_sweep(base, piece, method, threads, acc), wn > 0, shard.index == 1);
        if (out_path.empty()) std::cout << text << std::flush;
        else write_file_atomically(out_path, text);
        return 0;
      });
}

}  // namespace nlh::app
