// Periodic steady state of a harmonically base-excited oscillator by time integration.
//
// Settling is detected period by period: the response is settled when, between
// two consecutive period boundaries, the state changes by less than
// max(settle_tol, 20 rtol) times the amplitude (z, and v / w), or, when that
// change has stopped falling for 16 periods, once it is below 1e4 rtol (the
// integration's own jitter on stiff tanh orbits; SteadyState::settle_residual
// says which). The start is the
// first-harmonic HB solution unless SteadyStateOptions::start says rest or a given
// state, and when plain settling is slow a
// Newton shooting step on the period map (monodromy as for stability, below) jumps to
// the periodic orbit; the reported result always comes from a plain period that
// met the tolerance, so shooting only saves time.
//
// Stability: the settled orbit's Floquet multipliers are the eigenvalues of the
// monodromy matrix of the period map x -> P(x) (x = z, v and the laws' states at
// the period boundary). Without law states (and unless CVODE Adams integrates: see
// the constructor) the monodromy comes from the
// variational equations, integrated over one period beside the orbit with the
// saltation matrices at the stick/slip switches (integrate.hpp); the Newton
// shooting step takes its monodromy the same way. Laws with internal states keep
// finite differences of P (central for the multipliers, forward for shooting):
// their variational rows would need the states' Jacobian beside the motion's and
// the states' saltation at each switch, which is not derived. Each perturbed
// period is integrated in full, locating its own switches, so the difference
// quotient converges to the saltation-corrected monodromy as long as no perturbed
// orbit grazes a switch. stable = max |mu| < 1 + stability_tol.
// Newton shooting converges to unstable orbits as readily as to stable ones; by
// default (attractor_only) an unstable result is discarded and the motion is
// integrated on from the same start without shooting, so the result is the
// attractor reached from the start. attractor_only = false accepts the orbit
// shooting found (continuation of unstable branches), flagged unstable.
#pragma once
#include <Eigen/Eigenvalues>

#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "harmonic_balance/first_harmonic.hpp"
#include "integrate.hpp"
#include "law_states.hpp"

namespace nlh {
namespace detail {

/// Eigenvalues of a monodromy matrix. The 2 x 2 case (an oscillator without internal states)
/// in closed form: exact, and it spares every translation unit the instantiation of Eigen's
/// real Schur solver, which costs seconds of compile time per matrix size.
template <int N>
std::vector<std::complex<double>> eigenvalues(const Eigen::Matrix<double, N, N>& A, bool& solved) {
  if constexpr (N == 2) {
    const double half_trace = 0.5 * (A(0, 0) + A(1, 1));
    const double det = A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0);
    const double disc = half_trace * half_trace - det;
    solved = std::isfinite(disc);
    if (disc < 0) return {{half_trace, std::sqrt(-disc)}, {half_trace, -std::sqrt(-disc)}};
    // the larger root without cancellation, the smaller from the product of the roots
    const double large = half_trace + std::copysign(std::sqrt(disc), half_trace);
    return {large, large != 0.0 ? det / large : 0.0};
  } else {
    const Eigen::EigenSolver<Eigen::MatrixXd> eig(Eigen::MatrixXd(A), false);
    solved = eig.info() == Eigen::Success;
    return {eig.eigenvalues().data(), eig.eigenvalues().data() + eig.eigenvalues().size()};
  }
}

}  // namespace detail

struct SteadyStateOptions {
  IntegrationOptions integration{};
  double settle_tol = 1e-8;
  int max_periods = 20000;
  int average_periods = 1;     // average powers and amplitude over this many settled periods
  int shooting_after = 1;      // plain periods before the first shooting step (0 = never shoot)
  bool floquet = true;         // compute the Floquet multipliers of the result (one more period; 2 x dimension with law states)
  bool attractor_only = true;  // an unstable orbit found by shooting is not a result: integrate on without it
  double stability_tol = 1e-4; // stable when max |mu| < 1 + this (well above the monodromy's integration error)
  /// Start of the integration: the first-harmonic HB orbit (fastest settling), rest (z = v = 0),
  /// or the given (z0, v0) at t = 0 (laws' states at rest), e.g. a point of a branch to continue.
  enum class Start { first_harmonic, rest, given } start = Start::first_harmonic;
  double z0 = 0.0, v0 = 0.0;   // m, m/s: the start when start == given
  /// When the motion has not repeated after max_periods: throw SteadyStateError, or return the
  /// motion's summary over its last `unsettled_periods` periods with `periodic = false` (a sweep
  /// through a sub-harmonic or chaotic band keeps its other points).
  enum class Unsettled { throw_error, summarise } unsettled = Unsettled::throw_error;
  int unsettled_periods = 64;
  void validate() const {
    integration.validate();
    require_positive("settle_tol", settle_tol);
    if (max_periods < 2) throw InvalidParameter("parameter 'max_periods' must be >= 2");
    if (average_periods < 1) throw InvalidParameter("parameter 'average_periods' must be >= 1");
    if (unsettled_periods < 1) throw InvalidParameter("parameter 'unsettled_periods' must be >= 1");
    if (shooting_after < 0) throw InvalidParameter("parameter 'shooting_after' must be >= 0");
    require_positive("stability_tol", stability_tol);
    require_finite("z0", z0);
    require_finite("v0", v0);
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
  int periods = 0;              // periods integrated (including shooting trials and the monodromy)
  long rhs_evaluations = 0;
  bool stability_computed = false;
  bool stable = false;          // max |Floquet multiplier| < 1 + stability_tol (when computed)
  double floquet_max = 0.0;     // max |mu| (0 when not computed)
  std::vector<std::complex<double>> floquet_multipliers;  // eigenvalues of the monodromy matrix
  bool periodic = true;         // false: no periodic steady state within max_periods; the measures
                                // then summarise the last unsettled_periods periods (no stability)
  bool restarted_without_shooting = false;  // shooting found an unstable orbit; integrated on without it
  std::string integrator;       // which time integrator ran (TimeIntegrator::integrator_name())
  bool moving() const { return Z > 0.0; }
};

struct SteadyStateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class Osc>
class SteadyStateSolver {
  using State = typename TimeIntegrator<Osc>::State;
  // The boundary state: z, v and the laws' internal states (displacement-like).
  static constexpr int dimension = 2 + Osc::state_count;
  using Boundary = std::array<double, dimension>;
  using Matrix = Eigen::Matrix<double, dimension, dimension>;
  // The monodromy from the variational equations (without law states; see the header comment).
  static constexpr bool variational = Osc::state_count == 0;
  struct NoIntegrator {
    NoIntegrator(const Osc&, const IntegrationOptions&) {}
  };
  using VariationalIntegrator = std::conditional_t<variational, TimeIntegrator<Osc, true>, NoIntegrator>;
  // Periods a monodromy costs: one variational period, or the perturbed periods of the differences.

  static_assert(std::is_same_v<typename Osc::excitation_type, HarmonicBase>,
                "steady_state needs a harmonic excitation (HarmonicBase): a periodic steady state is defined by "
                "its period. Use simulate() for sampled excitations.");

 public:
  explicit SteadyStateSolver(const Osc& osc, SteadyStateOptions options = {})
      : options_((options.validate(), options)), integrator_(osc, options.integration),
        variational_(osc, options.integration),
        // CVODE Adams on the variational system (its Newton matrix leaves out the second-derivative
        // coupling) gave shooting steps that did not converge on tanh orbits: differences there.
        use_variational_(variational && !(options.integration.stepper == Stepper::cvode &&
                                          options.integration.method == Multistep::adams)) {
    integrator_.track_extrema(true);
    integrator_.on_extremum = [this](double, double z) { note(z); };
  }

  /// Steady state of `osc` (any oscillator of this type; the integrator is re-used).
  SteadyState solve(const Osc& osc) {
    osc_ = &osc;
    integrator_.set_oscillator(osc);
    w_ = osc.excitation.w;
    T_ = osc.excitation.period();
    integrator_.set_reference_frequency(w_);
    if constexpr (variational) {
      variational_.set_oscillator(osc);
      variational_.set_reference_frequency(w_);
    }
    const Boundary start = start_state(osc);
    SteadyState out = settle(start, options_.shooting_after);
    if (options_.floquet && out.periodic) floquet(out);
    if (options_.floquet && out.periodic && !out.stable && options_.attractor_only && shots_ > 0) {
      const int periods = out.periods;
      out = settle(start, 0);  // the attractor plain integration reaches from the same start
      out.periods += periods;
      out.restarted_without_shooting = true;
      if (out.periodic) floquet(out);
    }
    out.rhs_evaluations = rhs_evaluations();
    out.integrator = integrator_name();
    return out;
  }

 private:
  /// The start (first-harmonic HB orbit or rest) and the tolerance scales from the HB amplitude.
  Boundary start_state(const Osc& osc) {
    const HarmonicBase& e = osc.excitation;
    const FirstHarmonic fh = solve_first_harmonic(osc);
    const double F0 = osc.m * w_ * w_ * e.Y;
    scale_ = std::max({fh.Z, e.Y * osc.m / osc.M * 1e-3, 1e-12});
    integrator_.set_scales(scale_, scale_ * w_, std::max(F0 * scale_, 1e-300));
    if constexpr (variational) variational_.set_scales(scale_, scale_ * w_, std::max(F0 * scale_, 1e-300));
    Boundary x{};
    osc.rest_states(x.data() + 2);
    if (fh.moving && options_.start == SteadyStateOptions::Start::first_harmonic) {
      const double lag = e.phi + fh.phase;  // z = Z sin(w t - lag)
      x[0] = fh.Z * std::sin(-lag);
      x[1] = fh.Z * w_ * std::cos(-lag);
    }
    if (options_.start == SteadyStateOptions::Start::given) x[0] = options_.z0, x[1] = options_.v0;
    return x;
  }

  /// Integrates period by period from `x` (at t = 0) until the boundary state repeats,
  /// shooting after `shooting_after` plain periods (0 = never).
  SteadyState settle(const Boundary& x, int shooting_after) {
    const double w = w_, T = T_;
    SteadyState out;
    double t0 = 0.0;
    integrator_.reset(t0, x[0], x[1], x.data() + 2);
    shots_ = 0;
    // Period-to-period jitter of the integration itself is a few times rtol; a tighter test could never pass.
    const double settle_tol = std::max(options_.settle_tol, 20.0 * options_.integration.rtol);
    constexpr double noise_ceiling = 1e4;  // in units of rtol
    int plain = 0, failed_shots = 0, stagnant = 0, rises = 0;
    double last_residual = std::numeric_limits<double>::infinity();
    double best_residual = last_residual;
    for (int n = 0; n < options_.max_periods; ++n) {
      const State start = integrator_.state();
      const double stuck_before = integrator_.stuck_time();
      const long hand_overs_before = integrator_.hand_overs();
      const State end = integrate_period(t0 + T, out);
      ++plain;
      const double Z = 0.5 * (z_max_ - z_min_);
      const double ref = std::max(Z, scale_ * 1e-6);
      // The state at the period boundary (z, v and the laws' internal states)
      // determines the orbit of this periodically forced system, so its
      // repetition is the periodicity test.
      const double residual = boundary_residual(start, end, ref, w);
      const double t_start = t0;
      t0 += T;
      if (residual <= settle_tol) {
        out.settle_residual = residual;
        return finish(out, start, end, t0, T, stuck_before, options_.average_periods);
      }
      // A stiff (small-eps tanh) orbit can settle onto a period-to-period jitter of the
      // integration above 20 rtol: once the residual has stopped falling for 16 periods,
      // goes up as often as down (noise, not a slow contraction still under way) and
      // sits below the noise ceiling, the orbit is periodic to integration accuracy.
      if (residual < 0.5 * best_residual) best_residual = residual, stagnant = 0, rises = 0;
      else ++stagnant, rises += residual > last_residual;
      if (stagnant >= 16 && 2 * rises >= stagnant && residual <= noise_ceiling * options_.integration.rtol) {
        out.settle_residual = residual;
        return finish(out, start, end, t0, T, stuck_before, options_.average_periods);
      }
      if (shots_ > 0 && residual > 0.5 * last_residual) ++failed_shots;  // Newton is not contracting here
      last_residual = residual;
      // The monodromy's perturbed periods must come from the integrator that made this one:
      // after a hand-over to BDF within the period, shoot from the next.
      const bool same_integrator = integrator_.hand_overs() == hand_overs_before;
      if (shooting_after > 0 && plain >= shooting_after && failed_shots < 2 && shots_ < 20 && same_integrator) {
        ++shots_;
        out.periods += use_variational_ ? 1 : dimension;
        const Boundary next = shooting_step(t_start, T, start, end, ref, w);
        integrator_.reset(t0, next[0], next[1], next.data() + 2);  // the forcing is T-periodic: restart here
        plain = shooting_after - 1;  // shoot again after one period if still not settled
      }
    }
    if (options_.unsettled == SteadyStateOptions::Unsettled::summarise) return summarise_unsettled(out, t0, T);
    throw SteadyStateError("no periodic steady state after " + std::to_string(options_.max_periods) +
                           " periods at omega = " + std::to_string(w) + " rad/s, Y = " +
                           std::to_string(osc_->excitation.Y) +
                           " m: the response may be sub-harmonic, quasi-periodic or chaotic, or very lightly "
                           "damped; raise max_periods or loosen settle_tol");
  }

  /// Floquet multipliers of the orbit finish() ended on.
  void floquet(SteadyState& out) {
    const double ref = std::max(out.Z, scale_ * 1e-6);
    Matrix A;
    A = use_variational_ ? variational_monodromy(orbit_t_, orbit_x_, ref) : central_difference_monodromy(ref);
    out.periods += use_variational_ ? 1 : 2 * dimension;
    bool solved = false;
    out.floquet_multipliers = detail::eigenvalues(A, solved);
    out.floquet_max = 0.0;
    for (const std::complex<double>& mu : out.floquet_multipliers)
      out.floquet_max = std::max(out.floquet_max, std::abs(mu));
    out.stability_computed = solved && std::isfinite(out.floquet_max);
    out.stable = out.stability_computed && out.floquet_max < 1.0 + options_.stability_tol;
  }

  /// The monodromy at x (a period boundary at t0) by central differences of the period map.
  Matrix central_difference_monodromy(double ref) {
    constexpr double delta = 1e-5;  // relative perturbation: O(delta^2) truncation, O(rtol / delta) noise
    Matrix A;
    for (int j = 0; j < dimension; ++j) {
      Boundary xp = orbit_x_, xm = orbit_x_;
      const double h = delta * (j == 1 ? ref * w_ : ref);
      xp[j] += h;
      xm[j] -= h;
      const Boundary Pp = period_map(orbit_t_, T_, xp), Pm = period_map(orbit_t_, T_, xm);
      for (int i = 0; i < dimension; ++i) A(i, j) = (Pp[i] - Pm[i]) / (2 * h);
    }
    return A;
  }
  /// The monodromy at x (a period boundary at t0) from one period of the variational equations.
  /// The columns start as perturbations of ref in z and ref w in v, so their tolerances are the motion's.
  Matrix variational_monodromy(double t0, const Boundary& x, double ref) {
    if constexpr (!variational) {
      (void)t0, (void)x, (void)ref;
      throw std::logic_error("variational monodromy of an oscillator with law states");
    } else {
      using Integrator = TimeIntegrator<Osc, true>;
      constexpr int col = Integrator::VARIATIONAL;
      const double h[2] = {ref, ref * w_};
      typename Integrator::State y{};
      y[Z_] = x[0];
      y[V_] = x[1];
      y[col] = h[0];      // column 0: (dz, dv) = (h0, 0)
      y[col + 3] = h[1];  // column 1: (0, h1)
      variational_.reset(t0, y);
      const typename Integrator::State& e = variational_.advance_to(t0 + T_);
      Matrix A;
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) A(i, j) = e[std::size_t(col + 2 * j + i)] / h[j];
      return A;
    }
  }
  /// Both integrators start by the same rule; the monodromy's may also have handed over to BDF.
  std::string integrator_name() const {
    const std::string name = integrator_.integrator_name();
    if constexpr (variational) {
      const std::string other = variational_.integrator_name();
      if (other.size() > name.size()) return other;  // "dopri5+cvode-bdf" against "dopri5"
    }
    return name;
  }
  long rhs_evaluations() const {
    if constexpr (variational) return integrator_.rhs_evaluations() + variational_.rhs_evaluations();
    else return integrator_.rhs_evaluations();
  }

  void begin_period(double z) { z_min_ = z_max_ = z; }
  void note(double z) { z_min_ = std::min(z_min_, z); z_max_ = std::max(z_max_, z); }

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
  /// Newton step on the period map x -> P(x): the period just integrated is P(start); the
  /// monodromy comes from the variational equations, or from one more period from each
  /// perturbed component (forward differences) with law states.
  /// Falls back to the plain iterate when the step is singular or implausibly long.
  Boundary shooting_step(double t_start, double T, const State& start, const State& end, double ref, double w) {
    const Boundary x = boundary(start), P = boundary(end);
    std::array<double, dimension * dimension> A;
    Boundary step;
    if (use_variational_) {
      const Matrix M = variational_monodromy(t_start, x, ref);
      for (int i = 0; i < dimension; ++i)
        for (int j = 0; j < dimension; ++j) A[i * dimension + j] = M(i, j) - (i == j);
    } else {
      for (int j = 0; j < dimension; ++j) {
        Boundary xp = x;
        const double h = 1e-6 * (j == 1 ? ref * w : ref);
        xp[j] += h;
        const Boundary Pp = period_map(t_start, T, xp);
        for (int i = 0; i < dimension; ++i) A[i * dimension + j] = (Pp[i] - P[i]) / h - (i == j);
      }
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

  /// The measures of a motion that never repeated, over its next `unsettled_periods` periods.
  SteadyState summarise_unsettled(SteadyState out, double t0, double T) {
    const State start = integrator_.state();
    const double stuck_before = integrator_.stuck_time();
    const State end = integrate_period(t0 + T, out);
    out.periodic = false;
    return finish(out, start, end, t0 + T, T, stuck_before, options_.unsettled_periods);
  }

  /// Integrates on to `t_end` (one period on), z's extremes on the way in z_min_, z_max_; returns the end state.
  State integrate_period(double t_end, SteadyState& out) {
    begin_period(integrator_.state()[Z_]);
    const State end = integrator_.advance_to(t_end);
    note(end[Z_]);
    ++out.periods;
    return end;
  }

  /// One period (start -> end, ending at t0) is in hand; averages over K periods in all.
  SteadyState finish(SteadyState out, const State& start, const State& end, double t0, double T,
                     double stuck_before, int K) {
    State s = start, e = end;
    const std::array<double, 3> e_states_start = osc_->state_energy(start.data() + LAW_STATES);
    double zmin = z_min_, zmax = z_max_;
    double stuck0 = stuck_before;
    for (int k = 1; k < K; ++k) {
      e = integrate_period(t0 + k * T, out);
      zmin = std::min(zmin, z_min_);
      zmax = std::max(zmax, z_max_);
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
    out.phase1 = std::remainder(std::atan2(-a1, b1) - osc_->excitation.phi, 2.0 * pi);
    out.stick_fraction = (integrator_.stuck_time() - stuck0) / span;
    out.P_harvest = (e[E_HARVESTED] - s[E_HARVESTED] - (e_states_end[0] - e_states_start[0])) / span;
    out.P_loss = (e[E_LOST] - s[E_LOST] - (e_states_end[1] - e_states_start[1])) / span;
    out.P_in = (e[E_IN] - s[E_IN]) / span;
    out.energy_imbalance = out.P_in > 0 ? std::abs(out.P_in - out.P_harvest - out.P_loss) / out.P_in : 0.0;
    out.rhs_evaluations = rhs_evaluations();
    orbit_t_ = integrator_.time();
    orbit_x_ = boundary(integrator_.state());
    if (out.Z < 1e-14 * std::max(1.0, std::abs(out.z_mean))) out.Z = 0.0;  // held stuck the whole period
    return out;
  }

  SteadyStateOptions options_;
  TimeIntegrator<Osc> integrator_;
  VariationalIntegrator variational_;  // the monodromy's period (without law states)
  bool use_variational_;               // the monodromy from variational_, not from differences
  const Osc* osc_ = nullptr;
  double z_min_ = 0.0, z_max_ = 0.0;
  double w_ = 0.0, T_ = 0.0, scale_ = 1.0;  // of the oscillator being solved
  int shots_ = 0;                           // shooting steps of the last settle()
  double orbit_t_ = 0.0;                    // a period boundary of the settled orbit
  Boundary orbit_x_{};                      // and its boundary state there
};

/// Steady state of one oscillator (Odeint-style free function).
template <class Osc>
SteadyState steady_state(const Osc& osc, SteadyStateOptions options = {}) {
  SteadyStateSolver<Osc> solver(osc, options);
  return solver.solve(osc);
}

}  // namespace nlh
