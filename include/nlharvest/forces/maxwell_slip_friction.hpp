// Generalised Maxwell-slip friction (after Al-Bender, Lampaert, Swevers 2005):
// N elasto-slide elements in parallel, element i a spring of deflection d_i that
// slides at the force fc / N once d_i reaches Delta_i = z_ps i / N, so the contact
// stiffens gradually (a curved virgin curve) and remembers its reversal points
// (each element keeps the deflection it had when the motion reversed). The
// slide is smoothed so the force is Lipschitz and CVODE needs no events:
//   d_i' = z' (1 - [z' d_i > 0] (|d_i| / Delta_i)^p),   p = 8,
// elastic when unloading, saturating at |d_i| = Delta_i when loading. Two
// parameters (total sliding force, pre-sliding distance of the whole contact)
// keep a fit well posed whatever N is (law name: maxwell_slip_friction).
#pragma once
#include <array>
#include <cmath>
#include <string_view>

#include "../law_states.hpp"

namespace nlh {

template <int Elements = 4>
struct MaxwellSlipFriction {
  static_assert(Elements >= 1, "MaxwellSlipFriction needs at least one element");
  static constexpr std::string_view name = "maxwell_slip_friction";
  static constexpr int state_count = Elements;
  static constexpr double exponent = 8.0;  // sharpness of the stick-to-slide transition
  double fc = 0.0;                  // N, total sliding force (all elements sliding)
  double z_ps = 1e-3;               // m, deflection at which the last element slides
  Power power = Power::lost;

  template <class V> void parameters(V&& visit) {
    visit("fc", fc, Bound::nonnegative);
    visit("z_ps", z_ps, Bound::positive);
  }
  /// x^exponent by squaring (std::pow dominated simulations and inverse dynamics with this law).
  static double pow_exponent(double x) {
    const double x2 = x * x, x4 = x2 * x2;
    return x4 * x4;
  }
  static_assert(exponent == 8.0, "pow_exponent() computes x^8");
  double reach(int i) const { return z_ps * (i + 1) / Elements; }      // m, Delta_i
  double stiffness(int i) const { return fc / Elements / reach(i); }   // N/m, k_i

  void rest_state(double* s) const { for (int i = 0; i < Elements; ++i) s[i] = 0.0; }
  void state_derivative(double, double v, const double* s, double* ds) const {
    for (int i = 0; i < Elements; ++i)
      ds[i] = v * (1.0 - (v * s[i] > 0 ? pow_exponent(std::abs(s[i]) / reach(i)) : 0.0));
  }
  void state_jacobian(double, double v, const double* s, double* d_dz, double* d_dv, double* d_ds) const {
    for (int i = 0; i < Elements; ++i) {
      const bool loading = v * s[i] > 0;
      const double x = std::abs(s[i]) / reach(i);
      d_dz[i] = 0.0;
      const double xp = pow_exponent(x);
      d_dv[i] = 1.0 - (loading ? xp : 0.0);
      for (int j = 0; j < Elements; ++j) d_ds[i * Elements + j] = 0.0;
      // d/d s_i of -v (|s_i|/Delta)^p = -|v| p x^(p-1) / Delta while loading (v and s_i agree in sign)
      d_ds[i * Elements + i] = loading && x > 0 ? -std::abs(v) * exponent * (xp / x) / reach(i) : 0.0;
    }
  }
  double force(double, double, const double* s) const {
    double f = 0.0;
    for (int i = 0; i < Elements; ++i) f += stiffness(i) * s[i];
    return f;
  }
  double dforce_dz(double, double, const double*) const { return 0.0; }
  double dforce_dv(double, double, const double*) const { return 0.0; }
  void dforce_ds(double, double, const double*, double* df) const {
    for (int i = 0; i < Elements; ++i) df[i] = stiffness(i);
  }
  double stored_energy(const double* s) const {
    double e = 0.0;
    for (int i = 0; i < Elements; ++i) e += 0.5 * stiffness(i) * s[i] * s[i];
    return e;
  }
  void sliding_state(double, double v, double* s) const {
    for (int i = 0; i < Elements; ++i) s[i] = (v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0) * reach(i);
  }
  Describing describing(double Z, double w) const { return periodic_describing(*this, Z, w); }
};

}  // namespace nlh
