// Dahl friction (Dahl 1968): F' = sigma z' (1 - F/fc sgn z'), a friction force
// with memory: below the pre-sliding distance z_ps = fc / sigma the contact is an
// elastic spring (pre-sliding), beyond it the force saturates at the Coulomb
// level fc. The state is the bristle deflection d [m], F = sigma d, so that
//   d' = z' - |z'| d / z_ps
// does not depend on fc (the force is linear in fc: an amplitude parameter) and
// the fit is parameterised by a physical length instead of sigma, which spans
// decades (law name: dahl_friction).
#pragma once
#include <array>
#include <cmath>
#include <string_view>

#include "../law_states.hpp"

namespace nlh {

struct DahlFriction {
  static constexpr std::string_view name = "dahl_friction";
  static constexpr int state_count = 1;
  static constexpr std::array<std::string_view, 1> replaces = {"coulomb_friction"};
  double fc = 0.0;                  // N, sliding (Coulomb) level
  double z_ps = 1e-3;               // m, pre-sliding distance fc / sigma
  Power power = Power::lost;

  template <class V> void parameters(V&& visit) {
    visit("fc", fc, Bound::nonnegative);
    visit("z_ps", z_ps, Bound::positive);
  }
  double sigma() const { return fc / z_ps; }  // N/m, pre-sliding stiffness

  void rest_state(double* s) const { s[0] = 0.0; }
  void state_derivative(double, double v, const double* s, double* ds) const { ds[0] = v - std::abs(v) * s[0] / z_ps; }
  void state_jacobian(double, double v, const double* s, double* d_dz, double* d_dv, double* d_ds) const {
    d_dz[0] = 0.0;
    d_dv[0] = 1.0 - (v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0) * s[0] / z_ps;
    d_ds[0] = -std::abs(v) / z_ps;
  }
  double force(double, double, const double* s) const { return sigma() * s[0]; }
  double dforce_dz(double, double, const double*) const { return 0.0; }
  double dforce_dv(double, double, const double*) const { return 0.0; }
  void dforce_ds(double, double, const double*, double* df) const { df[0] = sigma(); }
  double stored_energy(const double* s) const { return 0.5 * sigma() * s[0] * s[0]; }
  void sliding_state(double, double v, double* s) const { s[0] = v > 0 ? z_ps : v < 0 ? -z_ps : 0.0; }
  Describing describing(double Z, double w) const { return periodic_describing(*this, Z, w); }
};

}  // namespace nlh
