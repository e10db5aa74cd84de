// Asymmetric viscous damping: the even-in-velocity part of a damper that is
// stiffer in one direction, f = c_a |z'| (law name: asymmetric_damping).
// Next to linear damping c1 z' it gives c+ = c1 + c_a while z' > 0 and
// c- = c1 - c_a while z' < 0 (so c_a = (c+ - c-)/2, c1 = (c+ + c-)/2).
// Parameterised as the even part rather than as c- directly so that it is
// orthogonal to c1 z' (an odd force) over any motion symmetric in velocity: a
// candidate fit next to linear_damping is then well posed, and c_a = 0 is the
// symmetric damper.
#pragma once
#include <array>

#include "../force_law.hpp"

namespace nlh {

struct AsymmetricDamping {
  static constexpr std::string_view name = "asymmetric_damping";
  double c_a = 0.0;                 // N s/m, half the difference c+ - c-; either sign
  Power power = Power::lost;

  static constexpr std::array<std::string_view, 1> units = {"N s/m"};
  template <class V> void parameters(V&& visit) { visit("c_a", c_a, Bound::any); }
  double force(double, double v) const { return c_a * std::abs(v); }
  double dforce_dz(double, double) const { return 0.0; }
  // |v| has no derivative at v = 0; sgn(0) = 0 is the mean of the one-sided ones
  double dforce_dv(double, double v) const { return v > 0 ? c_a : (v < 0 ? -c_a : 0.0); }
  // |v| = w Z |sin th| is even in th with period pi: no first harmonic, mean 2 w Z / pi.
  // So it does no work over a harmonic cycle; it shifts the mean force.
  Describing describing(double Z, double w) const { return {0.0, 0.0, 2.0 * c_a * w * Z / pi}; }
};

}  // namespace nlh
