// First-harmonic harmonic balance (the paper's eq. 5, for any force laws):
// with z = Z cos(w t + .) each law is replaced by its describing function, so
//   Z^2 [ (k_eq(Z) - M w^2)^2 + (w c_eq(Z))^2 ] = F0^2,   F0 = m w^2 Y.
// Solved for Z by a safeguarded Newton iteration (bisection fallback on a bracket).
#pragma once
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "../forces.hpp"

namespace nlh {

struct FirstHarmonic {
  bool moving = false;   // false: below the break-out threshold, no motion (never a negative Z)
  double Z = 0.0;        // m, amplitude
  double phase = 0.0;    // rad, z = Z sin(w t - phi - phase), i.e. the lag behind the drive
  int iterations = 0;
};

namespace detail {
/// g(Z) = Z |k_eq - M w^2 + i w c_eq| : the drive amplitude that sustains amplitude Z.
template <class Describe>
double sustaining_drive(const Describe& describe, double M, double w, double Z) {
  const Describing d = describe(Z, w);
  return Z * std::hypot(d.stiffness - M * w * w, w * d.damping);
}
}  // namespace detail

/// Drive amplitude below which first-harmonic HB has no moving solution:
/// lim Z->0 of g(Z) (4 fs / pi for Coulomb friction, 0 without).
template <class Describe>
double first_harmonic_threshold_with(const Describe& describe, double M, double w) {
  return detail::sustaining_drive(describe, M, w, 1e-12);
}
template <class Laws>
double first_harmonic_threshold(const Laws& laws, double M, double w) {
  return first_harmonic_threshold_with([&](double Z, double w_) { return describing(laws, Z, w_); }, M, w);
}

/// Solves for Z given the drive amplitude F0 [N] at frequency w. `laws` is a
/// law or Forces (damping and stiffness together). Returns the smallest
/// positive root; use the continuation solver for multi-valued (fold) responses.
template <class Describe>
FirstHarmonic solve_first_harmonic_with(const Describe& describe, double M, double w, double F0,
                                        double tol = 1e-13) {
  require_positive("omega", w);
  require_positive("effective_mass", M);
  require_nonnegative("drive amplitude", F0);
  FirstHarmonic r;
  auto g = [&](double Z) { return detail::sustaining_drive(describe, M, w, Z) - F0; };
  double lo = 0.0, glo = g(1e-12 * (1.0 + F0));
  if (F0 == 0.0 || glo >= 0.0) return r;  // no motion
  // bracket: expand from the linear estimate until g > 0
  const Describing d0 = describe(1.0, w);
  double hi = F0 / std::max(std::hypot(d0.stiffness - M * w * w, w * d0.damping), 1e-300);
  if (!std::isfinite(hi) || hi <= 0.0) hi = 1.0;
  int expand = 0;
  while (!(g(hi) >= 0.0)) {  // a NaN g (overflow) is no bracket either
    lo = hi;
    hi *= 4.0;
    if (!std::isfinite(hi) || ++expand > 400)  // e.g. undamped at resonance: g(Z) never reaches F0
      throw std::runtime_error("first-harmonic HB: no bounded amplitude at omega = " + std::to_string(w) +
                               " rad/s, drive " + std::to_string(F0) +
                               " N: the damping cannot balance the drive (undamped at resonance?); add damping "
                               "or move off resonance");
  }
  double Z = 0.5 * (lo + hi);
  for (int it = 0; it < 200; ++it) {
    r.iterations = it + 1;
    const double gz = g(Z);
    if (gz < 0) lo = Z; else hi = Z;
    const double h = 1e-7 * std::max(Z, 1e-300);
    const double dg = (g(Z + h) - g(Z - h)) / (2 * h);
    double Zn = (dg > 0 && std::isfinite(dg)) ? Z - gz / dg : 0.5 * (lo + hi);
    if (!(Zn > lo && Zn < hi)) Zn = 0.5 * (lo + hi);
    if (std::abs(Zn - Z) <= tol * Zn || hi - lo <= tol * hi) { Z = Zn; break; }
    Z = Zn;
  }
  const Describing d = describe(Z, w);
  r.moving = true;
  r.Z = Z;
  r.phase = std::atan2(w * d.damping, d.stiffness - M * w * w);
  return r;
}

template <class Laws>
FirstHarmonic solve_first_harmonic(const Laws& laws, double M, double w, double F0, double tol = 1e-13) {
  return solve_first_harmonic_with([&](double Z, double w_) { return describing(laws, Z, w_); }, M, w, F0, tol);
}

/// Describing function of all of an oscillator's laws (damping and stiffness).
template <class Osc>
Describing describing_of(const Osc& osc, double Z, double w) {
  return describing(osc.damping, Z, w) + describing(osc.stiffness, Z, w);
}

/// First-harmonic HB of a harmonically base-excited oscillator (eq. 5): F0 = m w^2 Y.
template <class Osc>
FirstHarmonic solve_first_harmonic(const Osc& osc) {
  const auto& e = osc.excitation;
  return solve_first_harmonic_with([&](double Z, double w) { return describing_of(osc, Z, w); }, osc.M, e.w,
                                   osc.m * e.w * e.w * e.Y);
}

}  // namespace nlh
