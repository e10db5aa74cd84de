// Response statistics under a stationary random drive by Monte Carlo time integration:
// independent realisations of the drive (realisation.hpp), each integrated from rest by
// the ordinary TimeIntegrator, a transient dropped, then measured over the record:
//  - mean harvested and lost power, from the integrator's running energies by the laws'
//    power roles (minus the change of the energy their internal states hold, as the
//    steady-state solver does), so no quadrature of samples enters;
//  - mean square z and z' over the record's samples (trapezoid at the drive's sample rate);
//  - every |z| at a velocity zero (the peaks), and max |z| over the record.
// Means over realisations come with 95% confidence intervals (estimate.hpp). Realisations
// run in batches on threads; after each batch the realisations are taken in index order
// and the run stops at the first count (>= min_realisations) at which every mean that is
// not zero is known to the requested relative precision, or at max_realisations. Since a
// realisation depends only on (seed, index) and the stopping count only on realisations
// in index order, the result does not depend on the thread count or batch size.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "../identify/least_squares.hpp"   // parallel_for
#include "../integrate.hpp"
#include "estimate.hpp"
#include "realisation.hpp"

namespace nlh {

struct MonteCarloOptions {
  double duration_s = 100.0;      // record measured per realisation, after the transient
  double transient_s = 20.0;      // dropped at the start of each realisation (the mass starts at rest)
  double oversampling = 8.0;      // drive samples per period of the PSD's top frequency, at least
  std::size_t min_realisations = 8;
  std::size_t max_realisations = 200;
  std::size_t batch = 8;          // realisations started together (any value gives the same result)
  double relative_precision = 0.02;   // 95% half width / |mean| wanted for every non-zero mean
  double stroke_m = HUGE_VAL;     // limit of |z| whose exceedance over a record is counted
  std::uint64_t seed = 1;
  unsigned threads = 1;
  std::size_t peak_levels = 60;   // points of the |z| peak exceedance curve
  IntegrationOptions integration = default_integration();
  /// Called after every batch with the realisations done so far.
  std::function<void(std::size_t)> on_batch;

  static IntegrationOptions default_integration() {
    IntegrationOptions o;
    o.rtol = 1e-7;
    return o;
  }
  /// Scales the integrator's absolute tolerances to an estimate of the response (the
  /// linearisation's, say): rms z [m], rms z' [m/s] and the power the laws absorb [W].
  void scale_tolerances(double z_rms_m, double v_rms_m_s, double power_W) {
    integration.z_scale = z_rms_m;
    integration.v_scale = v_rms_m_s;
    integration.e_scale = power_W * (transient_s + duration_s);
    integration.validate();
  }
  void validate() const {
    require_positive("duration_s", duration_s);
    require_nonnegative("transient_s", transient_s);
    if (!(oversampling >= 2)) throw InvalidParameter("oversampling must be >= 2");
    if (min_realisations < 2) throw InvalidParameter("min_realisations must be >= 2 (a confidence interval needs two)");
    if (max_realisations < min_realisations)
      throw InvalidParameter("max_realisations must be >= min_realisations");
    if (batch < 1) throw InvalidParameter("batch must be >= 1");
    require_positive("relative_precision", relative_precision);
    if (!(stroke_m > 0)) throw InvalidParameter("stroke_m must be > 0");
    integration.validate();
  }
};

/// What one realisation measured over its record.
struct RealisationStats {
  double P_harvest = 0, P_loss = 0;   // W
  double z_ms = 0, v_ms = 0;          // m^2, (m/s)^2: mean squares
  double z_mean = 0;                  // m
  double z_max = 0;                   // m, max |z|
  double stuck_fraction = 0;          // of the record spent stuck (exact stick-slip friction)
  std::vector<double> peaks;          // m, |z| at every velocity zero
  std::string integrator;
};

/// A point of the exceedance curve of the |z| peaks: the share of peaks above level_m.
struct PeakLevel {
  double level_m = 0, exceedance = 0;
};

struct MonteCarloResult {
  Estimate P_harvest, P_loss;   // W
  Estimate z_rms, v_rms;        // m, m/s: sqrt of the mean square over realisations
  Estimate z_mean;              // m
  Estimate z_max;               // m, mean over realisations of max |z| over the record
  Estimate stuck_fraction;      // share of the record the mass spends stuck (exact stick-slip friction)
  Probability p_exceed;         // P(max |z| over a record > stroke_m), with Wilson's interval
  std::size_t realisations = 0;
  bool precision_reached = false;
  std::size_t peak_count = 0;
  std::vector<PeakLevel> peak_exceedance;
  std::string integrator;       // which integrator(s) ran (TimeIntegrator::integrator_name())
  double record_s = 0, transient_s = 0, sample_rate_hz = 0;
  std::size_t lines = 0;
  double drive_variance = 0;    // of every realisation
};

namespace detail {
/// Accumulates the record's samples (z, v at the drive's sample times) by the trapezoid rule.
struct RecordSums {
  double z2 = 0, v2 = 0, z = 0, span = 0, z_max = 0;
  bool first = true;
  double last_t = 0, last_z = 0, last_v = 0;
  void add(double t, double zz, double vv) {
    z_max = std::max(z_max, std::abs(zz));
    if (!first) {
      const double h = t - last_t;
      z2 += 0.5 * h * (zz * zz + last_z * last_z);
      v2 += 0.5 * h * (vv * vv + last_v * last_v);
      z += 0.5 * h * (zz + last_z);
      span += h;
    }
    first = false, last_t = t, last_z = zz, last_v = vv;
  }
};

/// Integrates realisation `index` of the drive on `model` and measures its record.
template <class Osc>
RealisationStats run_realisation(const Osc& model, const SpectralRepresentation& drive, const MonteCarloOptions& o,
                                 std::size_t index) {
  Osc osc = model;
  random_drive_of<typename Osc::excitation_type>::set(osc.excitation, drive.realise(o.seed, index));
  IntegrationOptions io = o.integration;
  io.stuck_max_step = drive.sample_interval();
  TimeIntegrator<Osc> integrator(osc, io);
  RealisationStats r;
  const double t0 = o.transient_s, dt = drive.sample_interval();
  integrator.track_extrema(true);
  integrator.on_extremum = [&](double t, double z) {
    if (t >= t0) r.peaks.push_back(std::abs(z)), r.z_max = std::max(r.z_max, std::abs(z));
  };
  integrator.reset(0.0, 0.0, 0.0);
  const auto start = integrator.advance_to(t0);
  const std::array<double, 3> stored0 = integrator.state_energy();
  const double stuck0 = integrator.stuck_time();
  RecordSums sums;
  const std::size_t steps = std::size_t(std::llround(o.duration_s / dt));
  for (std::size_t i = 0; i <= steps; ++i) {
    const double t = t0 + double(i) * dt;
    const auto& y = integrator.advance_to(t);
    if (!std::isfinite(y[Z_]) || !std::isfinite(y[V_]))
      throw IntegrationError(0, t, "random response diverged (non-finite state) at t = " + std::to_string(t) +
                                       " s of realisation " + std::to_string(index));
    sums.add(t, y[Z_], y[V_]);
  }
  const auto& end = integrator.state();
  const std::array<double, 3> stored1 = integrator.state_energy();
  r.P_harvest = (end[E_HARVESTED] - start[E_HARVESTED] - (stored1[0] - stored0[0])) / sums.span;
  r.P_loss = (end[E_LOST] - start[E_LOST] - (stored1[1] - stored0[1])) / sums.span;
  r.z_ms = sums.z2 / sums.span, r.v_ms = sums.v2 / sums.span, r.z_mean = sums.z / sums.span;
  r.z_max = std::max(r.z_max, sums.z_max);
  r.stuck_fraction = (integrator.stuck_time() - stuck0) / sums.span;
  r.integrator = integrator.integrator_name();
  return r;
}

template <class Get>
Estimate estimate_of(const std::vector<RealisationStats>& runs, std::size_t n, Get&& get) {
  std::vector<double> x(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = get(runs[i]);
  return mean_estimate(x);
}

/// The means of the first n realisations.
inline void summarise(const std::vector<RealisationStats>& runs, std::size_t n, double stroke, MonteCarloResult& out) {
  out.realisations = n;
  out.P_harvest = estimate_of(runs, n, [](const RealisationStats& r) { return r.P_harvest; });
  out.P_loss = estimate_of(runs, n, [](const RealisationStats& r) { return r.P_loss; });
  out.z_rms = root_of(estimate_of(runs, n, [](const RealisationStats& r) { return r.z_ms; }));
  out.v_rms = root_of(estimate_of(runs, n, [](const RealisationStats& r) { return r.v_ms; }));
  out.z_mean = estimate_of(runs, n, [](const RealisationStats& r) { return r.z_mean; });
  out.z_max = estimate_of(runs, n, [](const RealisationStats& r) { return r.z_max; });
  out.stuck_fraction = estimate_of(runs, n, [](const RealisationStats& r) { return r.stuck_fraction; });
  const auto hits = std::count_if(runs.begin(), runs.begin() + long(n),
                                  [&](const RealisationStats& r) { return r.z_max > stroke; });
  out.p_exceed = probability_estimate(std::size_t(hits), n);
}

inline bool precise(const MonteCarloResult& r, double rel) {
  for (const Estimate* e : {&r.P_harvest, &r.P_loss, &r.z_rms, &r.v_rms})
    if (!(e->mean == 0.0 && e->half_width == 0.0) && !(e->relative() <= rel)) return false;
  return true;
}

/// The exceedance curve of the pooled peaks of the first n realisations at `levels` levels.
inline void peak_curve(const std::vector<RealisationStats>& runs, std::size_t n, std::size_t levels,
                       MonteCarloResult& out) {
  std::vector<double> all;
  for (std::size_t i = 0; i < n; ++i) all.insert(all.end(), runs[i].peaks.begin(), runs[i].peaks.end());
  std::sort(all.begin(), all.end());
  out.peak_count = all.size();
  if (all.empty() || levels < 2) return;
  for (std::size_t j = 0; j < levels; ++j) {
    const double level = all.back() * double(j) / double(levels - 1);
    const auto above = all.end() - std::upper_bound(all.begin(), all.end(), level);
    out.peak_exceedance.push_back({level, double(above) / double(all.size())});
  }
}
}  // namespace detail

/// Monte Carlo statistics of `model` (an Oscillator whose excitation is SampledBaseAcceleration or
/// SampledForce; its signal is replaced by each realisation) under the drive of one-sided PSD `psd`.
template <class Osc>
MonteCarloResult monte_carlo(const Osc& model, const Psd& psd, const MonteCarloOptions& o) {
  o.validate();
  const SpectralRepresentation drive(psd, o.transient_s + o.duration_s, o.oversampling);
  MonteCarloResult out;
  std::vector<RealisationStats> runs;
  std::size_t checked = o.min_realisations - 1;
  while (runs.size() < o.max_realisations && !out.precision_reached) {
    const std::size_t first = runs.size(), count = std::min(o.batch, o.max_realisations - first);
    runs.resize(first + count);
    parallel_for(count, o.threads,
                 [&](std::size_t j) { runs[first + j] = detail::run_realisation(model, drive, o, first + j); });
    for (std::size_t n = checked + 1; n <= runs.size() && !out.precision_reached; ++n) {
      detail::summarise(runs, n, o.stroke_m, out);
      out.precision_reached = detail::precise(out, o.relative_precision);
      checked = n;
    }
    if (o.on_batch) o.on_batch(runs.size());
  }
  runs.resize(out.realisations);
  detail::summarise(runs, runs.size(), o.stroke_m, out);
  detail::peak_curve(runs, runs.size(), o.peak_levels, out);
  for (const RealisationStats& r : runs)
    if (out.integrator.find(r.integrator) == std::string::npos)
      out.integrator += (out.integrator.empty() ? "" : ", ") + r.integrator;
  out.record_s = o.duration_s, out.transient_s = o.transient_s;
  out.sample_rate_hz = 1.0 / drive.sample_interval();
  out.lines = drive.line_count();
  out.drive_variance = drive.variance();
  return out;
}

}  // namespace nlh
