// Multi-harmonic harmonic balance: Newton on the AFT residual (hb_residual.hpp),
// the derived quantities of a periodic solution, and its stability
// (hb_stability.hpp).
//
// Set-valued laws (Coulomb, Stribeck) are exact by default: the dynamic
// Lagrangian scheme (dynamic_lagrangian.hpp) sticks and slips as the law says,
// so the harmonics converge to the nonsmooth solution and the stuck fraction of
// the period is reported. HbFriction::tanh keeps the older regularisation
// sgn(v) -> tanh(v / eps). Laws with internal states are sampled along the
// periodic orbit of their states.
//
// Public surface: solve_multi_harmonic (one point), and MultiHarmonicSolver
// for repeated solves and continuation: set_frequency / set_amplitude,
// evaluate + residual / jacobian / dR_dw / dR_dY, newton, describe.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "../oscillator.hpp"
#include "first_harmonic.hpp"
#include "hb_residual.hpp"
#include "hb_solution.hpp"
#include "hb_stability.hpp"

namespace nlh {

/// Harmonic balance of one oscillator type. Holds the residual (a copy of the
/// oscillator whose excitation (w, Y) may be changed between solves, the AFT
/// basis and all work buffers), so repeated solves do not allocate per iteration.
template <class Osc>
class MultiHarmonicSolver {
  static_assert(std::is_same_v<typename Osc::excitation_type, HarmonicBase>,
                "harmonic balance needs a harmonic excitation (HarmonicBase): the response is sought as a "
                "Fourier series in the excitation frequency.");

 public:
  MultiHarmonicSolver(const Osc& osc, const MultiHarmonicOptions& options)
      : options_((options.validate(), options)), residual_(checked(osc), options.harmonics,
                                                           samples_for(osc, options), friction_for(osc, options)) {
    if (residual_.friction() == AftFriction::tanh) residual_.set_eps(automatic_eps());
    if (residual_.friction() == AftFriction::lagrangian)
      residual_.set_closure_damping(closure_damping_of(osc));
  }

  const MultiHarmonicOptions& options() const { return options_; }
  const Osc& oscillator() const { return residual_.oscillator(); }
  int harmonics() const { return residual_.harmonics(); }
  int time_samples() const { return residual_.time_samples(); }
  int size() const { return residual_.size(); }
  /// True when tanh-regularised set-valued laws can exert a force (eps matters).
  bool has_active_friction() const { return residual_.friction() == AftFriction::tanh; }
  /// True when set-valued laws are treated exactly (dynamic Lagrangian).
  bool exact_friction() const { return residual_.friction() == AftFriction::lagrangian; }

  void set_frequency(double w) { require_positive("omega", w); residual_.oscillator().excitation.w = w; }
  void set_amplitude(double Y) { require_nonnegative("Y", Y); residual_.oscillator().excitation.Y = Y; }
  double eps() const { return residual_.eps(); }
  void set_eps(double eps) { residual_.set_eps(require_positive("eps", eps)); }

  /// A tenth of the mass-line velocity w Y m / M: the floor of every tanh velocity scale.
  double velocity_floor() const {
    const Osc& o = oscillator();
    return 0.1 * o.excitation.w * o.excitation.Y * o.m / o.M;
  }
  /// Velocity scale for eps at the current (w, Y): w Z_FH, at least velocity_floor().
  double velocity_scale() const { return velocity_scale_of(oscillator()); }
  /// tanh eps the options ask for at the current (w, Y).
  double automatic_eps() const {
    if (options_.eps > 0) return options_.eps;
    return options_.eps_relative * std::max(velocity_scale(), 1e-300);
  }
  /// eps_relative times the peak velocity of a solution x, at least the floor
  /// (continuation: the regularised solution is smooth through the threshold).
  double eps_for(const Eigen::VectorXd& x) const {
    if (options_.eps > 0) return options_.eps;
    const double vmax = oscillator().excitation.w * (residual_.basis().Ed * x).cwiseAbs().maxCoeff();
    return options_.eps_relative * std::max({vmax, velocity_floor(), 1e-300});
  }

  /// Coefficients of the first-harmonic HB solution (zero when it predicts no motion).
  Eigen::VectorXd first_harmonic_guess() const {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(size());
    const FirstHarmonic fh = solve_first_harmonic(oscillator());
    if (fh.moving) {
      const double lag = oscillator().excitation.phi + fh.phase;  // z = Z sin(w t - lag)
      x[1] = -fh.Z * std::sin(lag);
      x[2] = fh.Z * std::cos(lag);
    }
    return x;
  }
  /// A guess of any harmonic count, truncated or zero-padded to this H.
  Eigen::VectorXd fit_guess(const Eigen::VectorXd& guess) const {
    if (guess.size() < 1 || guess.size() % 2 == 0)
      throw InvalidParameter("parameter 'guess' must hold 2H+1 Fourier coefficients [a0, a1, b1, ...], got " +
                             std::to_string(guess.size()) + " values");
    if (!guess.allFinite()) throw InvalidParameter("parameter 'guess' has a non-finite coefficient");
    Eigen::VectorXd x = Eigen::VectorXd::Zero(size());
    const Eigen::Index m = std::min<Eigen::Index>(size(), guess.size());
    x.head(m) = guess.head(m);
    return x;
  }

  /// R(x) at the current excitation; with `jacobian` also dR/dx, dR/dw and dR/dY.
  void evaluate(const Eigen::VectorXd& x, bool jacobian) { residual_.evaluate(x, jacobian); }
  const Eigen::VectorXd& residual() const { return residual_.residual(); }
  const Eigen::MatrixXd& jacobian() const { return residual_.jacobian(); }
  const Eigen::VectorXd& dR_dw() const { return residual_.dR_dw(); }
  const Eigen::VectorXd& dR_dY() const { return residual_.dR_dY(); }
  double force_scale() const { return residual_.force_scale(); }
  double relative_residual() const { return residual_.relative_residual(); }
  /// See AftResidual::constant_term_floor (added to J(0, 0) when factoring).
  double constant_term_floor() const { return residual_.constant_term_floor(); }

  /// Full solve at the current (w, Y) from `guess`: derived quantities, stability.
  /// Exact friction: a failed Newton is retried from the tanh solution. tanh: by
  /// homotopy in eps (a 3^6 times wider tanh, narrowed by factors of 3).
  PeriodicSolution solve(const Eigen::VectorXd& guess) {
    const Eigen::VectorXd x0 = fit_guess(guess);
    if (residual_.friction() == AftFriction::none) return newton(x0);
    if (residual_.friction() == AftFriction::lagrangian) return solve_exact(x0);
    return solve_tanh(x0);
  }
  PeriodicSolution solve() { return solve(first_harmonic_guess()); }

  /// Damped Newton at the current (w, Y). Throws HarmonicBalanceError.
  PeriodicSolution newton(Eigen::VectorXd x) {
    int iterations = 0;
    x = newton_coefficients(std::move(x), &iterations);
    return describe(x, iterations, relative_residual());
  }
  /// Newton's converged coefficients only (no derived quantities, no stability).
  Eigen::VectorXd newton_coefficients(Eigen::VectorXd x, int* iterations = nullptr);

  /// Derived quantities of a converged x at the current excitation, stability if asked.
  PeriodicSolution describe(const Eigen::VectorXd& x, int iterations, double residual);

  /// Floquet multipliers of s (exact stick-slip: with the saltation matrices).
  void floquet(PeriodicSolution& s) {
    if (has_active_friction()) residual_.set_eps(s.eps);
    evaluate(s.coefficients, false);
    floquet_from_samples(s);
  }

 private:
  static const Osc& checked(const Osc& osc) {
    Osc copy = osc;
    copy.validate();
    return osc;
  }
  static bool friction_active(const Osc& osc) {
    return Osc::has_friction && (osc.stick_limit(+1) > 0.0 || osc.stick_limit(-1) > 0.0);
  }
  static AftFriction friction_for(const Osc& osc, const MultiHarmonicOptions& o) {
    if (!friction_active(osc)) return AftFriction::none;
    return o.friction == HbFriction::tanh ? AftFriction::tanh : AftFriction::lagrangian;
  }
  static double velocity_scale_of(const Osc& osc) {
    const double floor = 0.1 * osc.excitation.w * osc.excitation.Y * osc.m / osc.M;
    const FirstHarmonic fh = solve_first_harmonic(osc);
    return std::max(fh.moving ? osc.excitation.w * fh.Z : 0.0, floor);
  }
  // a power of 2 >= 8H and >= 16; exact friction >= 32H (the steps of u are first
  // order: bench_hb_friction's Z error in the stick-slip band falls from 16H to
  // 32H samples); tanh: >= 2 samples in its transition (~eps / |v|max in theta)
  static int samples_for(const Osc& osc, const MultiHarmonicOptions& o) {
    if (o.time_samples > 0) return o.time_samples;
    double need = std::max(8.0 * o.harmonics, 16.0);
    const AftFriction f = friction_for(osc, o);
    if (f == AftFriction::lagrangian) need = std::max(need, 32.0 * o.harmonics);
    if (f == AftFriction::tanh) {
      const double ratio = o.eps > 0 ? velocity_scale_of(osc) / o.eps : 1.0 / o.eps_relative;
      need = std::max(need, 4.0 * pi * std::min(ratio, 1e5));
    }
    int N = 16;
    while (N < need && N < (1 << 16)) N *= 2;
    return N;
  }
  // beta of the exact-friction step (hb_residual.hpp, which raises it to at least
  // 0.5 M w: the period map of the defect then contracts fast, so a sample that
  // changes between stuck and sliding changes R's Jacobian little; with 0.05 M w
  // Newton stalled on the paper's cubic + Coulomb level curve at resonance, where
  // the motion stops for a few samples at each reversal): the linear damping at
  // rest, as the high harmonics feel it, and more than the steepest velocity
  // weakening, so the slip correction is unique.
  static double closure_damping_of(const Osc& osc) {
    std::array<double, std::max(Osc::state_count, 1)> rest{};
    osc.rest_states(rest.data());
    const double c = osc.forces_with_states(0.0, 0.0, rest.data(), FrictionPhase::stuck, 1.0).dv;
    return std::max(c, 2.0 * velocity_weakening(osc));
  }

  PeriodicSolution solve_exact(const Eigen::VectorXd& x0);
  PeriodicSolution solve_tanh(const Eigen::VectorXd& x0);
  bool line_search(Eigen::VectorXd& x, const Eigen::VectorXd& dx, double rnorm);
  void floquet_from_samples(PeriodicSolution& s);
  Eigen::Matrix2d smooth_monodromy(const PeriodicSolution& s);
  Eigen::MatrixXd state_monodromy(const PeriodicSolution& s);
  Eigen::Matrix2d stick_slip_monodromy_of(const PeriodicSolution& s);
  double refine_extremum(const Eigen::VectorXd& x, double th0, double z0, int sign) const;
  void stick_slip_extent(PeriodicSolution& s) const;
  [[noreturn]] void fail(int iterations, double residual, const char* why) const;

  MultiHarmonicOptions options_;
  AftResidual<Osc> residual_;
  Eigen::VectorXd dx_, trial_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
};

template <class Osc>
PeriodicSolution MultiHarmonicSolver<Osc>::solve_exact(const Eigen::VectorXd& x0) {
  try {
    return newton(x0);
  } catch (const HarmonicBalanceError&) {
    MultiHarmonicOptions o = options_;  // the smooth tanh solution is close: start from it
    o.friction = HbFriction::tanh;
    o.stability = false;
    o.time_samples = 0;
    MultiHarmonicSolver<Osc> smooth(oscillator(), o);
    const Eigen::VectorXd guess = smooth.solve(x0).coefficients;
    return newton(guess);  // throws with its own message
  }
}

template <class Osc>
PeriodicSolution MultiHarmonicSolver<Osc>::solve_tanh(const Eigen::VectorXd& x0) {
  const double target = automatic_eps();
  residual_.set_eps(target);
  try {
    return newton(x0);
  } catch (const HarmonicBalanceError&) {
    Eigen::VectorXd x = x0;
    for (int k = 6; k >= 1; --k) {
      residual_.set_eps(target * std::pow(3.0, k));
      try {
        x = newton_coefficients(x);
      } catch (const HarmonicBalanceError&) {
        if (k == 6) x = x0;  // a very wide tanh failed too: keep trying from the guess
      }
    }
    residual_.set_eps(target);
    return newton(x);  // throws with the final stage's message
  }
}

template <class Osc>
Eigen::VectorXd MultiHarmonicSolver<Osc>::newton_coefficients(Eigen::VectorXd x, int* iterations) {
  int it = 0;
  residual_.evaluate(x, true, false);  // Newton needs no dR/dw, dR/dY
  double rnorm = residual().norm();
  for (;;) {
    const double scale = force_scale();
    if (!std::isfinite(rnorm)) fail(it, rnorm / scale, "the residual is not finite");
    if (rnorm <= options_.tolerance * scale) break;
    if (it >= options_.max_iterations) fail(it, rnorm / scale, "the iteration limit was reached");
    ++it;
    Eigen::MatrixXd J = jacobian();
    J(0, 0) += constant_term_floor();
    lu_.compute(J);
    dx_ = lu_.solve(-residual());
    if (!dx_.allFinite()) fail(it, rnorm / scale, "the Jacobian is singular");
    if (!line_search(x, dx_, rnorm)) fail(it, rnorm / scale, "the Newton direction does not reduce the residual (stagnation)");
    rnorm = residual().norm();
  }
  if (iterations) *iterations = it;
  return x;
}

// Backtracking on |R|; if no step decreases it enough, the least bad one that
// decreases it at all. On success x is updated and evaluated with its Jacobian.
template <class Osc>
bool MultiHarmonicSolver<Osc>::line_search(Eigen::VectorXd& x, const Eigen::VectorXd& dx, double rnorm) {
  double alpha = 1.0, best_alpha = 1.0, best = std::numeric_limits<double>::infinity();
  for (int ls = 0; ls < 14; ++ls, alpha *= 0.5) {
    trial_ = x + alpha * dx;
    evaluate(trial_, false);
    const double r = residual().norm();
    if (r < best) { best = r; best_alpha = alpha; }
    if (r <= (1.0 - 1e-4 * alpha) * rnorm) {
      x = trial_;
      residual_.evaluate(x, true, false);
      return true;
    }
  }
  if (!(best < rnorm)) {
    evaluate(x, false);
    return false;
  }
  x += best_alpha * dx;
  residual_.evaluate(x, true, false);
  return true;
}

template <class Osc>
PeriodicSolution MultiHarmonicSolver<Osc>::describe(const Eigen::VectorXd& x, int iterations, double residual) {
  evaluate(x, false);
  const Osc& osc = oscillator();
  const HarmonicBase& e = osc.excitation;
  const int N = time_samples();
  PeriodicSolution s;
  s.coefficients = x;
  s.harmonics = harmonics();
  s.time_samples = N;
  s.w = e.w;
  s.Y = e.Y;
  s.eps = has_active_friction() ? eps() : 0.0;
  s.converged = true;
  s.iterations = iterations;
  s.residual_norm = residual;
  s.Z1 = std::hypot(x[1], x[2]);
  s.phase1 = std::remainder(std::atan2(-x[1], x[2]) - e.phi, 2.0 * pi);
  // extremes: best sample, then Newton on dz/dth = 0 within one sample spacing
  const Eigen::VectorXd& z = residual_.z();
  Eigen::Index jmax = 0, jmin = 0;
  z.maxCoeff(&jmax);
  z.minCoeff(&jmin);
  const double zmax = refine_extremum(x, 2.0 * pi * double(jmax) / N, z[jmax], +1);
  const double zmin = refine_extremum(x, 2.0 * pi * double(jmin) / N, z[jmin], -1);
  s.Z = 0.5 * (zmax - zmin);
  s.z_mean = 0.5 * (zmax + zmin);
  if (exact_friction()) stick_slip_extent(s);
  // average powers by quadrature over the AFT samples
  const double F0 = osc.m * e.w * e.w * e.Y;
  const Eigen::VectorXd& v = residual_.v();
  double pin = 0;
  for (int j = 0; j < N; ++j) pin += F0 * std::sin(2.0 * pi * j / N - e.phi) * v[j];
  s.P_harvest = residual_.harvested_power();
  s.P_loss = residual_.lost_power();
  s.P_in = pin / N;
  s.stick_fraction = exact_friction() ? residual_.stick_fraction() : (has_active_friction() ? -1.0 : 0.0);
  s.moving = exact_friction() ? s.stick_fraction < 1.0 : s.Z > 0.0;
  if (options_.stability) floquet_from_samples(s);
  return s;
}

// floquet() when the AFT samples are those of s (as right after describe)
template <class Osc>
void MultiHarmonicSolver<Osc>::floquet_from_samples(PeriodicSolution& s) {
  if constexpr (Osc::state_count > 0) {
    // exact stick-slip beside the states would need saltation matrices for them: not determined
    if (exact_friction()) return;
    const Eigen::MatrixXd P = state_monodromy(s);
    const Eigen::VectorXcd mu = Eigen::EigenSolver<Eigen::MatrixXd>(P, false).eigenvalues();
    if (!mu.allFinite()) return;
    std::vector<std::complex<double>> sorted(mu.data(), mu.data() + mu.size());
    std::sort(sorted.begin(), sorted.end(), [](auto a, auto b) { return std::abs(a) > std::abs(b); });
    s.floquet_multipliers = {sorted[0], sorted[1]};   // the two of largest modulus
    s.max_floquet_multiplier = std::abs(sorted[0]);
    s.stable = s.max_floquet_multiplier < 1.0 + options_.stability_tolerance;
    s.stability_computed = true;
  } else {
    const Eigen::Matrix2d P = exact_friction() ? stick_slip_monodromy_of(s) : smooth_monodromy(s);
    const FloquetResult r = floquet_of(P, options_.stability_tolerance);
    s.floquet_multipliers = r.multipliers;
    s.max_floquet_multiplier = r.max_modulus;
    s.stable = r.stable;
    s.stability_computed = true;
  }
}

// The variational equations of (z, z', law states) along the HB motion, the states on
// their periodic orbit along it (periodic_states_along on the same steps), by the
// exponential midpoint rule: exact exponentials of the frozen (2 + n) x (2 + n) matrix,
// so the stiff decay of pre-sliding states needs no small steps (and gives multipliers
// near 0, as it should, not near -1 as the trapezoidal rule would).
template <class Osc>
Eigen::MatrixXd MultiHarmonicSolver<Osc>::state_monodromy(const PeriodicSolution& s) {
  const Osc& osc = oscillator();
  constexpr int n = Osc::state_count, dim = 2 + n;
  const double w = s.w, T = 2.0 * pi / w;
  const double eps = has_active_friction() ? s.eps : 1.0;
  const int steps = options_.floquet_steps > 0 ? options_.floquet_steps : std::max(1024, time_samples());
  const double h = T / steps;
  auto motion = [&](double t) {
    const SeriesValue p = series_at(s.coefficients, w * t);
    return std::pair<double, double>{p.z, w * p.dz};
  };
  std::vector<double> states(std::size_t(steps) * n);   // at t_k = k h
  osc.for_each_law_with_states([&](const auto& law, int offset) {
    constexpr int m = state_count_v<std::decay_t<decltype(law)>>;
    std::vector<double> samples(std::size_t(steps) * m);
    periodic_states_along(law, motion, T, steps, std::max(s.Z, 1e-12), nullptr, samples.data());
    for (int k = 0; k < steps; ++k)
      for (int i = 0; i < m; ++i) states[std::size_t(k) * n + std::size_t(offset + i)] = samples[std::size_t(k) * m + i];
  });
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(dim, dim), A(dim, dim);
  double y[n];
  for (int k = 0; k < steps; ++k) {
    const double t = (k + 0.5) * h;
    // plain variables, not a structured binding: the lambda below captures them (C++17)
    const std::pair<double, double> zv = motion(t);
    const double z = zv.first, v = zv.second;
    for (int i = 0; i < n; ++i)
      y[i] = 0.5 * (states[std::size_t(k) * n + i] + states[std::size_t((k + 1) % steps) * n + i]);
    A.setZero();
    const ForceSample f = osc.forces_with_states(z, v, y, FrictionPhase::smooth, eps);
    A(0, 1) = 1.0;
    A(1, 0) = (osc.excitation.ddrive_dz(t, z, v, osc.m) - f.dz) / osc.M;
    A(1, 1) = (osc.excitation.ddrive_dv(t, z, v, osc.m) - f.dv) / osc.M;
    osc.for_each_law_with_states([&](const auto& law, int offset) {
      constexpr int m = state_count_v<std::decay_t<decltype(law)>>;
      double d_dz[m], d_dv[m], d_ds[m * m], df[m];
      law.state_jacobian(z, v, y + offset, d_dz, d_dv, d_ds);
      law.dforce_ds(z, v, y + offset, df);
      for (int i = 0; i < m; ++i) {
        A(2 + offset + i, 0) = d_dz[i];
        A(2 + offset + i, 1) = d_dv[i];
        for (int j = 0; j < m; ++j) A(2 + offset + i, 2 + offset + j) = d_ds[i * m + j];
        A(1, 2 + offset + i) = -df[i] / osc.M;
      }
    });
    P = expm(h * A) * P;
  }
  return P;
}

// >= 1024 steps, >= N/2 (2 Gauss points per step resolve tanh transitions as the
// samples do) and 16 per natural period keep the Magnus error ~ (h omega)^4 / 1000 small
template <class Osc>
Eigen::Matrix2d MultiHarmonicSolver<Osc>::smooth_monodromy(const PeriodicSolution& s) {
  const Osc& osc = oscillator();
  const double w = s.w, M = osc.M, T = 2.0 * pi / w;
  const double eps = has_active_friction() ? s.eps : 1.0;
  int steps = options_.floquet_steps;
  if (steps == 0) {
    double omega = w;
    const Eigen::VectorXd& z = residual_.z();
    for (int j = 0; j < time_samples(); ++j)
      omega = std::max(omega, std::sqrt(std::abs(osc.forces(z[j], residual_.v()[j], FrictionPhase::smooth, eps).dz) / M));
    steps = int(std::min(1e6, std::max({0.5 * time_samples(), 1024.0, std::ceil(16.0 * T * omega / (2.0 * pi))})));
  }
  auto A_at = [&](double t) {
    const SeriesValue p = series_at(s.coefficients, w * t);
    const ForceSample f = osc.forces(p.z, w * p.dz, FrictionPhase::smooth, eps);
    return (Eigen::Matrix2d() << 0.0, 1.0, -f.dz / M, -f.dv / M).finished();
  };
  return magnus_flow(A_at, 0.0, T / steps, steps);
}

template <class Osc>
Eigen::Matrix2d MultiHarmonicSolver<Osc>::stick_slip_monodromy_of(const PeriodicSolution& s) {
  const Osc& osc = oscillator();
  const double w = s.w, M = osc.M, T = 2.0 * pi / w, F0 = osc.m * w * w * s.Y;
  const int N = time_samples();
  const int total = options_.floquet_steps > 0 ? options_.floquet_steps : std::max(1024, N);
  const int substeps = std::max(1, (total + N - 1) / N);
  auto sliding = [](int d) { return d > 0 ? FrictionPhase::slip_positive : FrictionPhase::slip_negative; };
  auto A_at = [&](double t, int d) {
    const SeriesValue p = series_at(s.coefficients, w * t);
    const ForceSample f = osc.forces(p.z, w * p.dz, sliding(d), 1.0);
    return (Eigen::Matrix2d() << 0.0, 1.0, -f.dz / M, -f.dv / M).finished();
  };
  auto accel = [&](double t, int d) {
    const double z = series_at(s.coefficients, w * t).z;
    return (F0 * std::sin(w * t - osc.excitation.phi) - osc.forces(z, 0.0, sliding(d), 1.0).total) / M;
  };
  const StickLimits limits = stick_limits_of(osc);
  auto can_stick = [&](double t) {
    const double z = series_at(s.coefficients, w * t).z;
    const double holding = F0 * std::sin(w * t - osc.excitation.phi) - osc.forces(z, 0.0, FrictionPhase::stuck, 1.0).total;
    return holding >= limits.lower && holding <= limits.upper;
  };
  return stick_slip_monodromy(residual_.phase().data(), N, T, substeps, A_at, accel, can_stick);
}

template <class Osc>
double MultiHarmonicSolver<Osc>::refine_extremum(const Eigen::VectorXd& x, double th0, double z0, int sign) const {
  const double span = 2.0 * pi / time_samples();
  double th = th0, best = z0;
  for (int i = 0; i < 8; ++i) {
    const SeriesValue p = series_at(x, th);
    if (sign * p.z > sign * best) best = p.z;
    if (!(sign * p.d2z < 0.0)) break;  // not locally concave towards the extremum
    const double step = -p.dz / p.d2z;
    if (!std::isfinite(step) || std::abs(th + step - th0) > span) break;
    th += step;
    if (std::abs(step) < 1e-15) {
      const double z = series_at(x, th).z;
      if (sign * z > sign * best) best = z;
      break;
    }
  }
  return best;
}

// Z and z_mean of the displacement whose velocity is the stick-slip one of the
// steps (its first H harmonics are the series; it holds still where the mass
// sticks, which the truncated series only approximates; bench_hb_friction
// compares the two in the stick-slip band).
template <class Osc>
void MultiHarmonicSolver<Osc>::stick_slip_extent(PeriodicSolution& s) const {
  const Eigen::VectorXd& u = residual_.stick_slip_velocity();
  const int N = time_samples();
  const double h = 2.0 * pi / (s.w * N);
  Eigen::VectorXd z(N);
  double run = 0.0;
  for (int j = 0; j < N; ++j) z[j] = run += h * u[j];  // implicit Euler, as the steps
  z.array() += s.coefficients[0] - z.mean();
  s.Z = 0.5 * (z.maxCoeff() - z.minCoeff());
  s.z_mean = 0.5 * (z.maxCoeff() + z.minCoeff());
}

template <class Osc>
void MultiHarmonicSolver<Osc>::fail(int iterations, double residual, const char* why) const {
  std::ostringstream msg;
  msg.precision(6);
  msg << "multi-harmonic harmonic balance (H = " << harmonics() << ", N = " << time_samples() << " time samples";
  if (has_active_friction()) msg << ", eps = " << eps() << " m/s";
  if (exact_friction()) msg << ", exact friction";
  msg << ") did not converge at omega = " << oscillator().excitation.w << " rad/s, Y = " << oscillator().excitation.Y
      << " m after " << iterations << " Newton iterations: " << why << "; relative residual " << residual
      << " (tolerance " << options_.tolerance << "). Try a starting guess from a nearby converged solution "
      << "(continuation), more iterations (max_iterations), a looser tolerance";
  if (has_active_friction()) msg << ", a larger eps or eps_relative, or more time_samples";
  if (exact_friction()) msg << ", or more time_samples";
  msg << ".";
  throw HarmonicBalanceError(msg.str());
}

/// Periodic solution of a harmonically base-excited oscillator by multi-harmonic
/// HB, started from the first-harmonic solution.
template <class Osc>
PeriodicSolution solve_multi_harmonic(const Osc& osc, const MultiHarmonicOptions& options = {}) {
  MultiHarmonicSolver<Osc> solver(osc, options);
  return solver.solve();
}

/// ... started from `guess` (Fourier coefficients [a0, a1, b1, ...] of any H, truncated or zero-padded).
template <class Osc>
PeriodicSolution solve_multi_harmonic(const Osc& osc, const MultiHarmonicOptions& options,
                                      const Eigen::VectorXd& guess) {
  MultiHarmonicSolver<Osc> solver(osc, options);
  return solver.solve(guess);
}

/// ... started from a previous solution (e.g. at a nearby w or Y, or at a lower H).
template <class Osc>
PeriodicSolution solve_multi_harmonic(const Osc& osc, const MultiHarmonicOptions& options,
                                      const PeriodicSolution& guess) {
  return solve_multi_harmonic(osc, options, guess.coefficients);
}

}  // namespace nlh
