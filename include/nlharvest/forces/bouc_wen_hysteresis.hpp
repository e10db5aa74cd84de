// Bouc-Wen hysteresis (Bouc 1967, Wen 1976): a restoring force with an internal
// state r [m],
//   r' = z' - beta |z'| |r|^(n-1) r - gamma z' |r|^n,   F = fy r / z_y,
// parameterised so that identification can fit it: beta + gamma = 1 / z_y^n,
// so loading saturates r at z_y (F at fy, initial stiffness fy / z_y), and the
// unloading shape u = (beta - gamma) z_y^n. With rho = r / z_y this reads
//   r' = z' (1 - |rho|^n (b sgn(z' r) + g)),   b = (1 + u) / 2,  g = (1 - u) / 2:
// loading r' = z' (1 - |rho|^n), unloading r' = z' (1 + u |rho|^n).
// The force is linear in fy (the amplitude); z_y, n and u are shape parameters.
// n enters as n_excess = n - 1 > 0: identification bounds a shape parameter only
// by positivity and starts it at data scales (fractions of the travel), so every
// positive value must be a valid law, and n >= 1 keeps the state equation
// Lipschitz at r = 0. u > 0 keeps the dissipation f z' - d/dt(fy r^2 / (2 z_y))
// = fy |rho|^(n+1) |z'| (b + g sgn(z' r)) nonnegative.
// Dahl friction is the limit n_excess -> 0, u = 1 (fc = fy, z_ps = z_y): at
// n_excess = 0 every member computes Dahl's expressions (law name:
// bouc_wen_hysteresis).
#pragma once
#include <array>
#include <cmath>
#include <string_view>

#include "../law_states.hpp"

namespace nlh {

struct BoucWenHysteresis {
  static constexpr std::string_view name = "bouc_wen_hysteresis";
  static constexpr int state_count = 1;
  // It slides as Coulomb friction does and contains Dahl's loop, so the loop also tries it in their place.
  static constexpr std::array<std::string_view, 2> replaces = {"coulomb_friction", "dahl_friction"};
  static constexpr std::array<std::string_view, 4> units = {"N", "m", "1", "1"};
  double fy = 0.0;                  // N, saturated force on loading
  double z_y = 1e-3;                // m, saturated state (fy / z_y is the initial stiffness)
  double n_excess = 1.0;            // exponent n - 1 (n = 2: a smooth yield)
  double u = 1.0;                   // unloading shape (beta - gamma) z_y^n; 1: gamma = 0
  Power power = Power::lost;

  template <class V> void parameters(V&& visit) {
    visit("fy", fy, Bound::nonnegative);
    visit("z_y", z_y, Bound::positive);
    visit("n_excess", n_excess, Bound::positive);
    visit("u", u, Bound::positive);
  }
  double n() const { return 1.0 + n_excess; }
  double stiffness() const { return fy / z_y; }  // N/m, initial (r = 0) stiffness

  void rest_state(double* s) const { s[0] = 0.0; }
  void state_derivative(double, double v, const double* s, double* ds) const {
    const double rho = s[0] / z_y, p = std::pow(std::abs(rho), n_excess);  // |rho|^(n-1)
    ds[0] = v - 0.5 * (1.0 + u) * std::abs(v) * p * rho - 0.5 * (1.0 - u) * v * p * std::abs(rho);
  }
  void state_jacobian(double, double v, const double* s, double* d_dz, double* d_dv, double* d_ds) const {
    const double rho = s[0] / z_y, p = std::pow(std::abs(rho), n_excess);
    const double sv = v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0, sr = rho > 0 ? 1.0 : rho < 0 ? -1.0 : 0.0;
    d_dz[0] = 0.0;
    d_dv[0] = 1.0 - 0.5 * (1.0 + u) * sv * p * rho - 0.5 * (1.0 - u) * p * std::abs(rho);
    // d(|rho|^(n-1) rho)/d rho = n |rho|^(n-1), d|rho|^n/d rho = n |rho|^(n-1) sgn(rho); at rho = 0 with n = 1
    // (p = 1) the second kinks, and sgn(0) = 0 takes the mean of its one-sided slopes
    d_ds[0] = -n() * p * (0.5 * (1.0 + u) * std::abs(v) + 0.5 * (1.0 - u) * v * sr) / z_y;
  }
  double force(double, double, const double* s) const { return stiffness() * s[0]; }
  double dforce_dz(double, double, const double*) const { return 0.0; }
  double dforce_dv(double, double, const double*) const { return 0.0; }
  void dforce_ds(double, double, const double*, double* df) const { df[0] = stiffness(); }
  double stored_energy(const double* s) const { return 0.5 * stiffness() * s[0] * s[0]; }
  void sliding_state(double, double v, double* s) const { s[0] = v > 0 ? z_y : v < 0 ? -z_y : 0.0; }
  // At fy = 0 the state moves no force: the integrators leave it out, so a model that carries every
  // law at zero but the ones it uses (the virtual rig's) integrates no component for it.
  bool states_frozen() const { return fy == 0.0; }
  Describing describing(double Z, double w) const { return periodic_describing(*this, Z, w); }
};

}  // namespace nlh
