// Bounded Levenberg-Marquardt for small nonlinear least-squares problems
// (a handful of parameters, many residuals), with Marquardt's diagonal scaling
// so parameters of very different magnitudes (kg, N s/m, N/m^3) need no manual
// scaling. Bounds are kept by projection. Residual and Jacobian are callbacks
// so the same code serves the cheap equation error and the simulation-based
// output error; independent fits (starts, simulations) run side by side on threads.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "../force_law.hpp"

namespace nlh {

/// f(i) for i in [0, n) on `threads` threads; the first exception is rethrown.
template <class F>
void parallel_for(std::size_t n, unsigned threads, F&& f) {
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex mutex;
  auto worker = [&] {
    for (std::size_t i; (i = next++) < n;) {
      try {
        f(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        next = n;
      }
    }
  };
  threads = std::max(1u, std::min<unsigned>(threads, unsigned(std::max<std::size_t>(1, n))));
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

struct LmOptions {
  int max_iterations = 40;
  double cost_tolerance = 1e-9;   // stop when the relative cost decrease is below this
  double step_tolerance = 1e-7;   // ... or every relative parameter step is below this
  double lambda0 = 1e-3;
  // 0: a full Jacobian every iteration. n > 0: a full one every n iterations and
  // Broyden rank-1 updates in between (one residual per iteration instead of one
  // per parameter: the Jacobian of an output error costs a simulation per
  // parameter); a rejected step with an updated Jacobian recomputes it in full.
  int broyden_every = 0;
};

struct LmResult {
  Eigen::VectorXd p;
  Eigen::VectorXd r;              // residual at p
  Eigen::MatrixXd J;              // Jacobian at p (last one computed or updated)
  bool jacobian_exact = false;    // J is a full Jacobian at p (not a Broyden update, not an older point)
  int jacobians = 0;              // full Jacobians computed
  double cost = 0.0;              // sum of squared residuals
  int iterations = 0;
  int evaluations = 0;
};

/// Lower bound of a parameter; positive parameters may not reach zero.
inline double lower_bound(Bound b) {
  return b == Bound::any ? -std::numeric_limits<double>::infinity() : 0.0;
}
inline double project(double value, double previous, Bound b) {
  if (b == Bound::nonnegative) return std::max(value, 0.0);
  if (b == Bound::positive) return std::max(value, 0.1 * previous);  // at most a factor 10 toward zero per step
  return value;
}

/// residual(p, r): fills r (size fixed by the first call); jacobian(p, r, J): fills J (r is the residual at p).
inline LmResult levenberg_marquardt(
    Eigen::VectorXd p, const std::vector<Bound>& bounds,
    const std::function<void(const Eigen::VectorXd&, Eigen::VectorXd&)>& residual,
    const std::function<void(const Eigen::VectorXd&, const Eigen::VectorXd&, Eigen::MatrixXd&)>& jacobian,
    const LmOptions& options = {}) {
  LmResult out;
  const Eigen::Index n = p.size();
  residual(p, out.r);
  ++out.evaluations;
  out.cost = out.r.squaredNorm();
  out.p = p;
  if (!std::isfinite(out.cost)) return out;
  if (n == 0) return out;
  double lambda = options.lambda0;
  Eigen::VectorXd r_new;
  int since_full = 0;
  bool need_full = true;
  for (int it = 0; it < options.max_iterations; ++it) {
    out.iterations = it + 1;
    if (need_full || options.broyden_every <= 0 || since_full >= options.broyden_every) {
      jacobian(out.p, out.r, out.J);
      ++out.jacobians;
      out.jacobian_exact = true;
      since_full = 0;
      need_full = false;
    }
    const Eigen::MatrixXd A = out.J.transpose() * out.J;
    const Eigen::VectorXd g = out.J.transpose() * out.r;
    Eigen::VectorXd d = A.diagonal();
    const double dmax = std::max(d.maxCoeff(), 1e-300);
    for (Eigen::Index j = 0; j < n; ++j) d[j] = std::max(d[j], 1e-12 * dmax);
    bool improved = false, converged = false;
    while (lambda < 1e12) {
      Eigen::MatrixXd B = A;
      for (Eigen::Index j = 0; j < n; ++j) B(j, j) += lambda * d[j];
      const Eigen::VectorXd step = -B.ldlt().solve(g);
      Eigen::VectorXd trial = out.p + step;
      for (Eigen::Index j = 0; j < n; ++j) trial[j] = project(trial[j], out.p[j], bounds[std::size_t(j)]);
      double largest = 0.0;
      for (Eigen::Index j = 0; j < n; ++j) {
        // relative to the parameter, or to how far the data can move it (1/sqrt(diag A) ~ its scale)
        const double scale = std::max(std::abs(out.p[j]), 1.0 / std::sqrt(d[j]) * std::sqrt(std::max(out.cost, 1e-300)));
        largest = std::max(largest, std::abs(trial[j] - out.p[j]) / std::max(scale, 1e-300));
      }
      residual(trial, r_new);
      ++out.evaluations;
      const double cost = r_new.squaredNorm();
      if (std::isfinite(cost) && cost < out.cost) {
        const double decrease = (out.cost - cost) / std::max(out.cost, 1e-300);
        if (options.broyden_every > 0) {  // secant update: J s = r_new - r along the step taken
          const Eigen::VectorXd s = trial - out.p;
          const double ss = s.squaredNorm();
          if (ss > 0) out.J += ((r_new - out.r) - out.J * s) * (s.transpose() / ss);
          out.jacobian_exact = false;
          ++since_full;
        }
        out.p = trial;
        out.r = r_new;
        out.cost = cost;
        lambda = std::max(lambda / 3.0, 1e-10);
        improved = true;
        if (decrease < options.cost_tolerance || largest < options.step_tolerance) converged = true;
        break;
      }
      if (largest < options.step_tolerance) { converged = true; break; }
      lambda *= 4.0;
      // an updated Jacobian that points nowhere useful: recompute it before trusting the rejection
      if (!out.jacobian_exact && lambda > 1e2 * options.lambda0) { need_full = true; break; }
    }
    if (need_full && !improved) { --it; if (out.jacobians > 2 * options.max_iterations) break; continue; }
    if (!improved || converged) break;
  }
  return out;
}

/// Covariance of the estimate, s^2 (J^T J)^+ with s^2 = cost / (N - p), by a
/// symmetric eigen-decomposition so a direction the data does not determine
/// gets an infinite variance instead of a garbage one.
inline Eigen::MatrixXd lm_covariance(const Eigen::MatrixXd& J, double cost, double inflation = 1.0) {
  const Eigen::Index n = J.cols(), N = J.rows();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::quiet_NaN());
  if (n == 0 || N <= n) return cov;
  // scale columns to unit norm so the eigenvalue cut is relative
  Eigen::VectorXd s(n);
  for (Eigen::Index j = 0; j < n; ++j) s[j] = J.col(j).norm() > 0 ? 1.0 / J.col(j).norm() : 0.0;
  const Eigen::MatrixXd Js = J * s.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Js.transpose() * Js);
  const Eigen::VectorXd ev = eig.eigenvalues();
  const double top = std::max(ev.maxCoeff(), 1e-300);
  Eigen::MatrixXd inv = Eigen::MatrixXd::Zero(n, n);
  bool singular = false;
  for (Eigen::Index k = 0; k < n; ++k) {
    if (ev[k] > 1e-12 * top) inv += eig.eigenvectors().col(k) * eig.eigenvectors().col(k).transpose() / ev[k];
    else singular = true;
  }
  const double s2 = cost / double(N - n) * inflation;
  cov = s.asDiagonal() * inv * s.asDiagonal() * s2;
  if (singular)
    for (Eigen::Index j = 0; j < n; ++j)
      if (s[j] == 0.0) cov(j, j) = std::numeric_limits<double>::infinity();
  return cov;
}

/// The free parameters (indices into model.values()) of a model as a least-squares vector, and back.
template <class Model>
Eigen::VectorXd free_values(const Model& model, const std::vector<std::size_t>& free) {
  const auto p = model.values();
  Eigen::VectorXd q(Eigen::Index(free.size()));
  for (std::size_t k = 0; k < free.size(); ++k) q[Eigen::Index(k)] = p[free[k]];
  return q;
}
template <class Model>
Model with_free_values(Model model, const std::vector<std::size_t>& free, const Eigen::VectorXd& q) {
  auto p = model.values();
  for (std::size_t k = 0; k < free.size(); ++k) p[free[k]] = q[Eigen::Index(k)];
  model.set_values(p);
  return model;
}

}  // namespace nlh
