// nlh-random: response statistics of a harvester under a stationary random base
// acceleration given by its one-sided PSD, by Monte Carlo time integration, by Gaussian
// equivalent linearisation, or both side by side. The model flags are nlh-sweep's (the
// paper's laws by short flags, every law of the list by --law NAME.PARAM=VALUE), and laws
// with internal states are taken too (behind the same switch): Monte Carlo integrates their
// states; the linearisation reports them unsupported.
#pragma once
#include <CLI/CLI.hpp>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlharvest/random.hpp>

#include "atomic_file.hpp"
#include "cli.hpp"
#include "errors.hpp"
#include "law_flags.hpp"
#include "parallel.hpp"
#include "plot.hpp"
#include "sweep.hpp"   // the model flags and the paper's laws

namespace nlh::app {

/// Every law of Laws but the paper's five, behind a switch: those with internal states too.
template <class Laws>
using RandomSwitchedLaws =
    without_laws_t<Laws, LawList<LinearViscous, CubicViscous, CoulombFriction, LinearSpring, CubicSpring>>;
template <class Laws = AllLaws>
using RandomOscillatorOf =
    Oscillator<apply_t<SweepDampingWith, RandomSwitchedLaws<Laws>>, SweepStiffness, SampledBaseAcceleration>;

/// The drive and run flags (the model's are ModelFlags).
struct RandomFlags {
  double G0 = std::numeric_limits<double>::quiet_NaN();   // (m/s^2)^2/Hz
  std::vector<double> band;                               // Hz, FMIN,FMAX
  std::vector<double> kanai_tajimi;                       // f_g [Hz], zeta_g
  std::string psd_file, psd_record, method = "both", out;
  MonteCarloOptions mc;
  double margin = 0.1;
};

/// Checks the model flags and builds the oscillator: nlh-sweep's make_oscillator builds (and
/// checks) the laws without states, whose settings are copied over; --law values naming a law
/// with internal states are applied after.
template <class Laws = AllLaws>
RandomOscillatorOf<Laws> make_random_oscillator(const ModelFlags& f) {
  using Stateless = filter_t<Laws, without_states>;
  const std::vector<std::string> with_states_names = list_law_names<filter_t<Laws, with_states>>();
  ModelFlags stateless = f;
  std::vector<std::string> stateful;
  stateless.laws.clear();
  for (const std::string& text : f.laws) {
    const std::string law = parse_law_setting("--law", text).law;
    const bool has_states = std::find(with_states_names.begin(), with_states_names.end(), law) != with_states_names.end();
    (has_states ? stateful : stateless.laws).push_back(text);
  }
  const SweepOscillatorOf<Stateless> checked = make_oscillator<Stateless>(stateless);
  RandomOscillatorOf<Laws> osc(checked.m, {}, checked.stiffness, {}, checked.M);
  for_each_law(osc.damping, [&](auto& to) {
    set_switch(to, false);
    for_each_law(checked.damping, [&](const auto& from) {
      if constexpr (std::is_same_v<std::decay_t<decltype(from)>, std::decay_t<decltype(to)>>) to = from;
    });
  });
  apply_law_settings("--law", stateful, {}, [](auto& law) { set_switch(law, true); }, osc.damping);
  osc.validate();
  return osc;
}

/// The PSD the flags give: --G0 with --band-hz (white, or Kanai-Tajimi with --kanai-tajimi), or
/// --psd-file, or --psd-record (optionally cut to --band-hz). Errors name the flag or file.
inline Psd psd_from_flags(const RandomFlags& f) {
  const int given = int(!std::isnan(f.G0)) + int(!f.psd_file.empty()) + int(!f.psd_record.empty());
  if (given != 1)
    throw InputError("--G0 / --psd-file / --psd-record: give the drive's PSD by exactly one of them (" +
                     std::string(given == 0 ? "none" : "more than one") + " was given)");
  if (!f.band.empty() && (f.band.size() != 2 || !(f.band[0] >= 0) || !(f.band[1] > f.band[0]) || !std::isfinite(f.band[1])))
    throw InputError("--band-hz: expected FMIN,FMAX with 0 <= FMIN < FMAX [Hz]");
  if (!f.kanai_tajimi.empty() && std::isnan(f.G0)) throw InputError("--kanai-tajimi: shapes --G0; give --G0 too");
  Psd psd;
  if (!std::isnan(f.G0)) {
    require_flag("--G0", f.G0, Bound::positive);
    if (f.band.empty()) throw InputError("--G0: needs --band-hz FMIN,FMAX, the band the density covers");
    if (f.kanai_tajimi.empty()) return band_limited_white(f.G0, f.band[0], f.band[1]);
    if (f.kanai_tajimi.size() != 2) throw InputError("--kanai-tajimi: expected FG_HZ,ZETA_G");
    require_flag("--kanai-tajimi FG_HZ", f.kanai_tajimi[0], Bound::positive);
    require_flag("--kanai-tajimi ZETA_G", f.kanai_tajimi[1], Bound::positive);
    return kanai_tajimi(f.G0, f.kanai_tajimi[0], f.kanai_tajimi[1], f.band[0], f.band[1]);
  }
  if (!f.psd_file.empty()) {
    psd = read_psd_file(f.psd_file);
  } else {
    const Record r = read_record(f.psd_record);
    if (r.drive != Drive::base_acceleration)
      throw input_error(f.psd_record, 0, 0, "is force-driven; nlh-random drives the base (a record with a_base or y)");
    psd = record_psd(r);
  }
  if (!f.band.empty()) {
    psd.f_min_hz = std::max(psd.f_min_hz, f.band[0]);
    psd.f_max_hz = std::min(psd.f_max_hz, f.band[1]);
    if (!(psd.f_max_hz > psd.f_min_hz)) throw InputError("--band-hz: does not overlap the PSD's frequencies");
    psd.description += " cut to " + number_text(psd.f_min_hz) + "-" + number_text(psd.f_max_hz) + " Hz";
  }
  return psd;
}

/// Tolerance scales for Monte Carlo from the linearisation (that of the model without its laws
/// with states when it has some); the integrator's defaults when neither has an answer.
template <class Osc>
void scale_monte_carlo(MonteCarloOptions& o, const Osc& osc, const Psd& psd, const LinearisationResult& lin) {
  LinearisationResult scale = lin;
  if (!lin.supported) {
    Osc without = osc;
    for_each_law(without.damping, [](auto& law) {
      if constexpr (has_states_v<std::decay_t<decltype(law)>>) set_switch(law, false);
    });
    LinearisationOptions lo;
    lo.period_s = o.transient_s + o.duration_s;
    scale = gaussian_linearisation(without, psd, lo);
  }
  if (scale.converged && scale.z_rms > 0 && scale.v_rms > 0 && scale.P_harvest + scale.P_loss > 0)
    o.scale_tolerances(scale.z_rms, scale.v_rms, scale.P_harvest + scale.P_loss);
  // no friction force at all: the set-valued laws are exactly zero, so their tanh form is exact
  // and spares a stick-slip event at every velocity zero
  if (osc.stick_limit(+1) == 0.0 && osc.stick_limit(-1) == 0.0) o.integration.friction = FrictionTreatment::tanh(1.0);
}


/// A CSV cell: the number at full precision, or empty where the method has no value.
inline std::string cell(double x) {
  if (!std::isfinite(x)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

/// statistics.csv: one row per method, units in the column names; a 95% half width (ci95) for
/// Monte Carlo's means, empty for the linearisation (and the linearisation's k_eq, c_eq empty for
/// Monte Carlo); the stroke exceedance only when a stroke was given; `converged` is the
/// linearisation's convergence, or that Monte Carlo reached the requested precision.
inline std::string statistics_csv(const MonteCarloResult* mc, const LinearisationResult* lin, bool stroke) {
  std::ostringstream out;
  out << "method,P_harvest_W,P_harvest_ci95_W,P_loss_W,P_loss_ci95_W,z_rms_m,z_rms_ci95_m,v_rms_m_s,v_rms_ci95_m_s,"
         "z_mean_m,z_max_mean_m,z_max_ci95_m,p_exceed_stroke,p_exceed_ci95_low,p_exceed_ci95_high,stuck_fraction,"
         "realisations,k_eq_N_m,c_eq_N_s_m,converged\n";
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (mc) {
    const std::vector<double> v = {mc->P_harvest.mean, mc->P_harvest.half_width, mc->P_loss.mean,
                                   mc->P_loss.half_width, mc->z_rms.mean, mc->z_rms.half_width,
                                   mc->v_rms.mean, mc->v_rms.half_width, mc->z_mean.mean,
                                   mc->z_max.mean, mc->z_max.half_width,
                                   stroke ? mc->p_exceed.fraction : nan, stroke ? mc->p_exceed.lower : nan,
                                   stroke ? mc->p_exceed.upper : nan, mc->stuck_fraction.mean,
                                   double(mc->realisations), nan, nan, double(mc->precision_reached)};
    out << "mc";
    for (double x : v) out << "," << cell(x);
    out << "\n";
  }
  if (lin && lin->supported && lin->converged) {
    const std::vector<double> v = {lin->P_harvest, nan, lin->P_loss, nan, lin->z_rms, nan, lin->v_rms, nan, lin->z_mean,
                                   nan, nan, nan, nan, nan, nan, nan, lin->k_eq, lin->c_eq, 1.0};
    out << "linearisation";
    for (double x : v) out << "," << cell(x);
    out << "\n";
  }
  return out.str();
}

/// P(|z| peak > x) of a narrow-band Gaussian response of standard deviation s (Rayleigh peaks).
inline double rayleigh_exceedance(double x, double s) { return s > 0 ? std::exp(-0.5 * x * x / (s * s)) : 0.0; }

/// peaks.csv: the exceedance curve of the |z| peaks (Monte Carlo), beside the Rayleigh curve of
/// the linearisation's s_z.
inline std::string peaks_csv(const MonteCarloResult& mc, const LinearisationResult* lin) {
  std::ostringstream out;
  out << "peak_level_m,exceedance_mc,exceedance_rayleigh_linearised\n";
  const bool with_lin = lin && lin->supported && lin->converged;
  for (const PeakLevel& p : mc.peak_exceedance)
    out << cell(p.level_m) << "," << cell(p.exceedance) << ","
        << (with_lin ? cell(rayleigh_exceedance(p.level_m, lin->z_sd)) : "") << "\n";
  return out.str();
}

/// random.png: the drive's PSD over its lines, and the |z| peak exceedance curves.
inline void plot_random(const std::filesystem::path& path, const SpectralRepresentation& drive, const MonteCarloResult* mc,
                        const LinearisationResult* lin) {
  Series psd{"G(f), one-sided", {}, {}};
  const std::size_t step = std::max<std::size_t>(1, drive.line_count() / 2000);
  for (std::size_t j = 0; j < drive.line_count(); j += step) {
    const double a = drive.line_amplitude(j);
    if (a <= 0) continue;
    psd.x.push_back(drive.line_frequency(j));
    psd.y.push_back(a * a / (2 * drive.df()));
  }
  std::string range;   // a flat PSD would give gnuplot an empty log range
  if (!psd.y.empty())
    range = "set yrange [" + cell(*std::min_element(psd.y.begin(), psd.y.end()) / 3) + ":" +
            cell(*std::max_element(psd.y.begin(), psd.y.end()) * 3) + "]";
  std::vector<Panel> panels{{"base acceleration PSD", "f [Hz]", "G [(m/s^2)^2/Hz]", {psd}, true, true, range}};
  if (mc && !mc->peak_exceedance.empty()) {
    Panel peaks{"|z| peaks: share above a level", "level [m]", "exceedance", {}, false, true, "set yrange [1e-4:1.5]"};
    Series s{"Monte Carlo", {}, {}};
    for (const PeakLevel& p : mc->peak_exceedance)
      if (p.exceedance > 0) s.x.push_back(p.level_m), s.y.push_back(p.exceedance);
    peaks.series.push_back(s);
    if (lin && lin->supported && lin->converged) {
      Series r{"Rayleigh, linearised s_z", {}, {}, "lines lw 2 dt 2"};
      for (const PeakLevel& p : mc->peak_exceedance)
        r.x.push_back(p.level_m), r.y.push_back(std::max(1e-6, rayleigh_exceedance(p.level_m, lin->z_sd)));
      peaks.series.push_back(r);
    }
    panels.push_back(peaks);
  }
  plot_png(path, panels);
}

/// The summary printed: each method's statistics and, with both, their comparison.
inline std::string random_summary(const Psd& psd, const SpectralRepresentation& drive, const MonteCarloResult* mc,
                                  const LinearisationResult* lin, double margin, double stroke) {
  std::ostringstream o;
  char buf[320];
  std::snprintf(buf, sizeof buf, "drive: %s (one-sided, per Hz): rms %.5g m/s^2 over %zu lines %.4g Hz apart\n",
                psd.description.c_str(), std::sqrt(drive.variance()), drive.line_count(), drive.df());
  o << buf;
  if (mc) {
    std::snprintf(buf, sizeof buf,
                  "monte carlo (%zu realisations of %g s after %g s, %s%s): P_harvest %.5g +- %.2g W, P_loss %.5g +- "
                  "%.2g W, z_rms %.5g +- %.2g m, v_rms %.5g +- %.2g m/s (95%% intervals)\n",
                  mc->realisations, mc->record_s, mc->transient_s, mc->integrator.c_str(),
                  mc->precision_reached ? "" : ", precision not reached", mc->P_harvest.mean, mc->P_harvest.half_width,
                  mc->P_loss.mean, mc->P_loss.half_width, mc->z_rms.mean, mc->z_rms.half_width, mc->v_rms.mean,
                  mc->v_rms.half_width);
    o << buf;
    if (mc->stuck_fraction.mean > 0) {
      std::snprintf(buf, sizeof buf, "  stuck %.3g +- %.2g of the record (friction holding the mass)\n",
                    mc->stuck_fraction.mean, mc->stuck_fraction.half_width);
      o << buf;
    }
    if (std::isfinite(stroke)) {
      std::snprintf(buf, sizeof buf,
                    "  P(max |z| over a record > %g m) = %.3g, 95%% interval %.3g-%.3g (%zu of %zu records)\n",
                    stroke, mc->p_exceed.fraction, mc->p_exceed.lower, mc->p_exceed.upper, mc->p_exceed.hits,
                    mc->realisations);
      o << buf;
    }
  }
  if (lin && !(lin->supported && lin->converged)) o << "linearisation: " << lin->message << "\n";
  if (lin && lin->supported && lin->converged) {
    std::snprintf(buf, sizeof buf,
                  "linearisation (%d iterations): k_eq %.5g N/m, c_eq %.5g N s/m; P_harvest %.5g W, P_loss %.5g W, "
                  "z_rms %.5g m, v_rms %.5g m/s\n",
                  lin->iterations, lin->k_eq, lin->c_eq, lin->P_harvest, lin->P_loss, lin->z_rms, lin->v_rms);
    o << buf;
  }
  if (mc && lin && lin->supported) {
    const LinearisationCheck check = compare(*lin, *mc, margin);
    o << "linearisation against monte carlo: "
      << (check.agrees ? "agrees within " + cell(100 * margin) + "% + the Monte Carlo interval"
                       : "DISAGREES: " + (lin->converged ? check.disagreements() : lin->message))
      << "\n";
  }
  return o.str();
}

/// The drive and run flags of nlh-random.
inline void add_random_flags(CLI::App& app, RandomFlags& f) {
  app.add_option("--G0", f.G0, "one-sided PSD level G0 of the base acceleration [(m/s^2)^2/Hz]: white on --band-hz, "
                                "or the level of --kanai-tajimi's shape")
      ->check([](const std::string& s) {   // NaN is the "not given" marker, so a typed nan must be refused here
        return std::isnan(std::strtod(s.c_str(), nullptr)) ? "must be a finite number > 0, got '" + s + "'" : std::string();
      });
  app.add_option("--band-hz", f.band, "FMIN,FMAX [Hz]: the band of --G0; cuts --psd-file / --psd-record to it")
      ->delimiter(',')->expected(2);
  app.add_option("--kanai-tajimi", f.kanai_tajimi,
                 "FG_HZ,ZETA_G: G(f) = G0 (1 + 4 zg^2 r^2) / ((1 - r^2)^2 + 4 zg^2 r^2), r = f / FG_HZ")
      ->delimiter(',')->expected(2);
  app.add_option("--psd-file", f.psd_file,
                 "CSV: a header row, then frequency [Hz], one-sided PSD [(m/s^2)^2/Hz] per row (linear in between)");
  app.add_option("--psd-record", f.psd_record,
                 "a measured record (nlh-identify's format, a_base or y): the Welch PSD of its base acceleration");
  app.add_option("--method", f.method, "mc (Monte Carlo time integration) | linearisation (Gaussian equivalent "
                                       "linearisation) | both (and their comparison)")
      ->check(CLI::IsMember({"mc", "linearisation", "both"}));
  app.add_option("--duration", f.mc.duration_s, "record measured per realisation [s], after --transient");
  app.add_option("--transient", f.mc.transient_s, "dropped at the start of each realisation [s] (the mass starts at rest)");
  app.add_option("--min-realisations", f.mc.min_realisations, "Monte Carlo: realisations at least");
  app.add_option("--max-realisations", f.mc.max_realisations, "Monte Carlo: realisations at most");
  app.add_option("--precision", f.mc.relative_precision,
                 "Monte Carlo stops once every non-zero mean's 95% half width is below this share of it");
  app.add_option("--stroke", f.mc.stroke_m, "stroke limit [m]: the probability that max |z| over a record exceeds it");
  app.add_option("--seed", f.mc.seed, "realisation i uses the phases of (seed, i): any thread count gives the same result");
  app.add_option("--oversampling", f.mc.oversampling,
                 "drive samples per period of the PSD's top frequency, at least (the drive is linear between "
                 "samples, which lowers its density near the top by sinc^2(f / sample rate))");
  app.add_option("--rtol", f.mc.integration.rtol, "time integration relative tolerance");
  app.add_option("--threads", f.mc.threads, "worker threads (default: all cores)");
  app.add_option("--margin", f.margin, "relative difference allowed to the linearisation beyond the Monte Carlo interval");
  app.add_option("--out", f.out, "folder for statistics.csv, peaks.csv and random.png")->required();
}

/// Checks the run flags (each error names its flag).
inline void check_random_flags(const RandomFlags& f) {
  require_flag("--duration", f.mc.duration_s, Bound::positive);
  require_flag("--transient", f.mc.transient_s, Bound::nonnegative);
  require_flag("--precision", f.mc.relative_precision, Bound::positive);
  require_flag("--oversampling", f.mc.oversampling, Bound::positive);
  if (f.mc.oversampling < 2) throw InputError("--oversampling: must be >= 2, got " + number_text(f.mc.oversampling));
  require_flag("--rtol", f.mc.integration.rtol, Bound::positive);
  require_flag("--margin", f.margin, Bound::nonnegative);
  if (!(f.mc.stroke_m > 0)) throw InputError("--stroke: must be > 0, got " + number_text(f.mc.stroke_m));
  if (f.mc.min_realisations < 2) throw InputError("--min-realisations: must be >= 2 (an interval needs two)");
  if (f.mc.max_realisations < f.mc.min_realisations)
    throw InputError("--max-realisations: must be >= --min-realisations (" + std::to_string(f.mc.min_realisations) + ")");
  if (f.mc.threads < 1) throw InputError("--threads: must be >= 1");
}

template <class Laws = AllLaws>
int random_main(int argc, char** argv) {
  ModelFlags model;
  RandomFlags f;
  f.mc.threads = default_threads();
  f.mc.stroke_m = HUGE_VAL;
  const std::string description =
      "Response statistics of a base-excited harvester  M z'' + c1 z' + c3 z'^3 + fs sgn(z') + k z + k3 z^3 + (laws "
      "named by --law) = -m a(t)  under a stationary random base acceleration a(t) given by its ONE-SIDED power "
      "spectral density G(f) in (m/s^2)^2/Hz: the variance of a is the integral of G over f >= 0 (a two-sided "
      "density per rad/s is S(w) = G / (4 pi)). Realisations: a(t) = sum A_k cos(2 pi f_k t + phi_k), f_k = k / T, "
      "A_k = sqrt(2 G(f_k) / T), random phases, T = --transient + --duration. Monte Carlo integrates them and "
      "gives mean harvested / lost power [W], rms z [m] and z' [m/s] with 95% intervals, the |z| peaks and the "
      "stroke exceedance; Gaussian linearisation gives the same from the equivalent linear system.";
  return run(
      argc, argv, description,
      [&](CLI::App& app) {
        add_model_flags<filter_t<Laws, without_states>>(app, model);
        app.get_option("--law")->description(
            "NAME.PARAM=VALUE (repeatable): a parameter of any law, switching the law on (laws with internal states "
            "too: Monte Carlo only); the short flags above set the same parameters. Laws and parameters: " +
            law_parameter_list<Laws>());
        add_random_flags(app, f);
      },
      [&]() -> int {
        const RandomOscillatorOf<Laws> osc = make_random_oscillator<Laws>(model);
        check_random_flags(f);
        const Psd psd = psd_from_flags(f);
        const SpectralRepresentation drive = [&] {
          try {
            return SpectralRepresentation(psd, f.mc.transient_s + f.mc.duration_s, f.mc.oversampling);
          } catch (const InvalidParameter& e) {
            throw InputError(std::string("--band-hz / --duration / --transient / --oversampling: ") + e.what());
          }
        }();
        LinearisationOptions lo;
        lo.period_s = drive.period();
        const LinearisationResult lin = gaussian_linearisation(osc, psd, lo);
        if (lin.message.find("no law dissipates") != std::string::npos)
          throw InputError("the model has no damping (--c1, --c3, --fs, or a damping --law): its response to a stationary "
                           "drive grows without bound");
        std::optional<MonteCarloResult> mc;
        if (f.method != "linearisation") {
          MonteCarloOptions o = f.mc;
          scale_monte_carlo(o, osc, psd, lin);
          Progress progress(o.max_realisations, "realisations");
          std::size_t shown = 0;
          o.on_batch = [&](std::size_t done) { for (; shown < done; ++shown) progress.tick(); };
          mc = monte_carlo(osc, psd, o);
          if (shown > 0 && shown < o.max_realisations && progress_allowed() && ::isatty(2)) std::fputs("\n", stderr);
        }
        const LinearisationResult* shown_lin = f.method == "mc" ? nullptr : &lin;
        const std::filesystem::path dir(f.out);
        ensure_directory(dir);
        const bool stroke = std::isfinite(f.mc.stroke_m);
        write_file_atomically(dir / "statistics.csv", statistics_csv(mc ? &*mc : nullptr, shown_lin, stroke));
        if (mc) write_file_atomically(dir / "peaks.csv", peaks_csv(*mc, shown_lin));
        plot_random(dir / "random.png", drive, mc ? &*mc : nullptr, shown_lin);
        std::cout << random_summary(psd, drive, mc ? &*mc : nullptr, shown_lin, f.margin, f.mc.stroke_m)
                  << "wrote " << (dir / "statistics.csv").string() << (mc ? ", peaks.csv" : "") << ", random.png\n";
        return 0;
      });
}

}  // namespace nlh::app
