// Periodic steady state of a harmonically base-excited oscillator by time integration.
//
// Settling is detected period by period: the response is settled when, between
// two consecutive period boundaries, the state changes by less than
// max(settle_tol, 20 rtol) times the amplitude (z, and v / w), or, when that
// change has stopped falling for 16 periods, once it is below 1e4 rtol (the
// integration's own jitter on stiff tanh orbits; SteadyState::settle_residual
// says which). The start is the
// first-harmonic HB solution (not rest), and when plain settling is slow a
// Newton shooting step on the period map (finite-difference monodromy) jumps to
// the periodic orbit; the reported result always comes from a plain period that
// met the tolerance, so shooting only saves time.
#pragma once
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "harmonic_balance/first_harmonic.hpp"
#include "integrate.hpp"
#include "law_states.hpp"

namespace nlh {

struct SteadyStateOptions {
  IntegrationOptions integration{};
  double settle_tol = 1e-8;
  int max_periods = 20000;
  int average_periods = 1;     // average powers and amplitude over this many settled periods
  int shooting_after = 1;      // plain periods before the first shooting step (0 = never shoot)
  void validate() const {
    integration.validate();
    require_positive("settle_tol", settle_tol);
    if (max_periods < 2) throw InvalidParameter("parameter 'max_periods' must be >= 2");
    if (average_periods < 1) throw InvalidParameter("parameter 'average_periods' must be >= 1");
    if (shooting_after < 0) throw InvalidParameter("parameter 'shooting_after' must be >= 0");
  }
};

struct SteadyState {
  double Z = 0.0;               // m, half peak-to-peak relative displacement
  double z_mean = 0.0;          // m, mean of (max + min)/2
  double Z1 = 0.0;              // m, first-harmonic amplitude
  double phase1 = 0.0;          // rad, lag of the first harmonic behind the drive
  double stick_fraction = 0.0;  // of the period spent stuck (exact stick-slip)
  double P_harvest = 0.0;       // W, average power of the harvested laws
  double P_loss = 0.0;          // W, average power of the lost laws
  double P_in = 0.0;            // W, average power put in by the base
  double energy_imbalance = 0;  // |P_in - P_harvest - P_loss| / P_in
  double settle_residual = 0;   // period-to-period change of the boundary state / amplitude when accepted
  int periods = 0;              // periods integrated (including shooting trials)
  long rhs_evaluations = 0;
  bool moving() const { return Z > 0.0; }
};

struct SteadyStateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class Osc>
class SteadyStateSolver {
  using State = typename TimeIntegrator<Osc>::State;

  static_assert(std::is_same_v<typename Osc::excitation_type, HarmonicBase>,
                "steady_state needs a harmonic excitation (HarmonicBase): a periodic steady state is defined by "
                "its period. Use simulate() for sampled excitations.");

 public:
  explicit SteadyStateSolver(const Osc& osc, SteadyStateOptions options = {})
      : options_((options.validate(), options)), integrator_(osc, options.integration) {
    integrator_.track_extrema(true);
    integrator_.on_extremum = [this](double, double z) { note(z); };
  }

  /// Steady state of `osc` (any oscillator of this type; the integrator is re-used).
  SteadyState solve(const Osc& osc) {
    osc_ = &osc;
    integrator_.set_oscillator(osc);
    const HarmonicBase& e = osc.excitation;
    const double w = e.w, T = e.period();
    integrator_.set_reference_frequency(w);

    // Start on the first-harmonic HB orbit; scales for the absolute tolerances.
    const FirstHarmonic fh = solve_first_harmonic(osc);
    const double F0 = osc.m * w * w * e.Y;
    const double scale = std::max({fh.Z, e.Y * osc.m / osc.M * 1e-3, 1e-12});
    integrator_.set_scales(scale, scale * w, std::max(F0 * scale, 1e-300));
    double z0 = 0.0, v0 = 0.0;
    if (fh.moving) {
      const double lag = e.phi + fh.phase;  // z = Z sin(w t - lag)
      z0 = fh.Z * std::sin(-lag);
      v0 = fh.Z * w * std::cos(-lag);
    }

    SteadyState out;
    double t0 = 0.0;
    integrator_.reset(t0, z0, v0);
    // Period-to-period jitter of the integration itself is ~10 rtol; a tighter test could never pass.
    const double settle_tol = std::max(options_.settle_tol, 20.0 * options_.integration.rtol);
    constexpr double noise_ceiling = 1e4;  // in units of rtol
    int plain = 0, shots = 0, failed_shots = 0, stagnant = 0, rises = 0;
    double last_residual = std::numeric_limits<double>::infinity();
    double best_residual = last_residual;
    double stuck_before = 0.0;
    for (int n = 0; n < options_.max_periods; ++n) {
      const State start = integrator_.state();
      stuck_before = integrator_.stuck_time();
      begin_period(start[Z_]);
      const State end = integrator_.advance_to(t0 + T);
      note(end[Z_]);
      ++out.periods;
      ++plain;
      const double Z = 0.5 * (z_max_ - z_min_);
      const double ref = std::max(Z, scale * 1e-6);
      // The state at the period boundary (z, v and the laws' internal states)
      // determines the orbit of this periodically forced system, so its
      // repetition is the periodicity test.
      const double residual = boundary_residual(start, end, ref, w);
      const double t_start = t0;
      t0 += T;
      if (residual <= settle_tol) {
        out.settle_residual = residual;
        return finish(out, start, end, t0, T, stuck_before, e.phi);
      }
      // A stiff (small-eps tanh) orbit can settle onto a period-to-period jitter of the
      // integration above 20 rtol: once the residual has stopped falling for 16 periods,
      // goes up as often as down (noise, not a slow contraction still under way) and
      // sits below the noise ceiling, the orbit is periodic to integration accuracy.
      if (residual < 0.5 * best_residual) best_residual = residual, stagnant = 0, rises = 0;
      else ++stagnant, rises += residual > last_residual;
      if (stagnant >= 16 && 2 * rises >= stagnant && residual <= noise_ceiling * options_.integration.rtol) {
        out.settle_residual = residual;
        return finish(out, start, end, t0, T, stuck_before, e.phi);
      }
      if (shots > 0 && residual > 0.5 * last_residual) ++failed_shots;  // Newton is not contracting here
      last_residual = residual;
      if (options_.shooting_after > 0 && plain >= options_.shooting_after && failed_shots < 2 && shots < 20) {
        ++shots;
        out.periods += dimension;
        const Boundary next = shooting_step(t_start, T, start, end, ref, w);
        integrator_.reset(t0, next[0], next[1], next.data() + 2);  // the forcing is T-periodic: restart here
        plain = options_.shooting_after - 1;  // shoot again after one period if still not settled
      }
    }
    throw SteadyStateError("no periodic steady state after " + std::to_string(options_.max_periods) +
                           " periods at omega = " + std::to_string(w) + " rad/s, Y = " + std::to_string(e.Y) +
                           " m: the response may be sub-harmonic, quasi-periodic or chaotic, or very lightly "
                           "damped; raise max_periods or loosen settle_tol");
  }

 private:
  void begin_period(double z) { z_min_ = z_max_ = z; }
  void note(double z) { z_min_ = std::min(z_min_, z); z_max_ = std::max(z_max_, z); }

  // The boundary state: z, v and the laws' internal states (displacement-like).
  static constexpr int dimension = 2 + Osc::state_count;
  using Boundary = std::array<double, dimension>;
  static Boundary boundary(const State& y) {
    Boundary x;
    x[0] = y[Z_];
    x[1] = y[V_];
    for (int i = 2; i < dimension; ++i) x[i] = y[LAW_STATES + i - 2];
    return x;
  }
  /// Largest change of the boundary state over a period, relative to the amplitude (v: amplitude w).
  static double boundary_residual(const State& start, const State& end, double ref, double w) {
    const Boundary a = boundary(start), b = boundary(end);
    double r = 0.0;
    for (int i = 0; i < dimension; ++i) r = std::max(r, std::abs(b[i] - a[i]) / (i == 1 ? ref * w : ref));
    return r;
  }
  Boundary period_map(double t0, double T, const Boundary& x) {
    integrator_.reset(t0, x[0], x[1], x.data() + 2);
    return boundary(integrator_.advance_to(t0 + T));
  }
  /// Newton step on the period map x -> P(x): the period just integrated is P(start);
  /// one more from each perturbed component gives the monodromy by finite differences.
  /// Falls back to the plain iterate when the step is singular or implausibly long.
  Boundary shooting_step(double t_start, double T, const State& start, const State& end, double ref, double w) {
    const Boundary x = boundary(start), P = boundary(end);
    std::array<double, dimension * dimension> A;
    Boundary step;
    for (int j = 0; j < dimension; ++j) {
      Boundary xp = x;
      const double h = 1e-6 * (j == 1 ? ref * w : ref);
      xp[j] += h;
      const Boundary Pp = period_map(t_start, T, xp);
      for (int i = 0; i < dimension; ++i) A[i * dimension + j] = (Pp[i] - P[i]) / h - (i == j);
    }
    for (int i = 0; i < dimension; ++i) step[i] = -(P[i] - x[i]);
    if (!detail::solve_linear_system(dimension, A.data(), step.data())) return P;
    Boundary next;
    for (int i = 0; i < dimension; ++i) {
      next[i] = x[i] + step[i];
      if (!std::isfinite(next[i])) return P;
    }
    if (std::abs(step[0]) >= 10 * ref) return P;
    return next;
  }

  SteadyState finish(SteadyState out, const State& start, const State& end, double t0, double T,
                     double stuck_before, double phi) {
    // One settled period is in hand; average over more if asked.
    State s = start, e = end;
    const std::array<double, 3> e_states_start = osc_->state_energy(start.data() + LAW_STATES);
    double zmin = z_min_, zmax = z_max_;
    double stuck0 = stuck_before;
    const int K = options_.average_periods;
    for (int k = 1; k < K; ++k) {
      begin_period(integrator_.state()[Z_]);
      e = integrator_.advance_to(t0 + k * T);
      note(e[Z_]);
      zmin = std::min(zmin, z_min_);
      zmax = std::max(zmax, z_max_);
      ++out.periods;
    }
    const double span = K * T;
    // Dissipation of laws with memory: int f v dt minus the change of their stored energy
    // (zero on an exactly periodic orbit; what is left is the integration's error).
    const std::array<double, 3> e_states_end = integrator_.state_energy();
    out.Z = 0.5 * (zmax - zmin);
    out.z_mean = 0.5 * (zmax + zmin);
    const double a1 = 2.0 / span * (e[I_COS] - s[I_COS]);
    const double b1 = 2.0 / span * (e[I_SIN] - s[I_SIN]);
    out.Z1 = std::hypot(a1, b1);
    out.phase1 = std::remainder(std::atan2(-a1, b1) - phi, 2.0 * pi);
    out.stick_fraction = (integrator_.stuck_time() - stuck0) / span;
    out.P_harvest = (e[E_HARVESTED] - s[E_HARVESTED] - (e_states_end[0] - e_states_start[0])) / span;
    out.P_loss = (e[E_LOST] - s[E_LOST] - (e_states_end[1] - e_states_start[1])) / span;
    out.P_in = (e[E_IN] - s[E_IN]) / span;
    out.energy_imbalance = out.P_in > 0 ? std::abs(out.P_in - out.P_harvest - out.P_loss) / out.P_in : 0.0;
    out.rhs_evaluations = integrator_.rhs_evaluations();
    if (out.Z < 1e-14 * std::max(1.0, std::abs(out.z_mean))) out.Z = 0.0;  // held stuck the whole period
    return out;
  }

  SteadyStateOptions options_;
  TimeIntegrator<Osc> integrator_;
  const Osc* osc_ = nullptr;
  double z_min_ = 0.0, z_max_ = 0.0;
};

/// Steady state of one oscillator (Odeint-style free function).
template <class Osc>
SteadyState steady_state(const Osc& osc, SteadyStateOptions options = {}) {
  SteadyStateSolver<Osc> solver(osc, options);
  return solver.solve(osc);
}

}  // namespace nlh
