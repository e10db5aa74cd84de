// LuGre friction (Canudas de Wit, Olsson, Astrom, Lischinsky 1995): bristles of
// deflection s [m] with
//   s' = z' - sigma0 |z'| s / g(z'),   g(v) = fc + fs_excess exp(-(v/vs)^2)  (the Stribeck curve),
//   F  = sigma0 s + sigma1 s'          (the viscous term sigma2 z' is linear_damping's).
// Parameterised by the bristle deflection at the static level z_ps = (fc + fs_excess) / sigma0,
// a physical length, instead of sigma0, which spans decades. Steady sliding gives
// the Stribeck law F = g(v) sgn(v); it sticks (pre-slides) below the static level.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>

#include "../law_states.hpp"
#include "stribeck_curve.hpp"

namespace nlh {

struct LuGreFriction {
  static constexpr std::string_view name = "lugre_friction";
  static constexpr int state_count = 1;
  static constexpr std::array<std::string_view, 2> replaces = {"coulomb_friction", "stribeck_friction"};
  double fc = 0.0;                  // N, sliding (Coulomb) level
  double fs_excess = 0.0;           // N, static minus sliding level
  double vs = 0.01;                 // m/s, Stribeck velocity
  double z_ps = 1e-3;               // m, bristle deflection at the static level (fc + fs_excess) / sigma0
  double sigma1 = 0.0;              // N s/m, bristle damping
  Power power = Power::lost;

  template <class V> void parameters(V&& visit) {
    visit("fc", fc, Bound::nonnegative);
    visit("fs_excess", fs_excess, Bound::nonnegative);
    visit("vs", vs, Bound::positive);
    visit("z_ps", z_ps, Bound::positive);
    visit("sigma1", sigma1, Bound::nonnegative);
  }
  double static_level() const { return fc + fs_excess; }
  double sigma0() const { return static_level() / z_ps; }  // N/m, bristle stiffness
  /// g(v) / g(0), floored so the bristle equation stays finite when fc = 0 and |v| >> vs.
  double shape(double v) const {
    const double fs = static_level();
    if (!(fs > 0.0)) return 1.0;
    const double r = v / vs;
    return std::max((fc + fs_excess * stribeck_decay(r)) / fs, 1e-9);
  }
  double dshape_dv(double v) const {
    const double fs = static_level();
    if (!(fs > 0.0) || shape(v) <= 1e-9) return 0.0;
    const double r = v / vs;
    return fs_excess * stribeck_decay(r) * (-2.0 * r / vs) / fs;
  }

  void rest_state(double* s) const { s[0] = 0.0; }
  double rate(double v, const double* s) const { return v - std::abs(v) * s[0] / (z_ps * shape(v)); }
  void state_derivative(double, double v, const double* s, double* ds) const { ds[0] = rate(v, s); }
  double drate_dv(double v, const double* s) const {
    const double sg = v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0, phi = shape(v);
    return 1.0 - sg * s[0] / (z_ps * phi) + std::abs(v) * s[0] * dshape_dv(v) / (z_ps * phi * phi);
  }
  double drate_ds(double v) const { return -std::abs(v) / (z_ps * shape(v)); }
  void state_jacobian(double, double v, const double* s, double* d_dz, double* d_dv, double* d_ds) const {
    d_dz[0] = 0.0;
    d_dv[0] = drate_dv(v, s);
    d_ds[0] = drate_ds(v);
  }
  double force(double, double v, const double* s) const { return sigma0() * s[0] + sigma1 * rate(v, s); }
  double dforce_dz(double, double, const double*) const { return 0.0; }
  double dforce_dv(double, double v, const double* s) const { return sigma1 * drate_dv(v, s); }
  void dforce_ds(double, double v, const double*, double* df) const { df[0] = sigma0() + sigma1 * drate_ds(v); }
  double stored_energy(const double* s) const { return 0.5 * sigma0() * s[0] * s[0]; }
  void sliding_state(double, double v, double* s) const {
    s[0] = (v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0) * z_ps * shape(v);
  }
  Describing describing(double Z, double w) const { return periodic_describing(*this, Z, w); }
};

}  // namespace nlh
