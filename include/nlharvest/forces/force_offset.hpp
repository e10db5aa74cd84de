// Asymmetric friction: f = f_plus while sliding forward, -f_minus backward.
// While sliding it equals symmetric Coulomb friction (f_plus + f_minus)/2 plus a
// constant force offset (f_plus - f_minus)/2 — modelled here as that offset, a
// smooth constant force, so it composes with any friction law (law name:
// asymmetric_friction, modelled as force_offset). A constant gravity or cable
// pull on the load has the same signature.
#pragma once
#include <array>

#include "../force_law.hpp"

namespace nlh {

struct ForceOffset {
  static constexpr std::string_view name = "force_offset";
  double f0 = 0.0;                  // N, may be either sign
  Power power = Power::stored;      // a constant force does no net work over a cycle

  static constexpr std::array<std::string_view, 1> units = {"N"};
  template <class V> void parameters(V&& visit) { visit("f0", f0, Bound::any); }
  double force(double, double) const { return f0; }
  double dforce_dz(double, double) const { return 0.0; }
  double dforce_dv(double, double) const { return 0.0; }
  Describing describing(double, double) const { return {0.0, 0.0, f0}; }
};

}  // namespace nlh
