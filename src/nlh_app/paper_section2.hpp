// nlh-paper, Section 2: Tables 3 and 4, Figures 2-5 and where first-harmonic HB is wrong.
//
// Every curve is computed by each method side by side on the same grid:
// first-harmonic HB (the paper's eq. 5), multi-harmonic HB with exact stick-slip
// friction (dynamic Lagrangian) and time integration with exact stick-slip (the
// reference; the paper used ode45 with sgn -> tanh). Fig 2/3 share
// one frequency sweep per model (Y = Ymax), Fig 4/5 one level sweep (w = wn).
// The figures use the unrounded calibration (so every model passes exactly
// through Zmax at (wn, Ymax)); the tables also show the paper's rounded inputs.
#pragma once
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlharvest/paper/calibration.hpp>

#include "atomic_file.hpp"
#include "csv.hpp"
#include "parallel.hpp"
#include "plot.hpp"
#include "sweep.hpp"

namespace nlh::app {

/// Options shared by every nlh-paper job (Section 2 here; the rig sections add theirs).
struct PaperOptions {
  unsigned threads = default_threads();
  int frequency_points = 146;  // Omega grid of Fig 2/3 (0.1 .. 3.0)
  int level_points = 100;      // Y grid of Fig 4/5 (Ymax/100 .. Ymax), refined near the friction thresholds
  int harmonics = 15;          // H of the multi-harmonic HB curves (exact stick-slip friction)
  double Omega_min = 0.1, Omega_max = 3.0;
  SweepAccuracy accuracy{1e-7, 1e-6};  // time integration: ample for plots and the error table
  void validate() const {
    if (threads < 1) throw InputError("--threads: must be >= 1");
    if (frequency_points < 2) throw InputError("--frequency-points: must be >= 2");
    if (level_points < 2) throw InputError("--level-points: must be >= 2");
    if (harmonics < 1 || harmonics > 1000) throw InputError("--harmonics: must be from 1 to 1000");
  }
};

namespace section2 {

/// The sweep oscillator of one paper model (k = m wn^2, no cubic stiffness).
inline SweepOscillator oscillator_of(const paper::Section2Parameters& p, const paper::Model& model) {
  ModelFlags f;
  f.mass = p.m;
  f.stiffness = p.k();
  f.c1 = model.c1;
  f.c3 = model.c3;
  f.fs = model.fs;
  f.c1_role = model.c1_power() == Power::lost ? "lost" : "harvested";
  return make_oscillator(f);
}

/// One method's results for one model: the frequency sweep and the level sweep.
struct Curves {
  std::vector<SweepPoint> frequency, level;
};

struct MethodRun {
  std::string key, label;  // "hb" / "first-harmonic HB", ...
  Method method;
  std::string style;       // gnuplot style (colour added per model)
  std::vector<Curves> models;  // one per model, in paper order
  double seconds = 0;          // time the method's sweeps took
};

inline std::string fixed(double x, int decimals) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << x;
  return o.str();
}
inline std::string percent(double rel) {
  if (!std::isfinite(rel)) return "n/a";
  std::ostringstream o;
  o << std::showpos << std::fixed << std::setprecision(std::abs(rel) < 0.001 ? 3 : (std::abs(rel) < 0.1 ? 2 : 1))
    << 100.0 * rel << "%";
  return o.str();
}
/// Signed relative error of an approximation against the exact value; -1 when the
/// approximation misses motion that exists, 0 when both are at rest.
inline double relative_error(double approx, double exact) {
  if (exact == 0.0) return approx == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  return (approx - exact) / exact;
}

inline const char* colour(int model) {
  static const char* c[] = {"#1f77b4", "#d62728", "#2ca02c"};  // linear, cubic, polynomial
  return c[model % 3];
}

/// Writes the tables (CSV) and prints them (Markdown) to `out`.
inline void tables(const std::filesystem::path& dir, const paper::Section2Parameters& p, std::ostream& out) {
  const paper::SixModels printed = paper::calibrate(p, paper::paper_printed_inputs(p));
  const paper::SixModels exact = paper::calibrate(p, paper::exact_inputs(p));
  // The values printed in the paper, for comparison only (never used for computing).
  const double paper_c1[6] = {1.55, 0, 0.77, 1.347, 0, 0.77};
  const double paper_c3[6] = {0, 0.052, 0.0263, 0, 0.046, 0.0195};
  const int c1_decimals[6] = {2, 0, 2, 3, 0, 2}, c3_decimals[6] = {0, 3, 4, 0, 3, 4};
  for (int table = 0; table < 2; ++table) {
    const std::string name = table == 0 ? "table3" : "table4";
    std::ostringstream csv;
    csv << "model,c1_Ns_per_m,c3_Ns3_per_m3,fs_N,c1_unrounded_Ns_per_m,c3_unrounded_Ns3_per_m3,"
           "c1_paper_Ns_per_m,c3_paper_Ns3_per_m3\n";
    csv << std::setprecision(10);
    out << "\nTable " << (table == 0 ? 3 : 4) << ": damping coefficients - "
        << (table == 0 ? "no friction" : "with friction") << " (from c1eq = " << paper::paper_printed_inputs(p).c1eq
        << " N s/m as printed; unrounded c1eq = " << fixed(p.c1eq(), 4) << ")\n\n";
    out << "| Model | c1 [N s/m] | c3 [N s^3/m^3] | fs [N] | paper c1 | paper c3 | unrounded c1 | unrounded c3 |\n";
    out << "|---|---|---|---|---|---|---|---|\n";
    for (int i = 3 * table; i < 3 * table + 3; ++i) {
      const paper::Model& m = printed[i];
      csv << '"' << m.name() << "\"," << m.c1 << ',' << m.c3 << ',' << m.fs << ',' << exact[i].c1 << ','
          << exact[i].c3 << ',' << paper_c1[i] << ',' << paper_c3[i] << '\n';
      auto show = [](double v, int d) { return v == 0.0 ? std::string("0") : fixed(v, d); };
      out << "| " << m.name() << " | " << show(m.c1, c1_decimals[i]) << " | " << show(m.c3, c3_decimals[i])
          << " | " << fixed(m.fs, 0) << " | " << show(paper_c1[i], c1_decimals[i]) << " | "
          << show(paper_c3[i], c3_decimals[i]) << " | " << fixed(exact[i].c1, 4) << " | " << fixed(exact[i].c3, 5)
          << " |\n";
    }
    write_file_atomically(dir / (name + ".csv"), csv.str());
  }
}

/// The friction thresholds at resonance: where the exact motion breaks away (m wn^2 Y = fs) and
/// where first-harmonic HB starts to move (m wn^2 Y = 4 fs / pi).
struct Thresholds {
  double exact = 0, hb = 0;   // m, base amplitudes
};
inline Thresholds thresholds(const paper::Section2Parameters& p) {
  return {p.fs / (p.m * p.wn * p.wn), 4 * p.fs / (pi * p.m * p.wn * p.wn)};
}

/// Section 2's models, grids and every method's sweeps over them.
struct Section2 {
  paper::Section2Parameters p;
  paper::SixModels models;
  std::vector<double> Omegas, Ys;   // Fig 2/3 (at Ymax) and Fig 4/5 (at wn)
  std::vector<MethodRun> runs;      // first-harmonic HB, time integration (exact), multi-harmonic HB
  std::vector<std::string> short_labels;
  std::string H;                    // harmonics of the multi-harmonic HB, as text
  const MethodRun& hb() const { return runs[0]; }
  const MethodRun& exact() const { return runs[1]; }
  const MethodRun& mhb() const { return runs[2]; }
};

/// The Omega grid of Fig 2/3 and the Y grid of Fig 4/5.
inline void section2_grids(const PaperOptions& opt, Section2& s) {
  const paper::Section2Parameters& p = s.p;
  s.Omegas.resize(std::size_t(opt.frequency_points));
  s.Ys.resize(std::size_t(opt.level_points));
  for (std::size_t i = 0; i < s.Omegas.size(); ++i)
    s.Omegas[i] = opt.Omega_min + (opt.Omega_max - opt.Omega_min) * double(i) / double(s.Omegas.size() - 1);
  for (std::size_t i = 0; i < s.Ys.size(); ++i)
    s.Ys[i] = p.Ymax * (0.01 + 0.99 * double(i) / double(s.Ys.size() - 1));
  // Refine between the exact breakaway and the HB threshold, where the two methods differ most
  // and a uniform grid has only a few points.
  const Thresholds th = thresholds(p);
  const int extra = std::max(8, opt.level_points / 3);
  for (int i = 0; i < extra; ++i)
    s.Ys.push_back(0.9 * th.exact + (1.3 * th.hb - 0.9 * th.exact) * double(i) / double(extra - 1));
  std::sort(s.Ys.begin(), s.Ys.end());
  s.Ys.erase(std::unique(s.Ys.begin(), s.Ys.end()), s.Ys.end());
}

/// Every method's frequency and level sweep of every model.
inline void run_section2_sweeps(const PaperOptions& opt, Section2& s) {
  using clock = std::chrono::steady_clock;
  const paper::Section2Parameters& p = s.p;
  for (MethodRun& run : s.runs) {
    const auto t0 = clock::now();
    for (const paper::Model& model : s.models) {
      const SweepOscillator base = oscillator_of(p, model);
      std::vector<std::pair<double, double>> fw, lw;
      for (double o : s.Omegas) fw.emplace_back(o * p.wn, p.Ymax);
      for (double y : s.Ys) lw.emplace_back(p.wn, y);
      Curves c;
      const std::string label = run.key + " " + model.key();
      c.frequency = run_sweep(base, fw, run.method, opt.threads, opt.accuracy, label.c_str());
      c.level = run_sweep(base, lw, run.method, opt.threads, opt.accuracy, label.c_str());
      run.models.push_back(std::move(c));
    }
    run.seconds = std::chrono::duration<double>(clock::now() - t0).count();
  }
}

inline Section2 compute_section2(const PaperOptions& opt) {
  Section2 s;
  s.models = paper::calibrate(s.p, paper::exact_inputs(s.p));
  section2_grids(opt, s);
  s.H = std::to_string(opt.harmonics);
  s.runs.push_back({"hb", "first-harmonic HB", parse_method("", "hb"), "lines lw 2", {}, 0.0});
  s.runs.push_back({"time", "time integration (exact stick-slip)", parse_method("", "time:exact"),
                    "points pt 6 ps 0.6", {}, 0.0});
  s.runs.push_back({"mhb" + s.H, "multi-harmonic HB (H = " + s.H + ")", parse_method("", "hb:H=" + s.H),
                    "lines dt 2 lw 2", {}, 0.0});
  s.short_labels = {"HB", "time (exact)", "HB, H = " + s.H};
  run_section2_sweeps(opt, s);
  return s;
}

/// The compact table of where first-harmonic HB is wrong, over Omega or over Y, at round points
/// (computed afresh, not read off the grids); only the friction models (3..5) are filled.
struct ErrorTable {
  bool level = false;
  std::vector<std::pair<double, double>> wY;
  std::vector<std::vector<SweepPoint>> hb, exact, mhb;   // per model
};

inline ErrorTable compute_error_table(const Section2& s, bool level, const PaperOptions& opt) {
  const paper::Section2Parameters& p = s.p;
  const Thresholds th = thresholds(p);
  ErrorTable t;
  t.level = level;
  if (level)
    for (double y : {1.05 * th.exact, 0.5 * (th.exact + th.hb), 0.99 * th.hb, 1.1 * th.hb, 1.5 * th.hb, 0.1, p.Ymax})
      t.wY.emplace_back(p.wn, y);
  else
    for (double o : {0.2, 0.3, 0.5, 0.7, 0.9, 1.0, 1.2, 1.5, 2.0, 3.0}) t.wY.emplace_back(o * p.wn, p.Ymax);
  t.hb.resize(6);
  t.exact.resize(6);
  t.mhb.resize(6);
  for (std::size_t i = 3; i < 6; ++i) {
    const SweepOscillator base = oscillator_of(p, s.models[i]);
    t.hb[i] = run_sweep(base, t.wY, s.hb().method, opt.threads, opt.accuracy, "hb error table");
    t.exact[i] = run_sweep(base, t.wY, s.exact().method, opt.threads, opt.accuracy, "hb error table");
    t.mhb[i] = run_sweep(base, t.wY, s.mhb().method, opt.threads, opt.accuracy, "hb error table");
  }
  return t;
}

inline void print_parameters(const paper::Section2Parameters& p, std::ostream& out) {
  out << "# Section 2: nonlinear damping with and without Coulomb friction\n";
  out << "\nParameters: m = " << p.m << " kg, wn = 2 pi rad/s, k = m wn^2 = 4 pi^2 = " << fixed(p.k(), 3)
      << " N/m, Ymax = " << p.Ymax << " m, Zmax = " << p.Zmax << " m, fs = " << p.fs << " N.\n";
  const auto readings = paper::stiffness_consistency(p);
  out << "Stiffness check: the paper prints k = 4 pi N/m; with k = 4 pi (= " << fixed(readings[0].k, 3)
      << " N/m) wn = " << fixed(readings[0].wn, 3) << " rad/s and c1eq = m wn Ymax / Zmax = "
      << fixed(readings[0].c1eq, 3) << " N s/m, and the printed linear model reaches only Z = "
      << fixed(readings[0].Z_at_2pi, 3) << " m at w = 2 pi; with k = 4 pi^2 (= " << fixed(readings[1].k, 3)
      << " N/m) c1eq = " << fixed(readings[1].c1eq, 4) << " N s/m (printed 1.55) and Z = "
      << fixed(readings[1].Z_at_2pi, 3) << " m. Tables 3 and 4 imply k = 4 pi^2 N/m.\n";
}

inline void print_calibration_rule(const paper::Section2Parameters& p, std::ostream& out) {
  out << "\nRule that reproduces the printed tables: every model spends the equivalent damping c1eq (rounded to "
         "1.55) at Zmax; friction takes 4 fs / (pi wn Zmax) = "
      << fixed(4 * p.fs / (pi * p.wn * p.Zmax), 4)
      << " N s/m of it; the polynomial models keep c1 = 0.77 (half the unrounded c1eq, to two digits) with and "
         "without friction and give the rest to c3 (eq. 8: 3/4 c3 wn^2 Zmax^2).\n";
}

/// What Fig 2-5 plot: one quantity of the sweeps, over Omega at Ymax or over Y at resonance.
struct Quantity {
  std::string fig, column, ylabel;
  bool level;  // over Y at resonance (else over Omega at Ymax)
  std::function<double(const SweepPoint&)> value;
};
inline std::vector<Quantity> figure_quantities() {
  return {{"fig2", "Z_over_Y", "|Z/Y|", false, [](const SweepPoint& s) { return s.Z / s.Y; }},
          {"fig3", "P_harvest_W", "average harvested power P [W]", false,
           [](const SweepPoint& s) { return s.P_harvest; }},
          {"fig4", "Z_m", "relative displacement Z [m]", true, [](const SweepPoint& s) { return s.Z; }},
          {"fig5", "P_harvest_W", "average harvested power P [W]", true,
           [](const SweepPoint& s) { return s.P_harvest; }}};
}

/// One panel of a figure (0: no friction, 1: with friction): writes its CSV <fig>a/b.csv, returns its plot.
inline Panel write_figure_panel(const std::filesystem::path& dir, const Section2& s, const Quantity& q, int panel) {
  const std::string name = q.fig + (panel == 0 ? "a" : "b");
  std::vector<std::string> columns = {q.level ? "Y_m" : "Omega"};
  std::vector<const std::vector<SweepPoint>*> data;
  Panel pl;
  pl.title = "(" + std::string(panel == 0 ? "a" : "b") + ") " + (panel == 0 ? "no Coulomb friction" : "Coulomb friction fs = 1 N");
  pl.xlabel = q.level ? "base amplitude Y [m]" : "{/Symbol W} = {/Symbol w}/{/Symbol w}_n";
  pl.ylabel = q.ylabel;
  // room above the curves for the key
  pl.extra = std::string(q.level ? "set key top left" : "set key top right") +
             " font ',10' spacing 0.9\nset offsets graph 0, graph 0, graph 0.3, graph 0\nset yrange [0:*]\n";
  for (int i = 3 * panel; i < 3 * panel + 3; ++i)
    for (std::size_t r = 0; r < s.runs.size(); ++r) {
      const MethodRun& run = s.runs[r];
      const auto& pts = q.level ? run.models[std::size_t(i)].level : run.models[std::size_t(i)].frequency;
      columns.push_back(q.column + "_" + s.models[std::size_t(i)].key() + "_" + run.key);
      data.push_back(&pts);
      Series series;
      series.title = s.models[std::size_t(i)].name() + ": " + s.short_labels[r];
      for (const SweepPoint& pt : pts) {
        series.x.push_back(q.level ? pt.Y : pt.Omega);
        series.y.push_back(q.value(pt));
      }
      series.style = run.style + " lc rgb '" + colour(i) + "'";
      pl.series.push_back(std::move(series));
    }
  std::ostringstream text;
  CsvWriter csv(text, columns);
  for (std::size_t r = 0; r < data.front()->size(); ++r) {
    std::vector<double> row = {q.level ? (*data.front())[r].Y : (*data.front())[r].Omega};
    for (const auto* d : data) row.push_back(q.value((*d)[r]));
    csv.row(row);
  }
  write_file_atomically(dir / (name + ".csv"), text.str());
  return pl;
}

/// fig2a..fig5b.csv and fig2..fig5.png.
inline void write_figures(const std::filesystem::path& dir, const Section2& s) {
  for (const Quantity& q : figure_quantities())
    plot_png(dir / (q.fig + ".png"), {write_figure_panel(dir, s, q, 0), write_figure_panel(dir, s, q, 1)}, 1400, 560);
}

/// hb_error.csv: per grid point (frequency sweep, then level sweep) and model, the HB errors.
inline void write_hb_error_csv(const std::filesystem::path& dir, const Section2& s) {
  const MethodRun &hb = s.hb(), &exact = s.exact(), &mhb = s.mhb();
  std::vector<std::string> columns = {"Omega", "Y_m"};
  for (const paper::Model& m : s.models) {
    columns.push_back("Z_rel_error_" + m.key());
    columns.push_back("P_rel_error_" + m.key());
    columns.push_back("stick_fraction_exact_" + m.key());
    // amplitudes too: where the exact motion is at rest a relative error of tanh HB is undefined
    columns.push_back("Z_m_exact_" + m.key());
    columns.push_back("Z_m_hb_" + m.key());
    columns.push_back("Z_m_" + mhb.key + "_" + m.key());
    columns.push_back("Z_rel_error_" + mhb.key + "_" + m.key());
    columns.push_back("P_rel_error_" + mhb.key + "_" + m.key());
    columns.push_back("stick_fraction_" + mhb.key + "_" + m.key());
  }
  std::ostringstream text;
  CsvWriter csv(text, columns);
  for (bool level : {false, true}) {
    auto sweep = [level](const MethodRun& run, std::size_t i) -> const std::vector<SweepPoint>& {
      return level ? run.models[i].level : run.models[i].frequency;
    };
    for (std::size_t r = 0; r < sweep(exact, 0).size(); ++r) {
      std::vector<double> row = {sweep(exact, 0)[r].Omega, sweep(exact, 0)[r].Y};
      for (std::size_t i = 0; i < s.models.size(); ++i) {
        const SweepPoint &a = sweep(hb, i)[r], &e = sweep(exact, i)[r], &h = sweep(mhb, i)[r];
        for (double v : {relative_error(a.Z, e.Z), relative_error(a.P_harvest, e.P_harvest), e.stick_fraction, e.Z,
                         a.Z, h.Z, relative_error(h.Z, e.Z), relative_error(h.P_harvest, e.P_harvest),
                         h.stick_fraction})
          row.push_back(v);
      }
      csv.row(row);
    }
  }
  write_file_atomically(dir / "hb_error.csv", text.str());
}

/// The gnuplot ranges, key and (over Y) threshold markers of an hb_error.png panel.
inline std::string hb_error_panel_extra(const paper::Section2Parameters& p, bool level) {
  std::ostringstream extra;
  extra << "set yrange [-105:60]\nset key bottom right font ',10'\n";
  if (!level) return extra.str();
  const Thresholds th = thresholds(p);
  extra << "set xrange [0.002:0.3]\n";
  extra << "set arrow from " << th.exact << ",-105 to " << th.exact << ",60 nohead dt 3 lc rgb 'gray30'\n";
  extra << "set arrow from " << th.hb << ",-105 to " << th.hb << ",60 nohead dt 2 lc rgb 'gray30'\n";
  extra << "set label 'm{/Symbol w}^2Y = fs' at " << th.exact << ",50 right offset -0.5,0\n";
  extra << "set label 'HB threshold 4fs/{/Symbol p}' at " << th.hb << ",40 left offset 0.5,0\n";
  return extra.str();
}

/// hb_error.png: the HB errors in Z and P of the friction models, over Omega and over Y.
inline void plot_hb_error(const std::filesystem::path& dir, const Section2& s) {
  std::vector<Panel> panels(2);
  for (int level = 0; level < 2; ++level) {
    Panel& pl = panels[std::size_t(level)];
    pl.title = level ? "(b) over Y at resonance, with friction" : "(a) over {/Symbol W} at Y = Ymax, with friction";
    pl.xlabel = level ? "base amplitude Y [m]" : "{/Symbol W} = {/Symbol w}/{/Symbol w}_n";
    pl.ylabel = "HB error relative to exact time integration [%]";
    pl.logx = level;  // over Y: spreads out the region between the two thresholds
    pl.extra = hb_error_panel_extra(s.p, level);
    for (std::size_t i = 3; i < 6; ++i)
      for (int quantity = 0; quantity < 2; ++quantity) {
        Series series;
        series.title = s.models[i].name() + (quantity ? ": P" : ": Z");
        const auto& a = level ? s.hb().models[i].level : s.hb().models[i].frequency;
        const auto& e = level ? s.exact().models[i].level : s.exact().models[i].frequency;
        for (std::size_t r = 0; r < a.size(); ++r) {
          series.x.push_back(level ? a[r].Y : a[r].Omega);
          series.y.push_back(100.0 * relative_error(quantity ? a[r].P_harvest : a[r].Z, quantity ? e[r].P_harvest : e[r].Z));
        }
        series.style = std::string(quantity ? "lines dt 2 lw 2" : "lines lw 2") + " lc rgb '" + colour(int(i)) + "'";
        pl.series.push_back(std::move(series));
      }
  }
  plot_png(dir / "hb_error.png", panels, 1400, 560);
}

/// One error table in Markdown: header, then a row per point with Z, P and H = .. Z errors and stick.
inline void error_table_markdown(const Section2& s, const ErrorTable& t, std::ostream& md) {
  const paper::Section2Parameters& p = s.p;
  const Thresholds th = thresholds(p);
  md << (t.level ? "\nOver Y at resonance (Omega = 1); m wn^2 Y = fs at Y = " + fixed(th.exact, 4) +
                       " m, HB threshold 4 fs/pi at Y = " + fixed(th.hb, 4) + " m:\n\n"
                 : "Over Omega at Y = Ymax = 0.246 m:\n\n");
  md << (t.level ? "| Y [m] |" : "| Omega |");
  for (std::size_t i = 3; i < 6; ++i) md << " " << s.models[i].name() << ": Z | P | H = " << s.H << " Z | stick |";
  md << "\n|---|";
  for (int i = 3; i < 6; ++i) md << "---|---|---|---|";
  md << "\n";
  for (std::size_t r = 0; r < t.wY.size(); ++r) {
    md << "| " << (t.level ? fixed(t.wY[r].second, 4) : fixed(t.wY[r].first / p.wn, 1)) << " |";
    for (std::size_t i = 3; i < 6; ++i) {
      const SweepPoint &a = t.hb[i][r], &e = t.exact[i][r], &h = t.mhb[i][r];
      if (e.Z == 0.0) {
        // exact motion at rest: first-harmonic HB is at rest too below its higher threshold,
        // and exact-friction multi-harmonic HB holds the mass (or says how far it creeps)
        md << " rest | rest | " << (h.moving ? "moves" : "rest") << " | 1.00 |";
        continue;
      }
      md << " " << percent(relative_error(a.Z, e.Z)) << " | " << percent(relative_error(a.P_harvest, e.P_harvest))
         << " | " << percent(relative_error(h.Z, e.Z)) << " | " << fixed(e.stick_fraction, 2) << " |";
    }
    md << "\n";
  }
}

/// hb_error.md: both error tables with their legend.
inline std::string hb_error_markdown(const Section2& s, const std::vector<ErrorTable>& tables) {
  std::ostringstream md;
  md << "HB = first-harmonic harmonic balance (the paper's eq. 5); exact = time integration with exact stick-slip. "
        "Signed relative error of HB in Z and in the average harvested power P; -100% means HB predicts no motion "
        "where the exact motion sticks and slips. 'H = " + s.H + " Z': the same for multi-harmonic HB with " + s.H +
        " harmonics and exact stick-slip friction (dynamic Lagrangian), for comparison.\n\n";
  for (const ErrorTable& t : tables) error_table_markdown(s, t, md);
  md << "\n('stick' = fraction of the period the exact motion spends stuck; 'rest' = first-harmonic HB and the "
        "exact motion both at rest.)\n";
  return md.str();
}

/// The model that harvests the most at Y = Ymax/4 (resonance) among no-friction (0) or friction (1) models.
inline std::string most_harvesting_model(const Section2& s, int panel) {
  std::size_t arg = 0;
  double best_P = -1;
  for (int i = 3 * panel; i < 3 * panel + 3; ++i) {
    const double P = s.exact().models[std::size_t(i)].level[s.Ys.size() / 4].P_harvest;
    if (P > best_P) best_P = P, arg = std::size_t(i);
  }
  return s.models[arg].name();
}

inline void print_summary(const Section2& s, const PaperOptions& opt, const std::filesystem::path& dir,
                          double seconds, std::ostream& out) {
  const Thresholds th = thresholds(s.p);
  out << "\n## Summary\n\n";
  out << "- All six models reach Z = Zmax = 1 m at (wn, Ymax) by construction (first-harmonic HB); exact time "
         "integration there gives Z =";
  for (std::size_t i = 0; i < s.models.size(); ++i)
    out << (i ? ", " : " ") << fixed(s.exact().models[i].level.back().Z, 4) << " (" << s.models[i].name() << ")";
  out << " m.\n";
  const std::string best0 = most_harvesting_model(s, 0), best1 = most_harvesting_model(s, 1);
  out << "- At Y = Ymax/4 (resonance) the most harvested power comes from: " << best0 << " (no friction), " << best1
      << " (with friction)"
      << (best0 == "Cubic" && best1 == "Cub + Coulomb" ? ", as the paper reports (cubic damping is the most efficient)"
                                                      : ", which differs from the paper (it reports the cubic model)")
      << ".\n";
  out << "- Coulomb loss: the library computes P_loss = 2 fs Z w / pi, the value of the integral in eq. 7; eq. 7 "
         "prints 4 fs Z w / pi, a factor 2 too large.\n";
  out << "- With friction, HB has no motion below m w^2 Y = 4 fs / pi, but the exact motion starts (stick-slip) "
         "at m w^2 Y = fs; at resonance that is Y = "
      << fixed(th.exact, 4) << " m vs " << fixed(th.hb, 4) << " m (paper: 'Z starts to be negative').\n";
  for (const MethodRun& run : s.runs)
    out << "- " << run.label << ": " << 6 * (s.Omegas.size() + s.Ys.size()) << " steady states in "
        << fixed(run.seconds, 2) << " s on " << opt.threads << " threads.\n";
  out << "- Section 2 total " << fixed(seconds, 1) << " s; files in " << dir.string()
      << ": table3.csv table4.csv fig2a..fig5b.csv fig2..fig5.png hb_error.csv hb_error.md hb_error.png\n";
}

/// Section 2 job: tables, fig2a..fig5b (CSV) + fig2..fig5 (PNG), hb_error.{csv,md,png}. Every
/// sweep runs before the first file is written.
inline void run_section2(const std::filesystem::path& dir, const PaperOptions& opt, std::ostream& out) {
  const auto start = std::chrono::steady_clock::now();
  const Section2 s = compute_section2(opt);
  const std::vector<ErrorTable> error_tables = {compute_error_table(s, false, opt), compute_error_table(s, true, opt)};
  print_parameters(s.p, out);
  tables(dir, s.p, out);
  print_calibration_rule(s.p, out);
  write_figures(dir, s);
  write_hb_error_csv(dir, s);
  plot_hb_error(dir, s);
  const std::string md = hb_error_markdown(s, error_tables);
  write_file_atomically(dir / "hb_error.md", md);
  out << "\n## Where first-harmonic HB is wrong (hb_error.csv, hb_error.png)\n\n" << md;
  print_summary(s, opt, dir, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), out);
}

}  // namespace section2
}  // namespace nlh::app
