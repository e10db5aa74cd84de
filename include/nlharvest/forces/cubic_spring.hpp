// Cubic (Duffing) stiffness term f = k3 z^3; the Duffing spring is LinearSpring + CubicSpring
// (law name: cubic_stiffness). k3 < 0 is softening.
#pragma once
#include <array>

#include "../force_law.hpp"

namespace nlh {

struct CubicSpring {
  static constexpr std::string_view name = "cubic_stiffness";
  double k3 = 0.0;                  // N/m^3
  Power power = Power::stored;

  static constexpr std::array<std::string_view, 1> units = {"N/m^3"};
  template <class V> void parameters(V&& visit) { visit("k3", k3, Bound::any); }
  double force(double z, double) const { return k3 * z * z * z; }
  double dforce_dz(double z, double) const { return 3.0 * k3 * z * z; }
  double dforce_dv(double, double) const { return 0.0; }
  Describing describing(double Z, double) const { return {0.75 * k3 * Z * Z, 0.0, 0.0}; }
};

}  // namespace nlh
