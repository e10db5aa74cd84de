// Cubic viscous damping f = c3 z'^3 (law name: cubic_damping).
#pragma once
#include <array>

#include "../force_law.hpp"

namespace nlh {

struct CubicViscous {
  static constexpr std::string_view name = "cubic_damping";
  double c3 = 0.0;                  // N s^3/m^3
  Power power = Power::harvested;

  static constexpr std::array<std::string_view, 1> units = {"N s^3/m^3"};
  template <class V> void parameters(V&& visit) { visit("c3", c3, Bound::nonnegative); }
  double force(double, double v) const { return c3 * v * v * v; }
  double dforce_dz(double, double) const { return 0.0; }
  double dforce_dv(double, double v) const { return 3.0 * c3 * v * v; }
  // <sin^4> / <sin^2> over a cycle = 3/4: c_eq = 3/4 c3 w^2 Z^2 (eq. 8)
  Describing describing(double Z, double w) const { return {0.0, 0.75 * c3 * w * w * Z * Z, 0.0}; }
};

}  // namespace nlh
