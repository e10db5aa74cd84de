// The Stribeck decay exp(-(v/vs)^2) that the friction laws with a static level share.
// Far into sliding the exponential would be subnormal, where glibc's exp takes a slow
// path; there it is returned as 0, which no force sum can tell from its true value.
#pragma once
#include <cmath>

namespace nlh {

/// exp(-r^2) for r = v / vs; 0 where it would be below the smallest normal double.
inline double stribeck_decay(double r) {
  const double q = r * r;
  return q > 708.0 ? 0.0 : std::exp(-q);
}

}  // namespace nlh
