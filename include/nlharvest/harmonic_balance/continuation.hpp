// Pseudo-arclength continuation of multi-harmonic HB solutions in the excitation
// frequency w or amplitude Y, following folds (Duffing), with the stability of
// every point; and sampling of a single-valued branch at given parameter values.
//
// Unknowns u = (x, lambda). Arclength is measured in scaled variables
// (|dx| / x_scale)^2 + (dlambda / lambda_scale)^2 with lambda_scale the
// parameter interval and x_scale the largest |x| met so far, so steps are
// balanced between the response and the parameter. Predictor: the unit tangent;
// corrector: Newton on [R(x, lambda) = 0; tangent . (u - u_predicted) = 0];
// the step adapts to the corrector's iteration count and to the turning angle
// of the tangent. A sign change of dlambda/ds brackets a turning point, which is
// then located (Illinois on the step length) and inserted into the branch.
// With exact (dynamic Lagrangian) friction the branch passes from rest (the
// no-motion branch, x = 0, every sample stuck) through stick-slip to continuous
// sliding as one piecewise-smooth curve: no restart, no homotopy; while the
// mass sticks throughout, its position is undetermined, which
// constant_term_floor() takes out of the linear systems.
// With tanh-regularised set-valued laws and automatic eps, eps is eps_relative times the peak
// velocity of the previous point, floored at a tenth of the mass-line velocity
// at the predicted parameter (MultiHarmonicSolver::eps_for), and frozen during
// that corrector; every point records the eps it solves exactly.
#pragma once
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "multi_harmonic.hpp"

namespace nlh {

enum class ContinuationParameter { frequency, amplitude };

inline const char* to_string(ContinuationParameter p) {
  return p == ContinuationParameter::frequency ? "omega" : "Y";
}

struct ContinuationOptions {
  MultiHarmonicOptions hb{};
  double initial_step = 0.01;      // scaled arclength (the parameter interval has length 1)
  double min_step = 1e-7;
  double max_step = 0.05;
  int max_points = 20000;
  int target_iterations = 4;       // corrector iterations aimed at; fewer grow the step, more shrink it
  int max_corrector_iterations = 12;
  double max_angle = 0.25;         // rad, largest turn of the tangent accepted in one step
  bool locate_turning_points = true;

  void validate() const {
    hb.validate();
    require_positive("initial_step", initial_step);
    require_positive("min_step", min_step);
    require_positive("max_step", max_step);
    if (!(min_step <= initial_step && initial_step <= max_step))
      throw InvalidParameter("parameters must satisfy min_step <= initial_step <= max_step");
    if (max_points < 2) throw InvalidParameter("parameter 'max_points' must be >= 2");
    if (target_iterations < 1) throw InvalidParameter("parameter 'target_iterations' must be >= 1");
    if (max_corrector_iterations < 2) throw InvalidParameter("parameter 'max_corrector_iterations' must be >= 2");
    require_positive("max_angle", max_angle);
  }
};

namespace detail {

template <class Solver>
void set_continuation_parameter(Solver& solver, ContinuationParameter p, double value) {
  if (p == ContinuationParameter::frequency) solver.set_frequency(value);
  else solver.set_amplitude(value);
}

template <class Osc>
class Continuation {
 public:
  Continuation(const Osc& osc, ContinuationParameter p, const ContinuationOptions& o)
      : solver_(osc, o.hb), options_(o), param_(p), n_(solver_.size()) {
    A_.resize(n_ + 1, n_ + 1);
    rhs_.resize(n_ + 1);
  }

  std::vector<PeriodicSolution> run(double from, double to, const Eigen::VectorXd* guess) {
    set_interval(from, to);
    const double direction = to > from ? 1.0 : -1.0;
    std::vector<PeriodicSolution> branch;
    Eigen::VectorXd x, tx;
    double lambda = from, tl = direction;
    branch.push_back(first_point(guess, direction, x, tx, tl));
    double ds = options_.initial_step, s = 0.0;
    while (int(branch.size()) < options_.max_points) {
      if (solver_.has_active_friction()) {  // eps at the predicted parameter, frozen for this step
        const double predicted = lambda + ds * tl;
        set_param(predicted > 0 ? predicted : lambda);
        solver_.set_eps(solver_.eps_for(x));
      }
      Eigen::VectorXd xn, txn;
      double ln = 0.0, tln = 0.0, residual = 0.0;
      int iterations = 0;
      if (!step(x, lambda, tx, tl, ds, xn, ln, txn, tln, iterations, residual)) {
        ds *= 0.5;
        if (ds < options_.min_step) fail(lambda, "the corrector failed even at the smallest step (min_step)");
        continue;
      }
      // reject sharp turns: they mean a step over a fold or onto another branch
      if (turns_sharply(tx, tl, txn, tln) && ds > options_.min_step) {
        ds = std::max(0.5 * ds, options_.min_step);
        continue;
      }
      if ((ln - to) * direction >= 0.0) {  // end of the interval: the last point exactly at `to`
        branch.push_back(point_at_end(x, lambda, xn, ln, tln, s, ds));
        return branch;
      }
      if ((ln - from) * direction < -0.05 * lscale_)
        fail(ln, "the branch turned back and left the interval: it does not connect the start to the end");
      if (options_.locate_turning_points && tl * tln < 0.0) {  // turning point between the two points?
        PeriodicSolution fold;
        if (locate_turning_point(x, lambda, tx, tl, ds, tln, fold, s)) branch.push_back(fold);
      }
      set_param(ln);
      s += ds;
      branch.push_back(solver_.describe(xn, iterations, residual));
      branch.back().arclength = s;
      branch.back().dparam_ds = tln;
      x = xn;
      lambda = ln;
      xscale_ = std::max(xscale_, x.norm());
      tx = txn;
      tl = tln;
      normalise(tx, tl);
      ds = adapted_step(ds, iterations);
    }
    fail(lambda, "max_points was reached before the end of the interval (raise max_points or max_step)");
  }

 private:
  void set_interval(double from, double to) {
    const char* pname = to_string(param_);
    require_finite(pname, from);
    require_finite(pname, to);
    if (param_ == ContinuationParameter::frequency) {
      if (!(from > 0) || !(to > 0))
        throw InvalidParameter("continuation in omega needs omega_start > 0 and omega_end > 0");
    } else if (!(from > 0) || !(to > 0)) {
      throw InvalidParameter("continuation in Y needs Y_start > 0 and Y_end > 0");
    }
    if (from == to) throw InvalidParameter(std::string("continuation needs ") + pname + "_start != " + pname + "_end");
    from_ = from;
    to_ = to;
    lscale_ = std::abs(to - from);
  }
  // The solution at `from` (from `guess` when given) and its unit tangent (x, tx, tl), oriented towards `to`.
  PeriodicSolution first_point(const Eigen::VectorXd* guess, double direction, Eigen::VectorXd& x,
                               Eigen::VectorXd& tx, double& tl) {
    set_param(from_);
    PeriodicSolution first = guess ? solver_.solve(*guess) : solver_.solve();
    x = first.coefficients;
    xscale_ = std::max(x.norm(), displacement_floor());
    // initial tangent: [J, R_l; 0, 1] t = [0; 1]
    solver_.evaluate(x, true);
    Eigen::MatrixXd J = solver_.jacobian();
    J(0, 0) += solver_.constant_term_floor();
    tx = J.partialPivLu().solve(-dR_dl()) * direction;
    tl = direction;
    normalise(tx, tl);
    first.dparam_ds = tl;
    return first;
  }
  // The point exactly at `to_`, from the step (x, l) -> (xn, ln) that passed it.
  PeriodicSolution point_at_end(const Eigen::VectorXd& x, double l, const Eigen::VectorXd& xn, double ln, double tln,
                                double s, double ds) {
    const double a = (to_ - l) / (ln - l);
    set_param(to_);
    PeriodicSolution last = solver_.newton(x + a * (xn - x));
    last.arclength = s + a * ds;
    last.dparam_ds = tln;
    return last;
  }
  bool turns_sharply(const Eigen::VectorXd& tx, double tl, const Eigen::VectorXd& txn, double tln) const {
    return std::acos(std::clamp(weighted_dot(tx, tl, txn, tln), -1.0, 1.0)) > options_.max_angle;
  }
  // the step grows when the corrector converged quickly and shrinks when it struggled
  double adapted_step(double ds, int iterations) const {
    if (iterations < options_.target_iterations) ds *= 1.5;
    else if (iterations > options_.target_iterations + 1) ds *= 0.6;
    return std::clamp(ds, options_.min_step, options_.max_step);
  }
  void set_param(double l) { set_continuation_parameter(solver_, param_, l); }
  const Eigen::VectorXd& dR_dl() const {
    return param_ == ContinuationParameter::frequency ? solver_.dR_dw() : solver_.dR_dY();
  }
  // a displacement scale for a branch that starts at rest (x = 0): the base
  // amplitude seen by the mass, (m / M) Y, at the largest Y of the branch
  double displacement_floor() const {
    const auto& o = solver_.oscillator();
    const double Y = param_ == ContinuationParameter::amplitude ? std::max(from_, to_) : o.excitation.Y;
    return std::max(o.m / o.M * Y, 1e-12);
  }
  double wx() const { return 1.0 / (xscale_ * xscale_); }
  double wl() const { return 1.0 / (lscale_ * lscale_); }
  double weighted_dot(const Eigen::VectorXd& ax, double al, const Eigen::VectorXd& bx, double bl) const {
    return wx() * ax.dot(bx) + wl() * al * bl;
  }
  void normalise(Eigen::VectorXd& tx, double& tl) const {
    const double norm = std::sqrt(weighted_dot(tx, tl, tx, tl));
    tx /= norm;
    tl /= norm;
  }

  // Predictor-corrector from (x, l) along the unit tangent (tx, tl) by ds; on
  // success the new point and its unit tangent (oriented along the old one).
  bool step(const Eigen::VectorXd& x, double l, const Eigen::VectorXd& tx, double tl, double ds,
            Eigen::VectorXd& xn, double& ln, Eigen::VectorXd& txn, double& tln, int& iterations, double& residual) {
    xn = x + ds * tx;
    ln = l + ds * tl;
    const Eigen::VectorXd xp = xn;
    const double lp = ln;
    const double tol = options_.hb.tolerance;
    for (iterations = 0; iterations <= options_.max_corrector_iterations; ++iterations) {
      if (param_ == ContinuationParameter::frequency && !(ln > 0)) return false;
      if (param_ == ContinuationParameter::amplitude && !(ln >= 0)) return false;
      set_param(ln);
      solver_.evaluate(xn, true);
      residual = solver_.relative_residual();
      if (!std::isfinite(residual)) return false;
      const double hyper = weighted_dot(tx, tl, xn - xp, ln - lp);
      if (iterations > 0 && residual <= tol && std::abs(hyper) <= 1e-10 * ds) break;
      if (iterations == options_.max_corrector_iterations) return false;
      assemble(tx, tl);
      rhs_.head(n_) = -solver_.residual();
      rhs_[n_] = -hyper;
      lu_.compute(A_);
      const Eigen::VectorXd du = lu_.solve(rhs_);
      if (!du.allFinite()) return false;
      xn += du.head(n_);
      ln += du[n_];
    }
    if (iterations > options_.max_corrector_iterations) return false;
    // tangent at the new point: [J, R_l; t_old^T W] t = [0; 1]
    assemble(tx, tl);
    rhs_.setZero();
    rhs_[n_] = 1.0;
    lu_.compute(A_);
    const Eigen::VectorXd t = lu_.solve(rhs_);
    if (!t.allFinite()) return false;
    txn = t.head(n_);
    tln = t[n_];
    normalise(txn, tln);
    return true;
  }
  void assemble(const Eigen::VectorXd& tx, double tl) {
    A_.topLeftCorner(n_, n_) = solver_.jacobian();
    A_(0, 0) += solver_.constant_term_floor();
    A_.col(n_).head(n_) = dR_dl();
    A_.row(n_).head(n_) = wx() * tx.transpose();
    A_(n_, n_) = wl() * tl;
  }

  // Finds the step in (0, ds) where dlambda/ds of the tangent vanishes (Illinois).
  bool locate_turning_point(const Eigen::VectorXd& x, double l, const Eigen::VectorXd& tx, double tl, double ds,
                            double tl_end, PeriodicSolution& fold, double s0) {
    double a = 0.0, fa = tl, b = ds, fb = tl_end;
    Eigen::VectorXd xn, txn;
    double ln = 0, tln = 0, best_s = 0;
    Eigen::VectorXd best_x;
    double best_l = 0, best_t = 0;
    int best_it = 0;
    double best_r = 0;
    int side = 0;
    for (int k = 0; k < 60; ++k) {
      double c = (a * fb - b * fa) / (fb - fa);
      if (!(c > a && c < b)) c = 0.5 * (a + b);
      int it;
      double r;
      if (!step(x, l, tx, tl, c, xn, ln, txn, tln, it, r)) return false;
      best_s = c; best_x = xn; best_l = ln; best_t = tln; best_it = it; best_r = r;
      if (std::abs(tln) < 1e-12 || (b - a) < 1e-12 * ds) break;
      if ((tln > 0) == (fb > 0)) {
        b = c; fb = tln;
        if (side == -1) fa *= 0.5;
        side = -1;
      } else {
        a = c; fa = tln;
        if (side == +1) fb *= 0.5;
        side = +1;
      }
    }
    set_param(best_l);
    fold = solver_.describe(best_x, best_it, best_r);
    fold.arclength = s0 + best_s;
    fold.dparam_ds = best_t;
    fold.turning_point = true;
    return true;
  }

  [[noreturn]] void fail(double lambda, const char* why) const {
    std::ostringstream msg;
    msg.precision(6);
    msg << "continuation in " << to_string(param_) << " from " << from_ << " to " << to_
        << " (H = " << solver_.harmonics() << ") stopped at " << to_string(param_) << " = " << lambda << ": "
        << why << ". Try a smaller initial_step or max_step, a larger max_angle, or more harmonics/time samples.";
    throw HarmonicBalanceError(msg.str());
  }

  MultiHarmonicSolver<Osc> solver_;
  ContinuationOptions options_;
  ContinuationParameter param_;
  int n_;
  double from_ = 0, to_ = 0, lscale_ = 1, xscale_ = 1;
  Eigen::MatrixXd A_;
  Eigen::VectorXd rhs_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
};

}  // namespace detail

/// Branch of periodic solutions from parameter `from` to `to` (w in rad/s or Y in m),
/// following folds; each point carries its stability. Throws HarmonicBalanceError.
template <class Osc>
std::vector<PeriodicSolution> continue_branch(const Osc& osc, ContinuationParameter parameter, double from,
                                              double to, const ContinuationOptions& options = {}) {
  options.validate();
  detail::Continuation<Osc> c(osc, parameter, options);
  return c.run(from, to, nullptr);
}
/// ... with a starting guess for the first point (coefficients of any H).
template <class Osc>
std::vector<PeriodicSolution> continue_branch(const Osc& osc, ContinuationParameter parameter, double from,
                                              double to, const ContinuationOptions& options,
                                              const Eigen::VectorXd& guess) {
  options.validate();
  detail::Continuation<Osc> c(osc, parameter, options);
  return c.run(from, to, &guess);
}

/// Frequency response from w_start to w_end [rad/s] at the oscillator's Y.
template <class Osc>
std::vector<PeriodicSolution> continue_in_frequency(const Osc& osc, double w_start, double w_end,
                                                    const ContinuationOptions& options = {}) {
  return continue_branch(osc, ContinuationParameter::frequency, w_start, w_end, options);
}
/// Level curve from Y_start to Y_end [m] at the oscillator's w.
template <class Osc>
std::vector<PeriodicSolution> continue_in_amplitude(const Osc& osc, double Y_start, double Y_end,
                                                    const ContinuationOptions& options = {}) {
  return continue_branch(osc, ContinuationParameter::amplitude, Y_start, Y_end, options);
}

/// Indices of the located turning points of a branch.
inline std::vector<std::size_t> turning_points(const std::vector<PeriodicSolution>& branch) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < branch.size(); ++i)
    if (branch[i].turning_point) idx.push_back(i);
  return idx;
}

/// Solutions at the given parameter values, each started from the previous one
/// (natural-parameter sweep, as a slow experimental sweep would follow the
/// response; on a multi-valued response it jumps at a fold). A point that does
/// not converge from its predecessor is reached by halving the parameter step
/// (up to 2^10 sub-steps), then tried from the first-harmonic guess.
template <class Osc>
std::vector<PeriodicSolution> sample_branch(const Osc& osc, ContinuationParameter parameter,
                                            const std::vector<double>& values,
                                            const MultiHarmonicOptions& options = {}) {
  MultiHarmonicSolver<Osc> solver(osc, options);
  auto set = [&](double l) { detail::set_continuation_parameter(solver, parameter, l); };
  std::vector<PeriodicSolution> out;
  out.reserve(values.size());
  for (double l : values) {
    require_finite(to_string(parameter), l);
    if (out.empty()) {
      set(l);
      out.push_back(solver.solve());
      continue;
    }
    // sub-steps from the previous value towards l
    const double l0 = parameter == ContinuationParameter::frequency ? out.back().w : out.back().Y;
    Eigen::VectorXd x = out.back().coefficients;
    double reached = l0;
    double h = l - l0;
    bool done = false;
    int halvings = 0;
    while (!done) {
      const double target = std::abs(l - reached) <= std::abs(h) ? l : reached + h;
      set(target);
      try {
        const bool final_point = target == l;
        PeriodicSolution p = solver.solve(x);
        x = p.coefficients;
        reached = target;
        if (final_point) { out.push_back(std::move(p)); done = true; }
      } catch (const HarmonicBalanceError&) {
        if (++halvings > 10) {
          set(l);
          out.push_back(solver.solve());  // last resort; throws with its own message
          done = true;
        }
        h *= 0.5;
      }
    }
  }
  return out;
}

/// Frequency sweep at the oscillator's Y.
template <class Osc>
std::vector<PeriodicSolution> sweep_frequency(const Osc& osc, const std::vector<double>& w,
                                              const MultiHarmonicOptions& options = {}) {
  return sample_branch(osc, ContinuationParameter::frequency, w, options);
}
/// Amplitude sweep at the oscillator's w.
template <class Osc>
std::vector<PeriodicSolution> sweep_amplitude(const Osc& osc, const std::vector<double>& Y,
                                              const MultiHarmonicOptions& options = {}) {
  return sample_branch(osc, ContinuationParameter::amplitude, Y, options);
}

}  // namespace nlh
