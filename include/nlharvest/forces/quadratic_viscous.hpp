// Quadratic (velocity-squared) damping f = c2 |z'| z' (law name: quadratic_damping).
#pragma once
#include <array>

#include "../force_law.hpp"

namespace nlh {

struct QuadraticViscous {
  static constexpr std::string_view name = "quadratic_damping";
  double c2 = 0.0;                  // N s^2/m^2
  Power power = Power::lost;        // velocity-squared drag (air, fluid) heats, it does not harvest

  static constexpr std::array<std::string_view, 1> units = {"N s^2/m^2"};
  template <class V> void parameters(V&& visit) { visit("c2", c2, Bound::nonnegative); }
  double force(double, double v) const { return c2 * std::abs(v) * v; }
  double dforce_dz(double, double) const { return 0.0; }
  double dforce_dv(double, double v) const { return 2.0 * c2 * std::abs(v); }
  // (2/pi) int_0^pi sin^3 = 8/(3 pi): c_eq = 8 c2 w Z / (3 pi)
  Describing describing(double Z, double w) const { return {0.0, 8.0 * c2 * w * Z / (3.0 * pi), 0.0}; }
};

}  // namespace nlh
