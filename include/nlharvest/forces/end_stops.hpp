// End stops: extra stiffness kc beyond a gap g on both sides,
// f = kc (z - g) for z > g, kc (z + g) for z < -g, 0 inside (law name: end_stops).
#pragma once
#include <array>

#include "../force_law.hpp"

namespace nlh {

struct EndStops {
  static constexpr std::string_view name = "end_stops";
  double kc = 0.0;                  // N/m, contact stiffness
  double gap = 1.0;                 // m, free travel each side of z = 0
  Power power = Power::stored;

  static constexpr std::array<std::string_view, 2> units = {"N/m", "m"};
  template <class V> void parameters(V&& visit) {
    visit("kc", kc, Bound::nonnegative);
    visit("gap", gap, Bound::positive);
  }
  double force(double z, double) const {
    if (z > gap) return kc * (z - gap);
    if (z < -gap) return kc * (z + gap);
    return 0.0;
  }
  double dforce_dz(double z, double) const { return std::abs(z) > gap ? kc : 0.0; }
  double dforce_dv(double, double) const { return 0.0; }
  // Classic dead-zone describing function: k_eq = kc (1 - (2/pi)(asin(r) + r sqrt(1-r^2))), r = g/Z.
  Describing describing(double Z, double) const {
    if (Z <= gap) return {};
    const double r = gap / Z;
    return {kc * (1.0 - 2.0 / pi * (std::asin(r) + r * std::sqrt(1.0 - r * r))), 0.0, 0.0};
  }
};

}  // namespace nlh
