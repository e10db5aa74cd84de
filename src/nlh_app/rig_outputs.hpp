// Figures 8-11 of the seed paper (the ball-screw rig, Sections 3-4) as
// simulations, the load tuning, and rig.json with the derived quantities.
// Self-contained so nlh-rig and nlh-paper can both call write_rig_outputs().
//
// Simulations (all with the rig's Coulomb friction):
//  * "time domain": periodic steady state with exact stick-slip
//    (nlh::steady_state); Z is half peak-to-peak, P the power in Rl.
//  * "first harmonic": describing-function balance (eq. 5 with the rig's laws).
//  Fig 8  |Z/Y| vs f (open and load circuit) for several base amplitudes, time
//         domain, with the frictionless linear transmissibility for reference.
//  Fig 9  Z and P vs Y at the level frequency (default fn), load circuit, for the
//         paper's (overdamped) rig and an underdamped variant (smaller c'm and
//         larger Rl, set in RigFigureOptions), time domain.
//  Fig 10 Z vs Y, open (a) and load (b) circuit: time domain and first harmonic.
//  Fig 11 Fig 9 with a cubic damper c3 z'^3 (counted as lost: only Rl harvests)
//         added, for both variants, time domain.
//  load_tuning: P in Rl vs Rl at (tuning Y, tuning f), time domain with friction,
//         and the frictionless linear closed form.
// Ranges: the rig's friction (fs = 8.37 N) holds the mass until the drive
// m w^2 Y exceeds fs, i.e. at f = fn until Y = fs / (m wn^2) = 54 mm (first
// harmonic: 4 fs / pi, 68 mm); so Figures 9-11 span Y = 0..200 mm, and Figure 8
// (0.1-3 Hz) shows the frequency below which each amplitude stays stuck.
#pragma once
#include <nlohmann/json.hpp>

#include <nlharvest/forces/cubic_viscous.hpp>
#include <nlharvest/rig/ball_screw_rig.hpp>
#include <nlharvest/rig/transmissibility_fit.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "csv.hpp"
#include "parallel.hpp"
#include "plot.hpp"

namespace nlh::app {

struct RigFigureOptions {
  std::vector<double> fig8_amplitudes{0.01, 0.025, 0.05};   // m, base amplitudes of Figure 8
  double f_min_hz = 0.1, f_max_hz = 3.0;
  int f_points = 59;
  double level_frequency_hz = 0.0;    // Figures 9-11; 0 = the rig's natural frequency
  double Y_max = 0.2;                 // m, Figures 9-11 span 0..Y_max
  int Y_points = 41;
  double underdamped_cm_prime = 5.0;  // N s/m, underdamped variant of Figures 9 and 11
  double underdamped_Rl = 10.0;       // ohm
  double cubic_c3 = 20.0;             // N s^3/m^3, the cubic damper of Figure 11
  double tuning_Y = 0.1;              // m, excitation of the load tuning
  double tuning_f_hz = 0.0;           // 0 = natural frequency
  int tuning_points = 25;
  std::optional<std::string> transmissibility_file;   // fit c'm (and fs if fit_fs) first
  bool fit_fs = false;
  bool plots = true;
  unsigned threads = default_threads();

  void validate() const {
    if (fig8_amplitudes.empty()) throw InvalidParameter("parameter 'fig8 amplitudes' needs at least one value");
    for (double Y : fig8_amplitudes) require_positive("fig8 amplitude", Y);
    require_positive("f_min_hz", f_min_hz);
    if (!(f_max_hz > f_min_hz)) throw InvalidParameter("parameter 'f_max_hz' must be > f_min_hz");
    if (f_points < 2) throw InvalidParameter("parameter 'f_points' must be >= 2");
    require_nonnegative("level_frequency_hz", level_frequency_hz);
    require_positive("Y_max", Y_max);
    if (Y_points < 2) throw InvalidParameter("parameter 'Y_points' must be >= 2");
    require_nonnegative("underdamped_cm_prime", underdamped_cm_prime);
    require_positive("underdamped_Rl", underdamped_Rl);
    require_nonnegative("cubic_c3", cubic_c3);
    require_positive("tuning_Y", tuning_Y);
    require_nonnegative("tuning_f_hz", tuning_f_hz);
    if (tuning_points < 3) throw InvalidParameter("parameter 'tuning_points' must be >= 3");
  }
};

struct RigOutputs {
  rig::RigConstants rig;                // as used for the figures (fitted c'm/fs if a fit was asked)
  rig::RigDerived derived;
  std::vector<rig::PrintedVsComputed> consistency;
  rig::LoadTuning tuning;
  double tuning_linear_Rl = 0, tuning_linear_P = 0;
  std::optional<rig::TransmissibilityFit> fit;
  std::vector<std::filesystem::path> files;
  double seconds = 0;
  std::string summary;                  // human-readable, also printed by nlh-rig
};

namespace rig_detail {
using namespace nlh::rig;

inline std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[std::size_t(i)] = a + (b - a) * i / (n - 1);
  return v;
}
inline std::string fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}
// Figures need plotting accuracy only: the library defaults (rtol 1e-9, settling 1e-8).
inline SteadyStateOptions steady_options() { return SteadyStateOptions{}; }
struct Point {
  double Z = 0, P = 0, stick = 0;
};
template <class Osc>
Point solve(const Osc& osc) {
  const SteadyState s = steady_state(osc, steady_options());
  return {s.Z, s.P_harvest, s.stick_fraction};
}
inline void csv_file(RigOutputs& out, const std::filesystem::path& path, const std::vector<std::string>& meta,
                     const std::vector<std::string>& columns, const std::vector<std::vector<double>>& rows) {
  AtomicFile f(path);
  for (const auto& m : meta) f.stream() << "# " << m << "\n";
  CsvWriter w(f.stream(), columns);
  for (const auto& r : rows) w.row(r);
  f.commit();
  out.files.push_back(path);
}
inline void png_file(RigOutputs& out, const std::filesystem::path& path, const std::vector<Panel>& panels,
                     int width = 0, int height = 480) {
  plot_png(path, panels, width, height);
  out.files.push_back(path);
}

/// The level curves' cases at every Y: time domain (load circuit: paper rig, underdamped variant, each
/// with the cubic damper; open circuit), then first harmonic (open, load).
namespace level_case {
constexpr std::size_t over_load = 0, under_load = 1, over_cubic = 2, under_cubic = 3, open = 4, hb_open = 5,
                      hb_load = 6, count = 7;
}

/// What the figures show, all computed before any file is written.
struct RigFigures {
  std::optional<TransmissibilityData> measured;   // the curve fitted first, if one was given
  RigConstants under;                             // the underdamped variant of Figures 9 and 11
  RigDerived under_derived;
  double f_level = 0, w_level = 0;                // Hz, rad/s: Figures 9-11
  double f_tune = 0, w_tune = 0;                  // Hz, rad/s: the load tuning
  std::vector<double> fig8_f_hz;
  std::vector<Point> fig8;                        // [circuit (open, load)][amplitude][frequency]
  std::vector<double> level_Y;
  std::vector<Point> level;                       // [level_case][Y]
  const Point& at(std::size_t c, std::size_t j) const { return level[c * level_Y.size() + j]; }
};

inline RigConstants frictionless(RigConstants r) {
  r.fs = 0.0;
  return r;
}

/// With a measured transmissibility: fits c'm (and fs) to it; the figures then use the fit.
inline void fit_transmissibility_first(const RigConstants& constants, const RigFigureOptions& opt, RigOutputs& out,
                                       RigFigures& fig) {
  if (!opt.transmissibility_file) return;
  fig.measured = read_transmissibility(*opt.transmissibility_file, opt.fit_fs ? 2 : 1);
  TransmissibilityFitOptions fo;
  fo.fit_fs = opt.fit_fs;
  out.fit = fit_transmissibility(*fig.measured, constants, fo);
  out.rig = out.fit->rig;
}

/// Figure 8: the steady state at every circuit, amplitude and frequency.
inline std::vector<Point> compute_fig8(const RigConstants& r, const RigFigureOptions& opt,
                                       const std::vector<double>& fs) {
  const std::size_t nY8 = opt.fig8_amplitudes.size(), nf = fs.size();
  return parallel_map<Point>(
      2 * nY8 * nf, opt.threads, [] { return 0; },
      [&](int, std::size_t i) {
        const Circuit c = i / (nY8 * nf) == 0 ? Circuit::open : Circuit::load;
        const double Y = opt.fig8_amplitudes[(i / nf) % nY8], f = fs[i % nf];
        return solve(rig_oscillator(r, c, HarmonicBase{Y, 2 * pi * f, 0.0}));
      },
      "fig8");
}

/// Figures 9-11: every level_case at every Y of `Ys`, at w_level.
inline std::vector<Point> compute_level_curves(const RigConstants& r, const RigConstants& under,
                                               const RigFigureOptions& opt, const std::vector<double>& Ys,
                                               double w_level) {
  const std::size_t nY = Ys.size();
  return parallel_map<Point>(
      level_case::count * nY, opt.threads, [] { return 0; },
      [&](int, std::size_t i) -> Point {
        const std::size_t c = i / nY;
        const double Y = Ys[i % nY];
        if (Y == 0.0) return {};
        const HarmonicBase base{Y, w_level, 0.0};
        const CubicViscous cubic{opt.cubic_c3, Power::lost};
        switch (c) {
          case level_case::over_load: return solve(rig_oscillator(r, Circuit::load, base));
          case level_case::under_load: return solve(rig_oscillator(under, Circuit::load, base));
          case level_case::over_cubic: return solve(rig_oscillator_with(r, Circuit::load, base, cubic));
          case level_case::under_cubic: return solve(rig_oscillator_with(under, Circuit::load, base, cubic));
          case level_case::open: return solve(rig_oscillator(r, Circuit::open, base));
          default: {
            const Circuit cc = c == level_case::hb_open ? Circuit::open : Circuit::load;
            const FirstHarmonic fh = solve_first_harmonic(rig_oscillator(r, cc, base));
            return {fh.Z, load_power_harmonic(r, r.Rl, w_level, fh.Z) * (cc == Circuit::load), 0.0};
          }
        }
      },
      "level curves");
}

/// The load tuning: Rl maximising the power in Rl at (tuning_Y, w_tune), and the frictionless closed form.
inline void compute_load_tuning(const RigConstants& r, const RigFigureOptions& opt, double w_tune, RigOutputs& out) {
  LoadTuningOptions lo;
  lo.model = PowerModel::time_domain;
  lo.scan_points = opt.tuning_points;
  lo.tol = 1e-4;
  lo.steady = steady_options();
  out.tuning = optimal_load(r, opt.tuning_Y, w_tune, lo);
  const RigConstants linear = frictionless(r);
  out.tuning_linear_Rl = optimal_load_linear(linear, w_tune);
  out.tuning_linear_P = load_power_linear(linear, opt.tuning_Y, w_tune, out.tuning_linear_Rl);
}

/// Every simulation of the figures; fills the fit, derived quantities and load tuning of `out`.
inline RigFigures compute_rig_figures(const RigConstants& constants, const RigFigureOptions& opt, RigOutputs& out) {
  RigFigures fig;
  fit_transmissibility_first(constants, opt, out, fig);
  const RigConstants& r = out.rig;
  out.derived = derive(r);
  out.consistency = paper_consistency(constants);   // the paper's printed values vs the given constants
  const RigDerived& d = out.derived;
  fig.f_level = opt.level_frequency_hz > 0 ? opt.level_frequency_hz : d.f_n;
  fig.w_level = 2 * pi * fig.f_level;
  fig.under = r;
  fig.under.cm_prime = opt.underdamped_cm_prime;
  fig.under.Rl = opt.underdamped_Rl;
  fig.under_derived = derive(fig.under);
  fig.fig8_f_hz = linspace(opt.f_min_hz, opt.f_max_hz, opt.f_points);
  fig.fig8 = compute_fig8(r, opt, fig.fig8_f_hz);
  fig.level_Y = linspace(0.0, opt.Y_max, opt.Y_points);
  fig.level = compute_level_curves(r, fig.under, opt, fig.level_Y, fig.w_level);
  fig.f_tune = opt.tuning_f_hz > 0 ? opt.tuning_f_hz : d.f_n;
  fig.w_tune = 2 * pi * fig.f_tune;
  compute_load_tuning(r, opt, fig.w_tune, out);
  return fig;
}

/// fit.csv (+ fit.png): the measured transmissibility and the fitted model's.
inline void write_fit(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                      RigOutputs& out) {
  if (!out.fit) return;
  const TransmissibilityData& measured = *fig.measured;
  std::vector<std::vector<double>> rows;
  for (std::size_t i = 0; i < measured.size(); ++i)
    rows.push_back({measured.f_hz[i], measured.Y[i], measured.Z[i], out.fit->Z_model[i],
                    measured.Z[i] / measured.Y[i], out.fit->Z_model[i] / measured.Y[i]});
  csv_file(out, dir / "fit.csv",
           {"figure: fit of c'm to the open-circuit transmissibility " + *opt.transmissibility_file,
            "cm_prime_N_s_per_m: " + fmt("%.6g", out.fit->cm_prime().value)},
           {"f_hz", "Y_m", "Z_measured_m", "Z_model_m", "Z_over_Y_measured", "Z_over_Y_model"}, rows);
  if (!opt.plots) return;
  Series meas{"measured", {}, {}, "points pt 7 ps 0.8 lc rgb 'black'"};
  Series model{"fitted model (exact stick-slip)", {}, {}, "points pt 6 ps 1.4 lc rgb 'red'"};
  for (const auto& row : rows) {
    meas.x.push_back(row[0]);
    meas.y.push_back(row[4]);
    model.x.push_back(row[0]);
    model.y.push_back(row[5]);
  }
  png_file(out, dir / "fit.png",
           // '' is a literal quote inside plot_png's single-quoted gnuplot title
           {Panel{"open-circuit transmissibility fit: c''m = " + fmt("%.4g", out.fit->cm_prime().value) + " +- " +
                      fmt("%.2g", out.fit->cm_prime().standard_error) + " N s/m",
                  "frequency f [Hz]", "|Z/Y|", {meas, model}, false, false, "set key top left"}},
           800, 520);
}

/// fig8.csv (+ fig8.png): transmissibility vs frequency, each circuit a panel.
inline void write_fig8(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                       RigOutputs& out) {
  const RigConstants& r = out.rig;
  const RigDerived& d = out.derived;
  const std::vector<double>& fs = fig.fig8_f_hz;
  const std::size_t nY8 = opt.fig8_amplitudes.size(), nf = fs.size();
  auto linear_T = [&](Circuit c, double w) {
    return r.m * w * w / std::hypot(r.k - d.M * w * w, w * rig_damping(r, c).total());
  };
  std::vector<std::vector<double>> rows;
  std::vector<Panel> panels;
  for (int ci = 0; ci < 2; ++ci) {
    const Circuit c = ci == 0 ? Circuit::open : Circuit::load;
    Panel p{std::string("Fig. 8") + (ci == 0 ? "a" : "b") + ": " + to_string(c) + " circuit (zeta = " +
                fmt("%.2f", ci == 0 ? d.zeta_open : d.zeta_load) + ")",
            "frequency f [Hz]", "|Z/Y|", {}, false, false, "set key top left\nset yrange [0:*]"};
    for (std::size_t k = 0; k < nY8; ++k) {
      const double Y = opt.fig8_amplitudes[k];
      Series s{"Y = " + fmt("%g", Y * 1e3) + " mm, exact stick-slip", {}, {}, "linespoints lw 2 pt 7 ps 0.5"};
      for (std::size_t j = 0; j < nf; ++j) {
        const Point& q = fig.fig8[std::size_t(ci) * nY8 * nf + k * nf + j];
        const double w = 2 * pi * fs[j];
        rows.push_back({fs[j], w, Y, double(ci), q.Z, q.Z / Y, linear_T(c, w), q.stick, q.P});
        s.x.push_back(fs[j]);
        s.y.push_back(q.Z / Y);
      }
      p.series.push_back(s);
    }
    Series lin{"frictionless linear", {}, {}, "lines lw 2 dt 2 lc rgb 'black'"};
    for (double f : linspace(opt.f_min_hz, opt.f_max_hz, 200)) {
      lin.x.push_back(f);
      lin.y.push_back(linear_T(c, 2 * pi * f));
    }
    p.series.push_back(lin);
    panels.push_back(p);
  }
  csv_file(out, dir / "fig8.csv",
           {"figure: 8, transmissibility vs frequency, exact stick-slip steady state",
            "load_circuit: 0 = open, 1 = load (Rl = " + fmt("%g", r.Rl) + " ohm)"},
           {"f_hz", "omega_rad_s", "Y_m", "load_circuit", "Z_m", "Z_over_Y", "Z_over_Y_frictionless",
            "stick_fraction", "P_load_W"},
           rows);
  if (opt.plots) png_file(out, dir / "fig8.png", panels);
}

/// A level curve of one level_case: Z or P (times `scale`) over Y in mm.
inline Series level_series(const RigFigures& fig, std::string title, std::size_t c, bool power, double scale,
                           std::string style) {
  Series s{std::move(title), {}, {}, std::move(style)};
  for (std::size_t j = 0; j < fig.level_Y.size(); ++j) {
    s.x.push_back(fig.level_Y[j] * 1e3);
    s.y.push_back((power ? fig.at(c, j).P : fig.at(c, j).Z) * scale);
  }
  return s;
}
inline std::string level_frequency_title(const RigFigures& fig) { return "f = " + fmt("%.3f", fig.f_level) + " Hz"; }
inline std::string underdamped_meta(const RigFigures& fig) {
  return "underdamped_variant: c'm = " + fmt("%g", fig.under.cm_prime) + " N s/m, Rl = " + fmt("%g", fig.under.Rl) +
         " ohm, zeta_load = " + fmt("%.4f", fig.under_derived.zeta_load);
}

/// One CSV column of the level curves: a quantity of one level_case.
struct LevelColumn {
  std::string name;
  std::size_t curve;      // a level_case
  double Point::*quantity;
};
/// A level-curve CSV: Y_m, then the given columns, one row per Y.
inline void level_csv(RigOutputs& out, const std::filesystem::path& path, const RigFigures& fig,
                      const std::vector<std::string>& meta, const std::vector<LevelColumn>& columns) {
  std::vector<std::string> names{"Y_m"};
  for (const LevelColumn& c : columns) names.push_back(c.name);
  std::vector<std::vector<double>> rows;
  for (std::size_t j = 0; j < fig.level_Y.size(); ++j) {
    std::vector<double> row{fig.level_Y[j]};
    for (const LevelColumn& c : columns) row.push_back(fig.at(c.curve, j).*c.quantity);
    rows.push_back(row);
  }
  csv_file(out, path, meta, names, rows);
}

/// The two rigs of Figures 9 and 11 (load circuit): level_case without and with the cubic damper.
struct RigVariant {
  const char* name;
  std::size_t linear, cubic;
};
inline const RigVariant rig_variants[] = {{"overdamped", level_case::over_load, level_case::over_cubic},
                                          {"underdamped", level_case::under_load, level_case::under_cubic}};

/// Figure 9's columns: Z, P and stick fraction of each variant.
inline std::vector<LevelColumn> fig9_columns() {
  std::vector<LevelColumn> columns;
  for (const RigVariant& v : rig_variants) {
    const std::string name = v.name;
    columns.push_back({"Z_" + name + "_m", v.linear, &Point::Z});
    columns.push_back({"P_load_" + name + "_W", v.linear, &Point::P});
    columns.push_back({"stick_fraction_" + name, v.linear, &Point::stick});
  }
  return columns;
}
/// Figure 11's columns: Z and P of each variant, without and with the cubic damper.
inline std::vector<LevelColumn> fig11_columns() {
  std::vector<LevelColumn> columns;
  for (const RigVariant& v : rig_variants)
    for (const auto& q : {std::make_pair("Z_", &Point::Z), std::make_pair("P_load_", &Point::P)}) {
      const std::string name = q.first + std::string(v.name), unit = q.second == &Point::Z ? "m" : "W";
      columns.push_back({name + "_" + unit, v.linear, q.second});
      columns.push_back({name + "_cubic_" + unit, v.cubic, q.second});
    }
  return columns;
}

/// fig9.csv (+ fig9.png): Z and P vs Y, load circuit, the paper's rig and the underdamped variant.
inline void write_fig9(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                       RigOutputs& out) {
  using namespace level_case;
  level_csv(out, dir / "fig9.csv", fig,
            {"figure: 9, load circuit, exact stick-slip steady state", "frequency_hz: " + fmt("%.6g", fig.f_level),
             underdamped_meta(fig)},
            fig9_columns());
  if (!opt.plots) return;
  const std::string over_t = "overdamped (paper), zeta = " + fmt("%.2f", out.derived.zeta_load);
  const std::string under_t = "underdamped, zeta = " + fmt("%.2f", fig.under_derived.zeta_load);
  const std::string at_f = level_frequency_title(fig);
  const char* under_style = "lines lw 2 dt 4 lc rgb 'red'";
  const char* over_style = "lines lw 2 lc rgb 'blue'";
  png_file(out, dir / "fig9.png",
           {Panel{"Fig. 9a: relative displacement, load circuit, " + at_f, "base amplitude Y [mm]", "Z [mm]",
                  {level_series(fig, under_t, under_load, false, 1e3, under_style),
                   level_series(fig, over_t, over_load, false, 1e3, over_style)},
                  false, false, "set key top left"},
            Panel{"Fig. 9b: power in Rl, load circuit, " + at_f, "base amplitude Y [mm]", "P [W]",
                  {level_series(fig, under_t, under_load, true, 1.0, under_style),
                   level_series(fig, over_t, over_load, true, 1.0, over_style)},
                  false, false, "set key top left"}});
}

/// fig10a.csv, fig10b.csv (+ PNGs): Z vs Y, open and load circuit, time domain and first harmonic.
inline void write_fig10(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                        RigOutputs& out) {
  for (int ci = 0; ci < 2; ++ci) {
    const std::size_t td = ci == 0 ? level_case::open : level_case::over_load;
    const std::size_t hb = ci == 0 ? level_case::hb_open : level_case::hb_load;
    const std::string name = ci == 0 ? "fig10a" : "fig10b";
    level_csv(out, dir / (name + ".csv"), fig,
              {std::string("figure: 10") + (ci == 0 ? "a, open" : "b, load") + " circuit level curve",
               "frequency_hz: " + fmt("%.6g", fig.f_level)},
              {{"Z_time_domain_m", td, &Point::Z}, {"Z_first_harmonic_m", hb, &Point::Z},
               {"stick_fraction", td, &Point::stick}});
    if (!opt.plots) continue;
    png_file(out, dir / (name + ".png"),
             {Panel{std::string("Fig. 10") + (ci == 0 ? "a: open" : "b: load") + " circuit, " +
                        level_frequency_title(fig),
                    "base amplitude Y [mm]", "Z [mm]",
                    {level_series(fig, "exact stick-slip (time domain)", td, false, 1e3, "lines lw 2 lc rgb 'black'"),
                     level_series(fig, "first-harmonic balance", hb, false, 1e3, "points pt 6 ps 1 lc rgb 'red'")},
                    false, false, "set key top left"}},
             800, 520);
  }
}

/// fig11.csv (+ fig11.png): Figure 9 with the cubic damper, both variants.
inline void write_fig11(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                        RigOutputs& out) {
  using namespace level_case;
  level_csv(out, dir / "fig11.csv", fig,
            {"figure: 11, load circuit with a cubic damper c3 z'^3 (lost), exact stick-slip",
             "frequency_hz: " + fmt("%.6g", fig.f_level), "c3_N_s3_per_m3: " + fmt("%g", opt.cubic_c3),
             underdamped_meta(fig)},
            fig11_columns());
  if (!opt.plots) return;
  const std::string c3 = "with c3 = " + fmt("%g", opt.cubic_c3);
  // one panel per variant and quantity: the linear rig against the rig with the cubic damper
  auto panel = [&](const char* title, const char* ylabel, std::size_t linear, std::size_t cubic, bool power) {
    const double scale = power ? 1.0 : 1e3;
    return Panel{title, "Y [mm]", ylabel,
                 {level_series(fig, "linear", linear, power, scale, "lines lw 2 lc rgb 'blue'"),
                  level_series(fig, c3, cubic, power, scale, "lines lw 2 dt 4 lc rgb 'red'")},
                 false, false, "set key top left"};
  };
  png_file(out, dir / "fig11.png",
           {panel("Fig. 11a: Z, overdamped (paper)", "Z [mm]", over_load, over_cubic, false),
            panel("Fig. 11b: P in Rl, overdamped (paper)", "P [W]", over_load, over_cubic, true),
            panel("Fig. 11c: Z, underdamped variant", "Z [mm]", under_load, under_cubic, false),
            panel("Fig. 11d: P in Rl, underdamped variant", "P [W]", under_load, under_cubic, true)},
           2000, 480);
}

/// load_tuning.csv (+ load_tuning.png): P in Rl vs Rl with friction and frictionless.
inline void write_load_tuning(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                              RigOutputs& out) {
  const RigConstants linear = frictionless(out.rig);
  std::vector<std::vector<double>> rows;
  Series sim{"with friction (exact stick-slip)", {}, {}, "linespoints lw 2 pt 7 ps 0.6 lc rgb 'blue'"};
  Series lin{"frictionless linear (closed form)", {}, {}, "lines lw 2 dt 2 lc rgb 'black'"};
  for (const LoadPoint& q : out.tuning.curve) {
    const double Pl = load_power_linear(linear, opt.tuning_Y, fig.w_tune, q.Rl);
    rows.push_back({q.Rl, q.Z, q.P_load, Pl});
    sim.x.push_back(q.Rl);
    sim.y.push_back(q.P_load);
    lin.x.push_back(q.Rl);
    lin.y.push_back(Pl);
  }
  const LoadPoint& best = out.tuning.optimum;
  csv_file(out, dir / "load_tuning.csv",
           {"figure: power in Rl vs Rl, load circuit", "Y_m: " + fmt("%.6g", opt.tuning_Y),
            "frequency_hz: " + fmt("%.6g", fig.f_tune), "optimal_Rl_ohm: " + fmt("%.6g", best.Rl),
            "optimal_P_load_W: " + fmt("%.6g", best.P_load)},
           {"Rl_ohm", "Z_m", "P_load_W", "P_load_frictionless_W"}, rows);
  if (!opt.plots) return;
  Series opt_pt{"optimum " + fmt("%.3g", best.Rl) + " ohm", {best.Rl}, {best.P_load}, "points pt 9 ps 2 lc rgb 'red'"};
  png_file(out, dir / "load_tuning.png",
           {Panel{"Power in Rl, Y = " + fmt("%g", opt.tuning_Y * 1e3) + " mm, f = " + fmt("%.3f", fig.f_tune) + " Hz",
                  "load resistance Rl [ohm]", "P in Rl [W]", {sim, lin, opt_pt}, true, false,
                  "set key top right\nset yrange [0:*]"}},
           800, 520);
}

inline nlohmann::json constants_json(const RigConstants& r) {
  return {{"m_kg", r.m}, {"lead_m", r.lead}, {"reflected_inertia_kg_m2", r.reflected_inertia},
          {"reflected_inertia_note", "J_bs + J_g + J_c, not printed in the paper: chosen so M = 12.84 kg"},
          {"k_N_per_m", r.k},
          {"Kt_N_m_per_A", r.Kt}, {"Ri_ohm", r.Ri}, {"Rl_ohm", r.Rl}, {"alpha", r.alpha},
          {"cm_prime_N_s_per_m", r.cm_prime}, {"fs_N", r.fs}};
}
inline nlohmann::json derived_json(const RigDerived& d) {
  return {{"effective_mass_kg", d.M}, {"reflected_mass_kg", d.reflected_mass},
          {"electrical_damping_N_s_per_m", d.c_electrical},
          {"electrical_damping_in_load_N_s_per_m", d.c_electrical_load},
          {"electrical_damping_in_internal_resistance_N_s_per_m", d.c_electrical_internal},
          {"mechanical_damping_N_s_per_m", d.c_mechanical},
          {"mechanical_damping_rotational_N_m_s_per_rad", d.c_mechanical_rotational},
          {"total_damping_load_circuit_N_s_per_m", d.c_total_load},
          {"total_damping_open_circuit_N_s_per_m", d.c_mechanical}, {"critical_damping_N_s_per_m", d.c_critical},
          {"damping_ratio_open", d.zeta_open}, {"damping_ratio_load", d.zeta_load},
          {"natural_frequency_rad_s", d.omega_n}, {"natural_frequency_hz", d.f_n}};
}
inline nlohmann::json load_tuning_json(const RigOutputs& out, const RigFigures& fig, const RigFigureOptions& opt) {
  return {{"Y_m", opt.tuning_Y},
          {"frequency_hz", fig.f_tune},
          {"model", "periodic steady state, exact stick-slip, with friction and mechanical damping"},
          {"optimal_Rl_ohm", out.tuning.optimum.Rl},
          {"optimal_P_load_W", out.tuning.optimum.P_load},
          {"optimal_Z_m", out.tuning.optimum.Z},
          {"evaluations", out.tuning.evaluations},
          {"frictionless_linear_optimal_Rl_ohm", out.tuning_linear_Rl},
          {"frictionless_linear_optimal_P_load_W", out.tuning_linear_P}};
}
inline nlohmann::json consistency_json(const std::vector<PrintedVsComputed>& consistency) {
  nlohmann::json mism = nlohmann::json::array();
  for (const auto& p : consistency)
    mism.push_back({{"quantity", p.quantity}, {"unit", p.unit}, {"printed", p.printed}, {"computed", p.computed},
                    {"relative_difference", p.relative_difference}, {"agrees_at_printed_precision", p.agrees},
                    {"library_uses", p.used}});
  return mism;
}
inline nlohmann::json fit_json(const TransmissibilityFit& fit, const std::string& file) {
  nlohmann::json ps = nlohmann::json::array();
  for (const auto& p : fit.parameters)
    ps.push_back({{"name", p.name}, {"value", p.value}, {"standard_error", p.standard_error}, {"ci_low", p.ci_low},
                  {"ci_high", p.ci_high}});
  return {{"file", file}, {"parameters", ps}, {"confidence", fit.confidence}, {"points", fit.points},
          {"rms_residual_Z_over_Y", fit.rms_residual}, {"residual_sd_Z_over_Y", fit.residual_sd},
          {"evaluations", fit.evaluations}};
}

/// rig.json: the constants, derived quantities, load tuning, the paper's printed values, the figures'
/// settings and the fit.
inline void write_rig_json(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                           RigOutputs& out) {
  nlohmann::json j;
  j["constants"] = constants_json(out.rig);
  j["derived"] = derived_json(out.derived);
  j["load_tuning"] = load_tuning_json(out, fig, opt);
  j["paper_printed_vs_computed"] = consistency_json(out.consistency);
  j["figures"] = {{"level_frequency_hz", fig.f_level},
                  {"underdamped_cm_prime_N_s_per_m", fig.under.cm_prime},
                  {"underdamped_Rl_ohm", fig.under.Rl},
                  {"underdamped_damping_ratio_load", fig.under_derived.zeta_load},
                  {"cubic_c3_N_s3_per_m3", opt.cubic_c3},
                  {"fig8_amplitudes_m", opt.fig8_amplitudes}};
  if (out.fit) j["transmissibility_fit"] = fit_json(*out.fit, *opt.transmissibility_file);
  write_file_atomically(dir / "rig.json", j.dump(2) + "\n");
  out.files.push_back(dir / "rig.json");
}

/// The human-readable summary nlh-rig prints.
inline std::string rig_summary(const std::filesystem::path& dir, const RigFigures& fig, const RigFigureOptions& opt,
                               const RigOutputs& out) {
  const RigDerived& d = out.derived;
  std::ostringstream s;
  s << "ball-screw rig (Sections 3-4)\n"
    << "  effective mass M            " << fmt("%.4f", d.M) << " kg\n"
    << "  electrical damping (eq. 12) " << fmt("%.2f", d.c_electrical) << " N s/m  (in Rl "
    << fmt("%.2f", d.c_electrical_load) << ", in Ri " << fmt("%.2f", d.c_electrical_internal) << ")\n"
    << "  mechanical damping c'm      " << fmt("%.2f", d.c_mechanical) << " N s/m\n"
    << "  total damping c_g (load)    " << fmt("%.2f", d.c_total_load) << " N s/m\n"
    << "  natural frequency           " << fmt("%.4f", d.f_n) << " Hz (" << fmt("%.4f", d.omega_n) << " rad/s)\n"
    << "  damping ratio open / load   " << fmt("%.4f", d.zeta_open) << " / " << fmt("%.4f", d.zeta_load) << "\n"
    << "  printed vs computed:\n";
  for (const auto& p : out.consistency)
    s << "    " << p.quantity << ": printed " << fmt("%g", p.printed) << ", computed " << fmt("%.4g", p.computed)
      << " " << p.unit << (p.agrees ? "  (agrees)" : "  (MISMATCH " + fmt("%+.1f", 100 * p.relative_difference) + " %)")
      << "\n";
  s << "  optimal load at Y = " << fmt("%g", opt.tuning_Y) << " m, f = " << fmt("%.4f", fig.f_tune)
    << " Hz: Rl = " << fmt("%.4g", out.tuning.optimum.Rl) << " ohm, P = " << fmt("%.4g", out.tuning.optimum.P_load)
    << " W (frictionless linear: Rl = " << fmt("%.4g", out.tuning_linear_Rl) << " ohm, P = "
    << fmt("%.4g", out.tuning_linear_P) << " W)\n";
  if (out.fit)
    for (const auto& p : out.fit->parameters)
      s << "  fit: " << p.name << " = " << fmt("%.5g", p.value) << " +- " << fmt("%.3g", p.standard_error) << " ("
        << fmt("%g", 100 * out.fit->confidence) << " % CI " << fmt("%.5g", p.ci_low) << " .. "
        << fmt("%.5g", p.ci_high) << "), rms residual in |Z/Y| " << fmt("%.3g", out.fit->rms_residual) << "\n";
  s << "  wrote " << out.files.size() << " files to " << dir.string() << " in " << fmt("%.1f", out.seconds)
    << " s\n";
  return s.str();
}
}  // namespace rig_detail

/// Writes fig8.csv, fig9.csv, fig10a.csv, fig10b.csv, fig11.csv, load_tuning.csv, fit.csv if a
/// transmissibility fit was asked (+ a PNG each unless opt.plots is false), and rig.json into `dir`.
/// With a fit, the figures use the fitted c'm (and fs): the paper's workflow. Every simulation runs
/// before the first file is written.
inline RigOutputs write_rig_outputs(const std::filesystem::path& dir, const rig::RigConstants& constants,
                                    const RigFigureOptions& opt = {}) {
  const auto start = std::chrono::steady_clock::now();
  constants.validate();
  opt.validate();
  ensure_directory(dir);
  RigOutputs out;
  out.rig = constants;
  const rig_detail::RigFigures fig = rig_detail::compute_rig_figures(constants, opt, out);
  rig_detail::write_fit(dir, fig, opt, out);
  rig_detail::write_fig8(dir, fig, opt, out);
  rig_detail::write_fig9(dir, fig, opt, out);
  rig_detail::write_fig10(dir, fig, opt, out);
  rig_detail::write_fig11(dir, fig, opt, out);
  rig_detail::write_load_tuning(dir, fig, opt, out);
  rig_detail::write_rig_json(dir, fig, opt, out);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.summary = rig_detail::rig_summary(dir, fig, opt, out);
  return out;
}

}  // namespace nlh::app
