// Excitations: what drives the mass. Each gives the generalised drive force
// on the mass, drive(t, z, v, m) [N], and its derivatives in z and v (non-zero
// only for feedback), so the oscillator's right-hand side is
//   M z'' + f(z, z') = drive(t, z, z', m).
// Base excitation gives drive = -m y''(t) (eq. 2); a force rig gives F(t).
#pragma once
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "force_law.hpp"

namespace nlh {

/// Harmonic base displacement y = Y sin(w t - phi) (eq. 3).
struct HarmonicBase {
  double Y = 0.0;      // m
  double w = 1.0;      // rad/s
  double phi = 0.0;    // rad

  void validate() const {
    require_nonnegative("Y", Y);
    require_positive("omega", w);
    require_finite("phi", phi);
  }
  double displacement(double t) const { return Y * std::sin(w * t - phi); }
  double acceleration(double t) const { return acceleration_at_sine(std::sin(w * t - phi)); }
  /// y'' from sin(w t - phi) computed elsewhere (a steady state's integrator shares it).
  double acceleration_at_sine(double sine) const { return -Y * w * w * sine; }
  double drive(double t, double, double, double m) const { return -m * acceleration(t); }
  double ddrive_dz(double, double, double, double) const { return 0.0; }
  double ddrive_dv(double, double, double, double) const { return 0.0; }
  double period() const { return 2.0 * pi / w; }
};

/// Quantities with their unit in the type, for construction that cannot swap
/// arguments: harmonic_base(BaseAmplitude_m{0.01}, BaseFrequency_hz{5}) compiles,
/// harmonic_base(BaseFrequency_hz{5}, BaseAmplitude_m{0.01}) does not. (The
/// aggregate HarmonicBase{Y, w, phi} stays for existing code; it is positional.)
struct BaseAmplitude_m { double value; };
struct BaseFrequency_rad_s { double value; };
struct BaseFrequency_hz { double value; };
struct BasePhase_rad { double value; };

/// y = Y sin(w t - phi), w in rad/s; checked (an invalid value throws naming it).
inline HarmonicBase harmonic_base(BaseAmplitude_m Y, BaseFrequency_rad_s w, BasePhase_rad phi = {0.0}) {
  HarmonicBase base{Y.value, w.value, phi.value};
  base.validate();
  return base;
}
/// y = Y sin(2 pi f t - phi), f in Hz.
inline HarmonicBase harmonic_base(BaseAmplitude_m Y, BaseFrequency_hz f, BasePhase_rad phi = {0.0}) {
  return harmonic_base(Y, BaseFrequency_rad_s{2.0 * pi * f.value}, phi);
}

/// A signal known at samples, linearly interpolated between them (and held
/// constant outside). Sampling may be slightly irregular; lookup is O(1) for
/// near-uniform grids.
class SampledSignal {
 public:
  SampledSignal() = default;
  SampledSignal(std::vector<double> t, std::vector<double> x, std::string what = "signal")
      : t_(std::move(t)), x_(std::move(x)) {
    if (t_.size() != x_.size())
      throw InvalidParameter(what + ": time and value arrays differ in length");
    if (t_.size() < 2) throw InvalidParameter(what + ": needs at least two samples");
    for (std::size_t i = 0; i < t_.size(); ++i) {
      if (!std::isfinite(t_[i]) || !std::isfinite(x_[i]))
        throw InvalidParameter(what + ": sample " + std::to_string(i) + " is not finite");
      if (i > 0 && !(t_[i] > t_[i - 1]))
        throw InvalidParameter(what + ": time does not increase at sample " + std::to_string(i));
    }
    dt_ = (t_.back() - t_.front()) / double(t_.size() - 1);
  }
  double operator()(double t) const {
    if (t <= t_.front()) return x_.front();
    if (t >= t_.back()) return x_.back();
    const std::size_t i = interval(t);
    const double s = (t - t_[i]) / (t_[i + 1] - t_[i]);
    return x_[i] + s * (x_[i + 1] - x_[i]);
  }
  /// The sample interval [t_i, t_i+1) holding t, for t_begin() < t < t_end().
  std::size_t interval(double t) const {
    std::size_t i = std::min<std::size_t>(t_.size() - 2, std::size_t((t - t_.front()) / dt_));
    while (i > 0 && t_[i] > t) --i;
    while (i + 2 < t_.size() && t_[i + 1] <= t) ++i;
    return i;
  }
  /// The first sample time after t (HUGE_VAL past the last): where the interpolant has a kink.
  double next_sample(double t) const {
    if (t < t_.front()) return t_.front();
    if (t >= t_.back()) return HUGE_VAL;
    std::size_t i = std::min<std::size_t>(t_.size() - 1, std::size_t((t - t_.front()) / dt_) + 1);
    while (i > 1 && t_[i - 1] > t) --i;
    while (t_[i] <= t) ++i;   // t < t_.back(): stops at the last sample at the latest
    return t_[i];
  }
  const std::vector<double>& times() const { return t_; }
  const std::vector<double>& values() const { return x_; }
  double t_begin() const { return t_.front(); }
  double t_end() const { return t_.back(); }

 private:
  std::vector<double> t_, x_;
  double dt_ = 1.0;
};

/// Second derivative of samples by central differences (one-sided at the ends),
/// on a possibly non-uniform grid: how a measured base displacement becomes the
/// base acceleration that drives eq. 2.
inline std::vector<double> second_derivative(const std::vector<double>& t, const std::vector<double>& x) {
  const std::size_t n = t.size();
  std::vector<double> a(n, 0.0);
  if (n < 3) return a;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
    a[i] = 2.0 * (h0 * x[i + 1] - (h0 + h1) * x[i] + h1 * x[i - 1]) / (h0 * h1 * (h0 + h1));
  }
  a[0] = a[1];
  a[n - 1] = a[n - 2];
  return a;
}

/// Measured base acceleration a(t) [m/s^2]: drive = -m a(t).
struct SampledBaseAcceleration {
  SampledSignal a;
  double drive(double t, double, double, double m) const { return -m * a(t); }
  double ddrive_dz(double, double, double, double) const { return 0.0; }
  double ddrive_dv(double, double, double, double) const { return 0.0; }
  double next_breakpoint(double t) const { return a.next_sample(t); }   // kinks of the interpolation
  void validate() const {}
};

/// Measured external force on the mass F(t) [N] (force-driven rigs).
struct SampledForce {
  SampledSignal force;
  double drive(double t, double, double, double) const { return force(t); }
  double ddrive_dz(double, double, double, double) const { return 0.0; }
  double ddrive_dv(double, double, double, double) const { return 0.0; }
  double next_breakpoint(double t) const { return force.next_sample(t); }
  void validate() const {}
};

/// Cascaded position/velocity controller of a position-controlled drive (as
/// in the EMPS benchmark): F = gain * (kv * (kp * (z_ref(t) - z) - z')).
/// Simulating the loop is how a drive without a spring is simulated without drift.
struct PositionFeedback {
  SampledSignal z_ref;   // m
  double kp = 0.0;       // 1/s, position gain
  double kv = 0.0;       // V/(m/s), velocity gain
  double gain = 1.0;     // N/V, force per controller volt
  double drive(double t, double z, double v, double) const { return gain * (kv * (kp * (z_ref(t) - z) - v)); }
  double ddrive_dz(double, double, double, double) const { return -gain * kv * kp; }
  double ddrive_dv(double, double, double, double) const { return -gain * kv; }
  double next_breakpoint(double t) const { return z_ref.next_sample(t); }
  void validate() const {
    require_positive("controller kp", kp);
    require_positive("controller kv", kv);
    require_positive("controller gain", gain);
  }
};

}  // namespace nlh
