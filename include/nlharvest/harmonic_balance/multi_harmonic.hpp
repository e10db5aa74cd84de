// Multi-harmonic harmonic balance with alternating frequency-time (AFT)
// evaluation of the force laws, and the stability of its periodic solutions.
//
// With theta = w t the periodic response of  M z'' + f(z, z') = m w^2 Y sin(theta - phi)
// is sought as
//   z(theta) = a0 + sum_{k=1..H} a_k cos(k theta) + b_k sin(k theta),
// unknowns x = [a0, a1, b1, ..., aH, bH] (the constant term carries offsets and
// asymmetric laws). The residual is the Galerkin projection of the equation of
// motion on the same basis:
//   R(x) = L(w) x + P f(E x, w E' x) - F_ext,   L = diag(0, -M w^2 k^2),
// where E (E') maps coefficients to samples of z (dz/dtheta) at N equally spaced
// theta_j, and P projects samples back onto the basis (AFT). The laws are only
// ever evaluated through Oscillator::forces (their value and z/v derivatives),
// with set-valued laws tanh-regularised with a velocity scale eps, so a new
// law works here with no per-law code.
//
// The Jacobian is assembled analytically from the sampled derivatives:
//   dR/dx = L + P diag(df/dz) E + w P diag(df/dv) E'.
// Instead of forming the O(H^2 N) triple products, the discrete Fourier sums
// of df/dz and df/dv up to 2H are taken (O(H N)) and the products are filled by
// the product-to-sum identities (O(H^2)); this is exact for the discrete sums,
// not an approximation.
//
// Stability: Floquet multipliers from the monodromy matrix, integrating the
// variational equations  M dz'' + f_z(t) dz + f_v(t) dz' = 0  over one period
// along the HB orbit with a fourth-order Magnus integrator (coefficients from
// the reconstructed z(t), v(t); exact 2x2 exponentials, so stiff tanh friction
// needs no tiny steps). Chosen over Hill's method because Hill's truncated eigenproblem
// yields 2(2H+1) eigenvalues of which only 2 are meaningful and the sorting is
// unreliable at low H (exactly where H = 1, 3 are used), while the 2x2
// monodromy matrix is cheap, unambiguous and as accurate as the step. Caveat:
// the orbit is the HB approximation, so at low H (H = 1) the multipliers near a
// fold are approximate too: |mu| reaches 1 a little away from HB's own fold.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "../oscillator.hpp"
#include "first_harmonic.hpp"

namespace nlh {

/// Thrown when harmonic balance (or continuation) fails to converge; the message
/// says where, after how many iterations, the residual, and what to try.
struct HarmonicBalanceError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct MultiHarmonicOptions {
  int harmonics = 5;             // H: harmonics 1..H plus the constant term
  int time_samples = 0;          // N AFT samples per period; 0 = automatic (a power of 2 >= 8H, >= 16,
                                 // and fine enough to resolve the tanh transition of set-valued laws)
  double eps = 0.0;              // m/s, tanh velocity scale for set-valued laws; 0 = automatic:
                                 // eps_relative times the velocity amplitude of the first-harmonic solution
  double eps_relative = 1e-2;    // used when eps = 0
  double tolerance = 1e-10;      // converged when |R| <= tolerance * force scale
  int max_iterations = 60;       // Newton iterations
  bool stability = true;         // compute Floquet multipliers
  int floquet_steps = 0;         // Magnus steps per period for the monodromy matrix; 0 = automatic
  double stability_tolerance = 1e-6;  // stable when max |multiplier| < 1 + this

  void validate() const {
    if (harmonics < 1)
      throw InvalidParameter("parameter 'harmonics' must be >= 1, got " + std::to_string(harmonics));
    if (harmonics > 1000)
      throw InvalidParameter("parameter 'harmonics' must be <= 1000, got " + std::to_string(harmonics));
    if (time_samples != 0 && time_samples < 4 * harmonics + 1)
      throw InvalidParameter("parameter 'time_samples' must be 0 (automatic) or >= 4 * harmonics + 1 = " +
                             std::to_string(4 * harmonics + 1) + " (so cubic terms do not alias), got " +
                             std::to_string(time_samples));
    require_nonnegative("eps", eps);
    require_positive("eps_relative", eps_relative);
    require_positive("tolerance", tolerance);
    if (max_iterations < 1)
      throw InvalidParameter("parameter 'max_iterations' must be >= 1, got " + std::to_string(max_iterations));
    if (floquet_steps < 0)
      throw InvalidParameter("parameter 'floquet_steps' must be >= 0 (0 = automatic), got " +
                             std::to_string(floquet_steps));
    require_nonnegative("stability_tolerance", stability_tolerance);
  }
};

/// One periodic solution of harmonic balance.
struct PeriodicSolution {
  // z(t) = a0 + sum_k a_k cos(k w t) + b_k sin(k w t), same time origin as the excitation
  Eigen::VectorXd coefficients;  // m, [a0, a1, b1, ..., aH, bH]
  int harmonics = 0;             // H
  int time_samples = 0;          // N
  double w = 0.0;                // rad/s
  double Y = 0.0;                // m
  double eps = 0.0;              // m/s, tanh scale used for set-valued laws (0 when there are none)
  double Z = 0.0;                // m, half peak-to-peak of z(t) (fine reconstruction)
  double z_mean = 0.0;           // m, (max + min) / 2
  double Z1 = 0.0;               // m, first-harmonic amplitude
  double phase1 = 0.0;           // rad, lag of the first harmonic behind the drive (as SteadyState::phase1)
  double P_harvest = 0.0;        // W, average power of the harvested laws
  double P_loss = 0.0;           // W, average power of the lost laws
  double P_in = 0.0;             // W, average power put in by the base
  bool converged = false;
  int iterations = 0;            // Newton iterations (of the last eps stage when an eps homotopy was needed)
  double residual_norm = 0.0;    // |R| / force scale at the end
  // stability (when computed)
  bool stability_computed = false;
  bool stable = false;
  double max_floquet_multiplier = 0.0;                   // max |mu|
  std::array<std::complex<double>, 2> floquet_multipliers{};
  // continuation only
  double arclength = 0.0;        // scaled arclength along the branch
  double dparam_ds = 0.0;        // d(parameter)/ds of the unit tangent; changes sign at turning points
  bool turning_point = false;    // located fold (d(parameter)/ds = 0)

  /// z(t) [m] and z'(t) [m/s] from the coefficients.
  double displacement(double t) const { return evaluate(t, 0); }
  double velocity(double t) const { return evaluate(t, 1); }

 private:
  double evaluate(double t, int derivative) const {
    double sum = derivative == 0 ? coefficients[0] : 0.0;
    for (int k = 1; k <= harmonics; ++k) {
      const double c = std::cos(k * w * t), s = std::sin(k * w * t);
      const double a = coefficients[2 * k - 1], b = coefficients[2 * k];
      sum += derivative == 0 ? a * c + b * s : k * w * (-a * s + b * c);
    }
    return sum;
  }
};

/// Sample and projection matrices of the AFT for (H, N), shared between solves.
struct AftBasis {
  int H = 0, N = 0;
  Eigen::MatrixXd E;    // N x (2H+1): basis [1, cos k th, sin k th] at th_j = 2 pi j / N
  Eigen::MatrixXd Ed;   // N x (2H+1): d/dth of the basis
  Eigen::MatrixXd Q;    // (4H+1) x N: (1/N) [1, cos m th_j, sin m th_j], m = 1..2H (discrete Fourier sums)

  AftBasis(int harmonics, int samples) : H(harmonics), N(samples) {
    const int n = 2 * H + 1;
    E.resize(N, n);
    Ed.resize(N, n);
    Q.resize(4 * H + 1, N);
    for (int j = 0; j < N; ++j) {
      E(j, 0) = 1.0;
      Ed(j, 0) = 0.0;
      Q(0, j) = 1.0 / N;
      for (int m = 1; m <= 2 * H; ++m) {
        // reduce m j mod N first so the angle stays small and exact
        const double th = 2.0 * pi * double((long(m) * j) % N) / N;
        const double c = std::cos(th), s = std::sin(th);
        Q(2 * m - 1, j) = c / N;
        Q(2 * m, j) = s / N;
        if (m <= H) {
          E(j, 2 * m - 1) = c;
          E(j, 2 * m) = s;
          Ed(j, 2 * m - 1) = -m * s;
          Ed(j, 2 * m) = m * c;
        }
      }
    }
  }
};

/// Cached AFT basis for (H, N): built once, shared (thread-safe).
inline std::shared_ptr<const AftBasis> aft_basis(int H, int N) {
  static std::mutex mutex;
  static std::map<std::pair<int, int>, std::shared_ptr<const AftBasis>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find({H, N});
  if (it != cache.end()) return it->second;
  if (cache.size() >= 32) cache.clear();  // bounded: sweeps use a handful of (H, N)
  auto basis = std::make_shared<const AftBasis>(H, N);
  cache.emplace(std::make_pair(H, N), basis);
  return basis;
}

/// Harmonic balance of one oscillator type. Holds a copy of the oscillator whose
/// excitation (w, Y) may be changed between solves, the AFT basis and all work
/// buffers, so repeated solves (sweeps, continuation) do not allocate per iteration.
template <class Osc>
class MultiHarmonicSolver {
  static_assert(std::is_same_v<typename Osc::excitation_type, HarmonicBase>,
                "harmonic balance needs a harmonic excitation (HarmonicBase): the response is sought as a "
                "Fourier series in the excitation frequency.");

 public:
  MultiHarmonicSolver(const Osc& osc, const MultiHarmonicOptions& options)
      : options_((options.validate(), options)), osc_(osc), H_(options.harmonics), n_(2 * options.harmonics + 1) {
    osc_.validate();
    friction_ = Osc::has_friction && (osc_.stick_limit(+1) > 0.0 || osc_.stick_limit(-1) > 0.0);
    N_ = options_.time_samples > 0 ? options_.time_samples : automatic_samples();
    basis_ = aft_basis(H_, N_);
    z_.resize(N_); v_.resize(N_); f_.resize(N_); fz_.resize(N_); fv_.resize(N_); fh_.resize(N_); fl_.resize(N_);
    tmp_.resize(N_);
    cz_.resize(4 * H_ + 1); cv_.resize(4 * H_ + 1);
    R_.resize(n_); Fnl_.resize(n_); Fext_.resize(n_); dR_dw_.resize(n_); dR_dY_.resize(n_);
    J_.resize(n_, n_);
    eps_ = options_.eps > 0 ? options_.eps : automatic_eps();
  }

  const MultiHarmonicOptions& options() const { return options_; }
  const Osc& oscillator() const { return osc_; }
  int harmonics() const { return H_; }
  int time_samples() const { return N_; }
  int size() const { return n_; }
  /// True when some set-valued law can exert a force (eps matters).
  bool has_active_friction() const { return friction_; }

  void set_frequency(double w) { require_positive("omega", w); osc_.excitation.w = w; }
  void set_amplitude(double Y) { require_nonnegative("Y", Y); osc_.excitation.Y = Y; }
  double eps() const { return eps_; }
  void set_eps(double eps) { eps_ = require_positive("eps", eps); }

  /// A tenth of the mass-line velocity w Y m / M: the floor of every velocity
  /// scale for eps, which keeps eps finite where friction holds the mass.
  double velocity_floor() const {
    const HarmonicBase& e = osc_.excitation;
    return 0.1 * e.w * e.Y * osc_.m / osc_.M;
  }
  /// Velocity scale for eps at the current (w, Y): the first-harmonic velocity
  /// amplitude w Z_FH, at least velocity_floor().
  double velocity_scale() const {
    const FirstHarmonic fh = solve_first_harmonic(osc_);
    return std::max(fh.moving ? osc_.excitation.w * fh.Z : 0.0, velocity_floor());
  }
  /// eps the options ask for at the current (w, Y).
  double automatic_eps() const {
    if (options_.eps > 0) return options_.eps;
    return options_.eps_relative * std::max(velocity_scale(), 1e-300);
  }
  /// eps_relative times the peak velocity of a solution x, at least the floor.
  /// Continuation uses it (x = the previous point) because the regularised
  /// solution, unlike first-harmonic HB, is smooth through the break-out
  /// threshold, where Z_FH grows like a root and would make eps jump.
  double eps_for(const Eigen::VectorXd& x) {
    if (options_.eps > 0) return options_.eps;
    v_.noalias() = basis_->Ed * x;
    const double vmax = osc_.excitation.w * v_.cwiseAbs().maxCoeff();
    return options_.eps_relative * std::max({vmax, velocity_floor(), 1e-300});
  }

  /// Coefficients of the first-harmonic HB solution (zero when it predicts no motion).
  Eigen::VectorXd first_harmonic_guess() const {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n_);
    const FirstHarmonic fh = solve_first_harmonic(osc_);
    if (fh.moving) {
      const double lag = osc_.excitation.phi + fh.phase;  // z = Z sin(w t - lag)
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
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n_);
    const Eigen::Index m = std::min<Eigen::Index>(n_, guess.size());
    x.head(m) = guess.head(m);
    return x;
  }

  /// R(x) at the current excitation and eps; with `jacobian` also dR/dx, dR/dw and dR/dY.
  void evaluate(const Eigen::VectorXd& x, bool jacobian) {
    sample(x);
    project(x, jacobian);
  }

  /// The projections of evaluate() from the samples of the last sample(x) call.
  void project(const Eigen::VectorXd& x, bool jacobian) {
    const AftBasis& b = *basis_;
    const HarmonicBase& e = osc_.excitation;
    const double w = e.w, M = osc_.M;
    Fnl_.noalias() = b.Q.topRows(n_) * f_;
    Fnl_.tail(n_ - 1) *= 2.0;
    // drive m w^2 Y sin(th - phi) = m w^2 Y (cos(phi) sin th - sin(phi) cos th)
    const double F0 = osc_.m * w * w * e.Y;
    Fext_.setZero();
    Fext_[1] = -F0 * std::sin(e.phi);
    Fext_[2] = F0 * std::cos(e.phi);
    R_ = Fnl_ - Fext_;
    double linear_norm2 = 0.0;
    for (int k = 1; k <= H_; ++k) {
      const double l = -M * w * w * k * k;
      R_[2 * k - 1] += l * x[2 * k - 1];
      R_[2 * k] += l * x[2 * k];
      linear_norm2 += l * l * (x[2 * k - 1] * x[2 * k - 1] + x[2 * k] * x[2 * k]);
    }
    force_scale_ = std::max({F0, std::sqrt(linear_norm2), Fnl_.norm(), 1e-300});
    if (!jacobian) return;

    cz_.noalias() = b.Q * fz_;
    cv_.noalias() = b.Q * fv_;
    // J = L + A(f_z) + w A(f_v) D, A(g)_{rc} = weight_r * mean(g psi_r phi_c)
    for (int r = 0; r < n_; ++r) {
      const int kr = (r + 1) / 2;
      const bool rsin = r > 0 && r % 2 == 0;
      const double weight = r == 0 ? 1.0 : 2.0;
      for (int c = 0; c < n_; ++c) {
        const int lc = (c + 1) / 2;
        const bool csin = c > 0 && c % 2 == 0;
        J_(r, c) = weight * product_mean(cz_, kr, rsin, lc, csin);
        // (A(f_v) D): column cos l gets -l * A(f_v)(., sin l), column sin l gets l * A(f_v)(., cos l)
        if (lc > 0) {
          const double dv = csin ? lc * product_mean(cv_, kr, rsin, lc, false)
                                 : -lc * product_mean(cv_, kr, rsin, lc, true);
          J_(r, c) += w * weight * dv;
        }
      }
    }
    for (int k = 1; k <= H_; ++k) {
      J_(2 * k - 1, 2 * k - 1) -= M * w * w * k * k;
      J_(2 * k, 2 * k) -= M * w * w * k * k;
    }
    // dR/dw at fixed coefficients and eps: v = w E' x, L ~ w^2, drive ~ w^2
    tmp_ = fv_.cwiseProduct(v_) / w;
    dR_dw_.noalias() = b.Q.topRows(n_) * tmp_;
    dR_dw_.tail(n_ - 1) *= 2.0;
    for (int k = 1; k <= H_; ++k) {
      dR_dw_[2 * k - 1] -= 2.0 * M * w * k * k * x[2 * k - 1];
      dR_dw_[2 * k] -= 2.0 * M * w * k * k * x[2 * k];
    }
    dR_dw_ -= 2.0 / w * Fext_;
    // dR/dY: the drive is linear in Y
    dR_dY_.setZero();
    dR_dY_[1] = osc_.m * w * w * std::sin(e.phi);
    dR_dY_[2] = -osc_.m * w * w * std::cos(e.phi);
  }

  const Eigen::VectorXd& residual() const { return R_; }
  const Eigen::MatrixXd& jacobian() const { return J_; }
  const Eigen::VectorXd& dR_dw() const { return dR_dw_; }
  const Eigen::VectorXd& dR_dY() const { return dR_dY_; }
  double force_scale() const { return force_scale_; }
  double relative_residual() const { return R_.norm() / force_scale_; }

  /// Full solve at the current (w, Y): eps from the options (automatic: from the
  /// first-harmonic velocity here), Newton from `guess`, derived quantities, stability.
  /// With set-valued laws a failed Newton is retried by homotopy in eps: solve
  /// with a 3^6 times wider tanh (smooth, easy), then narrow it by factors of 3
  /// back to the asked eps, each stage started from the previous solution.
  PeriodicSolution solve(const Eigen::VectorXd& guess) {
    const Eigen::VectorXd x0 = fit_guess(guess);
    if (!friction_) return newton(x0);
    const double target = automatic_eps();
    eps_ = target;
    try {
      return newton(x0);
    } catch (const HarmonicBalanceError&) {
      Eigen::VectorXd x = x0;
      for (int k = 6; k >= 1; --k) {
        eps_ = target * std::pow(3.0, k);
        try {
          x = newton_coefficients(x);
        } catch (const HarmonicBalanceError&) {
          if (k == 6) x = x0;  // a very wide tanh failed too: keep trying from the guess
        }
      }
      eps_ = target;
      return newton(x);  // throws with the final stage's message
    }
  }
  PeriodicSolution solve() { return solve(first_harmonic_guess()); }

  /// Damped Newton at the current (w, Y) and eps. Throws HarmonicBalanceError.
  PeriodicSolution newton(Eigen::VectorXd x) {
    int iterations = 0;
    x = newton_coefficients(std::move(x), &iterations);
    return describe(x, iterations, R_.norm() / force_scale_);
  }

  /// Newton's converged coefficients only (no derived quantities, no stability).
  Eigen::VectorXd newton_coefficients(Eigen::VectorXd x, int* iterations = nullptr) {
    int it = 0;
    evaluate(x, true);
    double rnorm = R_.norm();
    for (;;) {
      if (!std::isfinite(rnorm)) fail(it, rnorm / force_scale_, "the residual is not finite");
      if (rnorm <= options_.tolerance * force_scale_) break;
      if (it >= options_.max_iterations) fail(it, rnorm / force_scale_, "the iteration limit was reached");
      ++it;
      lu_.compute(J_);
      dx_ = lu_.solve(-R_);
      if (!dx_.allFinite()) fail(it, rnorm / force_scale_, "the Jacobian is singular");
      // backtracking line search on |R|; if no step decreases it, take the least bad one
      double alpha = 1.0, best_alpha = 1.0, best = std::numeric_limits<double>::infinity();
      bool accepted = false;
      for (int ls = 0; ls < 14; ++ls, alpha *= 0.5) {
        trial_ = x + alpha * dx_;
        evaluate(trial_, false);
        const double r = R_.norm();
        if (r < best) { best = r; best_alpha = alpha; }
        if (r <= (1.0 - 1e-4 * alpha) * rnorm) { accepted = true; break; }
      }
      if (!accepted && !(best < rnorm)) {
        evaluate(x, false);
        fail(it, rnorm / force_scale_, "the Newton direction does not reduce the residual (stagnation)");
      }
      if (accepted) {  // the samples are those of the accepted trial: only the Jacobian is missing
        x = trial_;
        project(x, true);
      } else {
        x += best_alpha * dx_;
        evaluate(x, true);
      }
      rnorm = R_.norm();
    }
    if (iterations) *iterations = it;
    return x;
  }

  /// Derived quantities of a converged x (at the current excitation and eps), stability if asked.
  PeriodicSolution describe(const Eigen::VectorXd& x, int iterations, double residual) {
    evaluate(x, false);
    const HarmonicBase& e = osc_.excitation;
    PeriodicSolution s;
    s.coefficients = x;
    s.harmonics = H_;
    s.time_samples = N_;
    s.w = e.w;
    s.Y = e.Y;
    s.eps = friction_ ? eps_ : 0.0;
    s.converged = true;
    s.iterations = iterations;
    s.residual_norm = residual;
    s.Z1 = std::hypot(x[1], x[2]);
    s.phase1 = std::remainder(std::atan2(-x[1], x[2]) - e.phi, 2.0 * pi);
    // extremes: best sample, then Newton on dz/dth = 0 within one sample spacing
    Eigen::Index jmax = 0, jmin = 0;
    z_.maxCoeff(&jmax);
    z_.minCoeff(&jmin);
    const double zmax = refine_extremum(x, 2.0 * pi * double(jmax) / N_, z_[jmax], +1);
    const double zmin = refine_extremum(x, 2.0 * pi * double(jmin) / N_, z_[jmin], -1);
    s.Z = 0.5 * (zmax - zmin);
    s.z_mean = 0.5 * (zmax + zmin);
    // average powers by quadrature over the AFT samples (spectrally accurate for smooth integrands)
    const double F0 = osc_.m * e.w * e.w * e.Y;
    double ph = 0, pl = 0, pin = 0;
    for (int j = 0; j < N_; ++j) {
      ph += fh_[j] * v_[j];
      pl += fl_[j] * v_[j];
      pin += F0 * std::sin(2.0 * pi * j / N_ - e.phi) * v_[j];
    }
    s.P_harvest = ph / N_;
    s.P_loss = pl / N_;
    s.P_in = pin / N_;
    if (options_.stability) floquet_from_samples(s);
    return s;
  }

  /// Floquet multipliers of s: monodromy matrix of the variational equations
  /// Phi' = A(t) Phi, A = [[0, 1], [-f_z/M, -f_v/M]], by the fourth-order Magnus
  /// integrator (two Gauss points, one commutator) with exact 2x2 exponentials.
  /// Unlike explicit Runge-Kutta it stays stable and decays correctly however
  /// stiff f_v/M is (tanh friction gives f_v ~ fs/eps, huge while creeping), so
  /// the step count only has to resolve the motion, not the stiffness.
  void floquet(PeriodicSolution& s) {
    if (friction_) eps_ = s.eps;
    sample(s.coefficients);
    floquet_from_samples(s);
  }

 private:
  // floquet() when the AFT samples are those of s (as right after describe)
  void floquet_from_samples(PeriodicSolution& s) {
    const double w = s.w, M = osc_.M, T = 2.0 * pi / w;
    const double eps = friction_ ? s.eps : 1.0;
    int steps = options_.floquet_steps;
    if (steps == 0) {
      // 2 Gauss points in each of >= N/2 steps resolve the tanh transitions as the
      // N AFT samples do; >= 1024 steps and 16 per
      // natural period keep the error of the smooth part ~ (h omega)^4 / 1000 small
      double omega = w;
      for (int j = 0; j < N_; ++j) omega = std::max(omega, std::sqrt(std::abs(fz_[j]) / M));
      steps = int(std::min(1e6, std::max({0.5 * N_, 1024.0, std::ceil(16.0 * T * omega / (2.0 * pi))})));
    }
    const double h = T / steps, g = std::sqrt(3.0) / 6.0;
    auto A_at = [&](double t, double A[2][2]) {
      double z = 0, dz = 0;
      eval_series(s.coefficients, w * t, z, dz);
      const ForceSample f = osc_.forces(z, w * dz, FrictionPhase::smooth, eps);
      A[0][0] = 0.0; A[0][1] = 1.0;
      A[1][0] = -f.dz / M; A[1][1] = -f.dv / M;
    };
    double P[2][2] = {{1, 0}, {0, 1}};
    for (int i = 0; i < steps; ++i) {
      const double t = i * h;
      double A1[2][2], A2[2][2], O[2][2], E[2][2];
      A_at(t + (0.5 - g) * h, A1);
      A_at(t + (0.5 + g) * h, A2);
      // Omega = h/2 (A1 + A2) + sqrt(3)/12 h^2 [A2, A1]
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 2; ++c) {
          const double comm = (A2[r][0] * A1[0][c] + A2[r][1] * A1[1][c]) - (A1[r][0] * A2[0][c] + A1[r][1] * A2[1][c]);
          O[r][c] = 0.5 * h * (A1[r][c] + A2[r][c]) + std::sqrt(3.0) / 12.0 * h * h * comm;
        }
      expm2(O, E);
      const double p00 = E[0][0] * P[0][0] + E[0][1] * P[1][0], p01 = E[0][0] * P[0][1] + E[0][1] * P[1][1];
      const double p10 = E[1][0] * P[0][0] + E[1][1] * P[1][0], p11 = E[1][0] * P[0][1] + E[1][1] * P[1][1];
      P[0][0] = p00; P[0][1] = p01; P[1][0] = p10; P[1][1] = p11;
    }
    const double tr = P[0][0] + P[1][1], det = P[0][0] * P[1][1] - P[0][1] * P[1][0];
    const std::complex<double> root = std::sqrt(std::complex<double>(0.25 * tr * tr - det, 0.0));
    s.floquet_multipliers = {0.5 * tr + root, 0.5 * tr - root};
    s.max_floquet_multiplier = std::max(std::abs(s.floquet_multipliers[0]), std::abs(s.floquet_multipliers[1]));
    s.stable = s.max_floquet_multiplier < 1.0 + options_.stability_tolerance;
    s.stability_computed = true;
  }

  int automatic_samples() const {
    double need = std::max(8.0 * H_, 16.0);
    if (friction_) {
      // the tanh transition lasts ~eps / |v|max in theta; keep >= 2 samples in it
      const double ratio = options_.eps > 0 ? velocity_scale() / options_.eps : 1.0 / options_.eps_relative;
      need = std::max(need, 4.0 * pi * std::min(ratio, 1e5));
    }
    int N = 16;
    while (N < need && N < (1 << 16)) N *= 2;
    return N;
  }

  // mean over samples of g * psi_r * phi_c, from g's discrete Fourier sums
  // c(m) = mean(g cos m th) (even in m), s(m) = mean(g sin m th) (odd in m)
  static double product_mean(const Eigen::VectorXd& G, int k, bool ksin, int l, bool lsin) {
    auto C = [&](int m) { m = std::abs(m); return G[m == 0 ? 0 : 2 * m - 1]; };
    auto S = [&](int m) { return m == 0 ? 0.0 : (m > 0 ? G[2 * m] : -G[-2 * m]); };
    if (!ksin && !lsin) return (k == 0 && l == 0) ? C(0) : (k == 0 || l == 0) ? C(k + l) : 0.5 * (C(k - l) + C(k + l));
    if (ksin && lsin) return 0.5 * (C(k - l) - C(k + l));
    if (ksin) return l == 0 ? S(k) : 0.5 * (S(k + l) + S(k - l));   // sin k cos l
    return k == 0 ? S(l) : 0.5 * (S(k + l) - S(k - l));             // cos k sin l
  }

  // z, v and the law forces (total, derivatives, harvested and lost parts) at the AFT samples
  void sample(const Eigen::VectorXd& x) {
    const AftBasis& b = *basis_;
    z_.noalias() = b.E * x;
    v_.noalias() = b.Ed * x;
    v_ *= osc_.excitation.w;
    const double eps = friction_ ? eps_ : 1.0;
    for (int j = 0; j < N_; ++j) {
      const ForceSample s = osc_.forces(z_[j], v_[j], FrictionPhase::smooth, eps);
      f_[j] = s.total;
      fz_[j] = s.dz;
      fv_[j] = s.dv;
      fh_[j] = s.role[int(Power::harvested)];
      fl_[j] = s.role[int(Power::lost)];
    }
  }

  // exp(B) of a 2x2 matrix in closed form: with tau = tr B, q = tau^2/4 - det B,
  // exp(B) = e^(tau/2) [C I + S (B - tau/2 I)], C = cosh sqrt(q), S = sinh(sqrt(q))/sqrt(q)
  // (cos/sin for q < 0); e^(tau/2) is folded into cosh/sinh so stiff decay cannot overflow.
  static void expm2(const double B[2][2], double E[2][2]) {
    const double half = 0.5 * (B[0][0] + B[1][1]);
    const double q = half * half - (B[0][0] * B[1][1] - B[0][1] * B[1][0]);
    double C, S;
    if (q > 1e-8) {
      const double r = std::sqrt(q);
      if (r < 1.0) {  // no cancellation in sinh
        const double e = std::exp(half);
        C = e * std::cosh(r);
        S = e * std::sinh(r) / r;
      } else {
        const double ep = std::exp(half + r), em = std::exp(half - r);
        C = 0.5 * (ep + em);
        S = 0.5 * (ep - em) / r;
      }
    } else if (q < -1e-8) {
      const double r = std::sqrt(-q), e = std::exp(half);
      C = e * std::cos(r);
      S = e * std::sin(r) / r;
    } else {  // series in q
      const double e = std::exp(half);
      C = e * (1.0 + q / 2.0 + q * q / 24.0);
      S = e * (1.0 + q / 6.0 + q * q / 120.0);
    }
    E[0][0] = C + S * (B[0][0] - half);
    E[0][1] = S * B[0][1];
    E[1][0] = S * B[1][0];
    E[1][1] = C + S * (B[1][1] - half);
  }

  // z(th) and dz/dth by the angle-addition recurrence
  void eval_series(const Eigen::VectorXd& x, double th, double& z, double& dz) const {
    const double c1 = std::cos(th), s1 = std::sin(th);
    double c = 1.0, s = 0.0;
    z = x[0];
    dz = 0.0;
    for (int k = 1; k <= H_; ++k) {
      const double cn = c * c1 - s * s1;
      s = s * c1 + c * s1;
      c = cn;
      z += x[2 * k - 1] * c + x[2 * k] * s;
      dz += k * (-x[2 * k - 1] * s + x[2 * k] * c);
    }
  }
  void eval_series2(const Eigen::VectorXd& x, double th, double& z, double& dz, double& d2z) const {
    z = x[0];
    dz = d2z = 0.0;
    for (int k = 1; k <= H_; ++k) {
      const double c = std::cos(k * th), s = std::sin(k * th), a = x[2 * k - 1], b = x[2 * k];
      z += a * c + b * s;
      dz += k * (-a * s + b * c);
      d2z -= double(k) * k * (a * c + b * s);
    }
  }
  double refine_extremum(const Eigen::VectorXd& x, double th0, double z0, int sign) const {
    const double span = 2.0 * pi / N_;
    double th = th0, best = z0;
    for (int i = 0; i < 8; ++i) {
      double z, dz, d2z;
      eval_series2(x, th, z, dz, d2z);
      if (sign * z > sign * best) best = z;
      if (!(sign * d2z < 0.0)) break;  // not locally concave towards the extremum
      const double step = -dz / d2z;
      if (!std::isfinite(step) || std::abs(th + step - th0) > span) break;
      th += step;
      if (std::abs(step) < 1e-15) { eval_series2(x, th, z, dz, d2z); if (sign * z > sign * best) best = z; break; }
    }
    return best;
  }

  [[noreturn]] void fail(int iterations, double residual, const char* why) const {
    std::ostringstream msg;
    msg.precision(6);
    msg << "multi-harmonic harmonic balance (H = " << H_ << ", N = " << N_ << " time samples";
    if (friction_) msg << ", eps = " << eps_ << " m/s";
    msg << ") did not converge at omega = " << osc_.excitation.w << " rad/s, Y = " << osc_.excitation.Y
        << " m after " << iterations << " Newton iterations: " << why << "; relative residual " << residual
        << " (tolerance " << options_.tolerance << "). Try a starting guess from a nearby converged solution "
        << "(continuation), more iterations (max_iterations), a looser tolerance";
    if (friction_) msg << ", a larger eps or eps_relative, or more time_samples";
    msg << ".";
    throw HarmonicBalanceError(msg.str());
  }

  MultiHarmonicOptions options_;
  Osc osc_;
  int H_, n_, N_ = 0;
  bool friction_ = false;
  double eps_ = 1.0;
  double force_scale_ = 1.0;
  std::shared_ptr<const AftBasis> basis_;
  Eigen::VectorXd z_, v_, f_, fz_, fv_, fh_, fl_, tmp_, cz_, cv_;
  Eigen::VectorXd R_, Fnl_, Fext_, dR_dw_, dR_dY_, dx_, trial_;
  Eigen::MatrixXd J_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
};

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
