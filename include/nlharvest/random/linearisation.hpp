// Gaussian statistical (equivalent) linearisation. The stationary response is taken to be
// Gaussian, z = mu + z~ with z~ ~ N(0, s_z^2) and v ~ N(0, s_v^2) independent (z and z' of a
// stationary process are uncorrelated). Each law is replaced by the linear law closest to
// it in mean square over that distribution:
//   k_eq = E[f z~] / s_z^2,  c_eq = E[f v] / s_v^2,  f_0 = E[f],
// which by Gaussian integration by parts are E[df/dz] and E[df/dv], also for a set-valued law
// (sgn: its jump counts at v = 0), found by Gauss-Hermite quadrature over (z~, v). The laws'
// sums give the linear oscillator M z'' + c_eq z' + k_eq z = -m a(t) + const, whose spectral
// response over the PSD gives s_z, s_v; the mean follows from the static balance E[f] = 0.
// This is solved for self-consistency (iterated in log s, by Newton where that does not
// contract). E[f v] is each law's mean power, so harvested and lost power follow by the laws'
// roles. Every law is visited generically (its exact_force); a law with internal states
// (friction with memory) is not a function of (z, z') and is reported unsupported (Monte Carlo
// takes it).
//
// Exact for linear laws. It is known to fail where the response is far from Gaussian: Coulomb
// friction at a drive too weak to break the mass free most of the time (it sticks; the
// linearisation spreads a Gaussian over slip it does not have), and a bistable spring under
// noise too weak to cross between the wells (the linearisation centres one Gaussian on the
// barrier).
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include "../forces.hpp"
#include "../integrate.hpp"   // detail::states_frozen
#include "gauss_hermite.hpp"
#include "psd.hpp"
#include "realisation.hpp"

namespace nlh {

struct LinearisationOptions {
  double period_s = 120.0;      // line grid k / period_s (a Monte Carlo run's transient + record)
  int quadrature_points = 48;   // Gauss-Hermite points per variable
  int max_iterations = 200;     // fixed-point or Newton steps
  double tolerance = 1e-10;     // on the residual: relative change of s_z, s_v (and the mean over s_z)
  double relaxation = 0.1;      // share of the fixed-point step taken where a Newton step does not help
  double bandwidth_points = 8;  // frequency points at least per half-power bandwidth of the linear system
  double collapse_log = 10;     // log s_v below its start at which an unconverged response is said to shrink to zero
};

/// One law's equivalent linear coefficients at the converged distribution.
struct LawEquivalent {
  std::string name;
  Power power = Power::lost;
  double k_eq = 0, c_eq = 0, offset = 0;   // N/m, N s/m, N
  double mean_power = 0;                   // W, E[f v]
};

struct LinearisationResult {
  bool supported = true, converged = false;
  std::string message;       // why not supported or not converged
  int iterations = 0;
  double k_eq = 0, c_eq = 0;             // N/m, N s/m (sums over the laws)
  double z_mean = 0, z_sd = 0, v_rms = 0;   // m, m, m/s
  double z_rms = 0;                      // m, sqrt(mean^2 + s_z^2)
  double P_harvest = 0, P_loss = 0;      // W
  std::vector<LawEquivalent> laws;
};

namespace detail {
/// E[f], E[f z~] / s_z^2, E[f v] / s_v^2 of one law of (z, v) by the 2-D quadrature.
template <class L>
LawEquivalent law_equivalent(const L& law, double mu, double sz, double sv, const GaussHermite& q) {
  LawEquivalent e;
  e.name = std::string(L::name);
  e.power = law.power;
  double ef = 0, efz = 0, efv = 0;
  for (std::size_t i = 0; i < q.size(); ++i)
    for (std::size_t j = 0; j < q.size(); ++j) {
      const double w = q.w[i] * q.w[j], zt = sz * q.x[i], v = sv * q.x[j];
      const double f = exact_force(law, mu + zt, v);
      ef += w * f, efz += w * f * zt, efv += w * f * v;
    }
  e.offset = ef;
  e.k_eq = efz / (sz * sz);
  e.c_eq = efv / (sv * sv);
  e.mean_power = efv;
  return e;
}

/// The name of the first law of `osc` with live internal states ("" when none).
template <class Osc>
std::string law_with_states(const Osc& osc) {
  std::string name;
  osc.for_each_law([&](const auto& law) {
    using L = std::decay_t<decltype(law)>;
    if constexpr (has_states_v<L>)
      if (name.empty() && !detail::states_frozen(law)) name = std::string(L::name);
  });
  return name;
}

/// Every law's equivalent at (mu, s_z, s_v); laws with frozen states (switched off) add nothing.
template <class Osc>
std::vector<LawEquivalent> equivalents(const Osc& osc, double mu, double sz, double sv, const GaussHermite& q) {
  std::vector<LawEquivalent> out;
  osc.for_each_law([&](const auto& law) {
    using L = std::decay_t<decltype(law)>;
    if constexpr (!has_states_v<L>) out.push_back(law_equivalent(law, mu, sz, sv, q));
  });
  return out;
}

/// Response variances of the linear oscillator (k, c, M) to a drive of PSD gain^2 G(f).
struct LinearResponse {
  double z2 = 0, v2 = 0;
};
struct SpectralGrid {
  double f_lo = 0, f_hi = 0, df = 1;   // points k df for f_lo <= k df <= f_hi
};
inline LinearResponse linear_response(double k, double c, double M, double gain, const Psd& psd,
                                      const SpectralGrid& g) {
  LinearResponse r;
  const double k_first = std::max(1.0, std::ceil(g.f_lo / g.df - 1e-9)), k_last = std::floor(g.f_hi / g.df + 1e-9);
  for (double n = k_first; n <= k_last; ++n) {
    const double f = n * g.df, w = 2 * pi * f, re = k - M * w * w, im = c * w;
    const double s = gain * gain * psd(f) * g.df / (re * re + im * im);
    r.z2 += s;
    r.v2 += s * w * w;
  }
  return r;
}

/// The line grid of a run of `period_s`, refined where the linear system's half-power
/// bandwidth c / (2 pi M) holds fewer than `points` lines.
inline SpectralGrid response_grid(const Psd& psd, double period_s, double c, double M, double points) {
  SpectralGrid g{psd.f_min_hz, psd.f_max_hz, 1.0 / period_s};
  const double bandwidth = c / (2 * pi * M);
  if (bandwidth > 0 && g.df > bandwidth / points) {
    const double r = std::ceil(g.df * points / bandwidth);
    g.df /= std::min(r, std::max(1.0, 4e6 * g.df / (g.f_hi - g.f_lo)));   // bounded work
  }
  return g;
}
}  // namespace detail

namespace detail {
/// The iteration's unknowns x = (log s_z, log s_v, mu / s_z) and its residual G(x) = x_new - x,
/// x_new from the linear response with the laws' equivalents at x (ok false: k_eq <= 0, no
/// stationary linear response about mu yet).
struct LinearisationStep {
  bool ok = false;
  std::string failure;   // c_eq <= 0: no stationary response at all
  double k = 0, c = 0;
  std::array<double, 3> G{};
  double norm() const { return std::max({std::abs(G[0]), std::abs(G[1]), std::abs(G[2])}); }
};

template <class Osc>
LinearisationStep linearisation_step(const Osc& osc, const Psd& psd, const LinearisationOptions& o,
                                     const GaussHermite& q, const std::array<double, 3>& x) {
  LinearisationStep s;
  const double sz = std::exp(x[0]), sv = std::exp(x[1]), mu = x[2] * sz;
  double f0 = 0;
  for (const LawEquivalent& e : equivalents(osc, mu, sz, sv, q)) s.k += e.k_eq, s.c += e.c_eq, f0 += e.offset;
  // a damping ratio at rounding level is no damping: quadrature of laws that dissipate nothing
  if (!(s.c > 1e-9 * std::sqrt(std::abs(s.k) * osc.M))) {
    s.failure = "the equivalent damping c_eq = " + std::to_string(s.c) +
                " N s/m is not positive: no stationary response (no law dissipates)";
    return s;
  }
  if (!(s.k > 0)) return s;
  const double gain = random_drive_gain(osc);
  const SpectralGrid grid = response_grid(psd, o.period_s, s.c, osc.M, o.bandwidth_points);
  const LinearResponse r = linear_response(s.k, s.c, osc.M, gain, psd, grid);
  s.G = {0.5 * std::log(r.z2) - x[0], 0.5 * std::log(r.v2) - x[1], -f0 / s.k / sz};
  s.ok = std::isfinite(s.G[0]) && std::isfinite(s.G[1]) && std::isfinite(s.G[2]);
  return s;
}

/// A start: the drive's response of a free mass scales s_z and s_v (the iteration forgets it),
/// s_z widened until the equivalent stiffness is positive (a hardening spring's grows with s_z).
template <class Osc>
std::array<double, 3> linearisation_start(const Osc& osc, const Psd& psd, const LinearisationOptions& o,
                                          const GaussHermite& q, std::string& failure) {
  const LinearResponse free = linear_response(0.0, 0.0, -1.0, 1.0, psd, {psd.f_min_hz, psd.f_max_hz, 1.0 / o.period_s});
  const double sz = random_drive_gain(osc) / osc.M * std::sqrt(free.z2);
  std::array<double, 3> x{std::log(sz), std::log(sz * std::sqrt(free.v2 / free.z2)), 0.0};
  for (int widen = 0; widen < 200; ++widen, x[0] += std::log(2.0)) {
    const LinearisationStep s = linearisation_step(osc, psd, o, q, x);
    if (!s.failure.empty()) failure = s.failure;
    if (s.ok || !s.failure.empty()) return x;
  }
  failure = "no positive equivalent stiffness k_eq for any s_z";
  return x;
}

/// One Newton step on G(x) = 0 (forward-difference Jacobian), bounded and backtracked until |G| falls;
/// a short relaxed fixed-point step where Newton cannot help. Returns the new x.
template <class Osc>
std::array<double, 3> newton_step(const Osc& osc, const Psd& psd, const LinearisationOptions& o, const GaussHermite& q,
                                  const std::array<double, 3>& x, const LinearisationStep& at) {
  Eigen::Matrix3d J;
  const double h = 1e-6;
  for (int j = 0; j < 3; ++j) {
    std::array<double, 3> xh = x;
    xh[std::size_t(j)] += h;
    const LinearisationStep sh = linearisation_step(osc, psd, o, q, xh);
    for (int i = 0; i < 3; ++i) J(i, j) = sh.ok ? (sh.G[std::size_t(i)] - at.G[std::size_t(i)]) / h : (i == j ? -1.0 : 0.0);
  }
  const Eigen::Vector3d g(at.G[0], at.G[1], at.G[2]);
  Eigen::Vector3d dx = J.fullPivLu().solve(-g);
  // at most a factor e in s per step: far from the solution G can be flat (friction's c_eq ~ 1 / s_v
  // over-damps the band), where a full step would run off
  if (dx.cwiseAbs().maxCoeff() > 1.0) dx /= dx.cwiseAbs().maxCoeff();
  for (double lambda = 1.0; lambda > 1e-4 && dx.allFinite(); lambda *= 0.5) {
    const std::array<double, 3> xt{x[0] + lambda * dx[0], x[1] + lambda * dx[1], x[2] + lambda * dx[2]};
    const LinearisationStep st = linearisation_step(osc, psd, o, q, xt);
    if (st.ok && st.norm() < (1.0 - 1e-4 * lambda) * at.norm()) return xt;
  }
  for (double a = o.relaxation; a > 1e-6; a *= 0.5) {
    const std::array<double, 3> xt{x[0] + a * at.G[0], x[1] + a * at.G[1], x[2] + a * at.G[2]};
    if (linearisation_step(osc, psd, o, q, xt).ok) return xt;
  }
  return x;
}

/// The plain fixed-point step x + G(x) where it contracts well (linear and mildly nonlinear laws,
/// friction), else a Newton step (a bistable spring near its barrier, where the map's slope is large).
template <class Osc>
std::array<double, 3> next_iterate(const Osc& osc, const Psd& psd, const LinearisationOptions& o,
                                   const GaussHermite& q, const std::array<double, 3>& x, const LinearisationStep& at) {
  const std::array<double, 3> xf{x[0] + at.G[0], x[1] + at.G[1], x[2] + at.G[2]};
  const LinearisationStep sf = linearisation_step(osc, psd, o, q, xf);
  if (sf.ok && sf.norm() < 0.7 * at.norm()) return xf;
  return newton_step(osc, psd, o, q, x, at);
}
}  // namespace detail

/// The self-consistent Gaussian linearisation of `osc` (an Oscillator with a random-drive
/// excitation, see random_drive_gain) under the one-sided PSD `psd`, solved by Newton's method
/// on the self-consistency residual where plain iteration does not contract.
template <class Osc>
LinearisationResult gaussian_linearisation(const Osc& osc, const Psd& psd, const LinearisationOptions& o = {}) {
  LinearisationResult r;
  if (const std::string name = detail::law_with_states(osc); !name.empty()) {
    r.supported = false;
    r.message = name + " has internal states (its force is not a function of z and z'), which Gaussian "
                "linearisation cannot take; Monte Carlo simulates it";
    return r;
  }
  psd.validate();
  const GaussHermite q(o.quadrature_points);
  std::array<double, 3> x = detail::linearisation_start(osc, psd, o, q, r.message);
  if (!r.message.empty()) return r;
  const std::array<double, 3> start = x;
  for (r.iterations = 1; r.iterations <= o.max_iterations; ++r.iterations) {
    const detail::LinearisationStep s = detail::linearisation_step(osc, psd, o, q, x);
    if (!s.ok) {
      r.message = s.failure.empty() ? "the equivalent stiffness k_eq fell to <= 0 during the iteration" : s.failure;
      return r;
    }
    r.k_eq = s.k, r.c_eq = s.c;
    if (s.norm() < o.tolerance) {
      r.converged = true;
      break;
    }
    x = detail::next_iterate(osc, psd, o, q, x, s);
  }
  if (!r.converged && x[1] < start[1] - o.collapse_log)   // friction's c_eq ~ 1 / s_v outgrew what the drive moves
    r.message = "the response shrinks to zero under iteration (s_v from " + std::to_string(std::exp(start[1])) +
                " to " + std::to_string(std::exp(x[1])) + " m/s): the linearised friction holds the mass for good";
  else if (!r.converged)
    r.message = "did not converge in " + std::to_string(o.max_iterations) + " iterations (s_v from " +
                std::to_string(std::exp(start[1])) + " to " + std::to_string(std::exp(x[1])) + " m/s)";
  const double sz = std::exp(x[0]), sv = std::exp(x[1]), mu = x[2] * sz;
  r.z_mean = mu, r.z_sd = sz, r.v_rms = sv, r.z_rms = std::hypot(mu, sz);
  r.laws = detail::equivalents(osc, mu, sz, sv, q);
  for (const LawEquivalent& e : r.laws) {
    if (e.power == Power::harvested) r.P_harvest += e.mean_power;
    else if (e.power == Power::lost) r.P_loss += e.mean_power;
  }
  return r;
}

}  // namespace nlh
