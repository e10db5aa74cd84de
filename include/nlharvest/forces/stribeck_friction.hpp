// Stribeck friction: static level fs at rest decaying to the Coulomb level fc
// in sliding, f = sgn(v) (fc + (fs - fc) exp(-(v/vs)^2)) (law name: stribeck_friction).
#pragma once
#include <array>

#include "../force_law.hpp"
#include "stribeck_curve.hpp"

namespace nlh {

struct StribeckFriction {
  static constexpr std::string_view name = "stribeck_friction";
  static constexpr bool set_valued = true;
  double fc = 0.0;                  // N, sliding (Coulomb) level
  double fs_excess = 0.0;           // N, static minus sliding level (>= 0)
  double vs = 0.01;                 // m/s, Stribeck velocity
  Power power = Power::lost;

  static constexpr std::array<std::string_view, 3> units = {"N", "N", "m/s"};
  template <class V> void parameters(V&& visit) {
    visit("fc", fc, Bound::nonnegative);
    visit("fs_excess", fs_excess, Bound::nonnegative);
    visit("vs", vs, Bound::positive);
  }
  double level(double v) const { const double r = v / vs; return fc + fs_excess * stribeck_decay(r); }
  double slip_force(double, double v, int direction) const { return direction * level(v); }
  double dslip_dz(double, double, int) const { return 0.0; }
  double dslip_dv(double, double v, int direction) const {
    const double r = v / vs;
    return direction * fs_excess * stribeck_decay(r) * (-2.0 * r / vs);
  }
  double stick_limit(int) const { return fc + fs_excess; }
  Describing describing(double Z, double w) const {
    // 4/(pi w Z) times the sin-weighted mean level; no closed form, so project.
    return numerical_describing(*this, Z, w, 512);
  }
};

}  // namespace nlh
