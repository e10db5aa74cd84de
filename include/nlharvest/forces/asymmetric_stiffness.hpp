// Asymmetric (quadratic) stiffness f = k2 z^2 (law name: asymmetric_stiffness):
// next to a linear spring k z the local stiffness is k + 2 k2 z, stiffer on the
// side z k2 > 0 - the quadratic term of an asymmetric potential well. An even
// force is used, not k2 z|z| (which is odd in z, so symmetric, and 0.99
// correlated with k3 z^3 over a harmonic cycle): k2 z^2 is orthogonal to every
// odd spring over a symmetric motion, so its candidate fit is well posed next
// to linear_stiffness and cubic_stiffness. With k > 0 the spring has a second
// equilibrium at z = -k / k2, beyond which the motion escapes; keep |k2 z| < k.
#pragma once
#include <array>

#include "../force_law.hpp"

namespace nlh {

struct AsymmetricStiffness {
  static constexpr std::string_view name = "asymmetric_stiffness";
  double k2 = 0.0;                  // N/m^2, either sign (which side is stiffer)
  Power power = Power::stored;

  static constexpr std::array<std::string_view, 1> units = {"N/m^2"};
  template <class V> void parameters(V&& visit) { visit("k2", k2, Bound::any); }
  double force(double z, double) const { return k2 * z * z; }
  double dforce_dz(double z, double) const { return 2.0 * k2 * z; }
  double dforce_dv(double, double) const { return 0.0; }
  // z^2 = Z^2 (1 + cos 2 th) / 2: no first harmonic, mean k2 Z^2 / 2.
  Describing describing(double Z, double) const { return {0.0, 0.0, 0.5 * k2 * Z * Z}; }
};

}  // namespace nlh
