// A virtual rig: records in the measured-record format from any model, so
// identification can be tried before touching a real rig. Realistic on
// purpose: the mass starts from rest, the excitation ramps up (a shaker does
// not start at full amplitude) and carries harmonic distortion, and every
// channel (z, y, a_base or force) carries sensor noise. The model is driven by
// the true excitation; the records hold what sensors would measure.
#pragma once
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "../integrate.hpp"
#include "record.hpp"

namespace nlh {

struct Noise {
  double z_m = 2e-6;          // displacement sensor, standard deviation
  double a_base_m_s2 = 2e-3;  // accelerometer (and y channel: z_m)
  double force_N = 0.05;      // force cell
  void validate() const {
    require_nonnegative("noise z_m", z_m);
    require_nonnegative("noise a_base_m_s2", a_base_m_s2);
    require_nonnegative("noise force_N", force_N);
  }
};

struct SteppedSinePlan {
  Drive drive = Drive::base_acceleration;
  std::vector<double> frequencies_hz;
  std::vector<double> amplitudes;   // base displacement [m] or force [N]; one record per (frequency, amplitude)
  double duration_s = 30.0;
  double sample_rate_hz = 1000.0;
  double ramp_s = 2.0;              // half-cosine fade-in of the excitation
  double distortion = 0.01;         // relative 2nd and (half of it) 3rd harmonic of the exciter
  void validate() const {
    if (frequencies_hz.empty()) throw InvalidParameter("stepped-sine plan: no frequencies");
    if (amplitudes.empty()) throw InvalidParameter("stepped-sine plan: no amplitudes");
    for (double f : frequencies_hz) require_positive("frequency_hz", f);
    for (double a : amplitudes) require_nonnegative("amplitude", a);
    require_positive("duration_s", duration_s);
    require_positive("sample_rate_hz", sample_rate_hz);
    require_nonnegative("ramp_s", ramp_s);
    require_nonnegative("distortion", distortion);
    if (duration_s * sample_rate_hz < 3) throw InvalidParameter("stepped-sine plan: fewer than 3 samples per record");
    if (duration_s * sample_rate_hz > 5e7) throw InvalidParameter("stepped-sine plan: more than 5e7 samples per record");
  }
};

/// The exciter's true signal s(t) = r(t) A [sin(w t) + d sin(2 w t + 0.3) + d/2 sin(3 w t + 1.1)],
/// with r a half-cosine ramp; value and second derivative in closed form.
struct ShakerSignal {
  double A = 0, w = 1, ramp = 0, d = 0;
  double carrier(double t, int deriv) const {
    // deriv-th derivative of sin(w t) + d sin(2wt+.3) + d/2 sin(3wt+1.1)
    auto term = [&](double a, double n, double ph) {
      const double x = n * w * t + ph, s = std::pow(n * w, deriv);
      switch (deriv) {
        case 0: return a * std::sin(x);
        case 1: return a * s * std::cos(x);
        default: return -a * s * std::sin(x);
      }
    };
    return term(1.0, 1, 0.0) + term(d, 2, 0.3) + term(0.5 * d, 3, 1.1);
  }
  void ramp_value(double t, double& r, double& r1, double& r2) const {
    if (ramp <= 0 || t >= ramp) { r = 1; r1 = r2 = 0; return; }
    if (t <= 0) { r = r1 = r2 = 0; return; }
    const double k = pi / ramp;
    r = 0.5 * (1 - std::cos(k * t));
    r1 = 0.5 * k * std::sin(k * t);
    r2 = 0.5 * k * k * std::cos(k * t);
  }
  double value(double t) const { double r, r1, r2; ramp_value(t, r, r1, r2); return A * r * carrier(t, 0); }
  double second_derivative(double t) const {
    double r, r1, r2;
    ramp_value(t, r, r1, r2);
    return A * (r2 * carrier(t, 0) + 2 * r1 * carrier(t, 1) + r * carrier(t, 2));
  }
};

/// Excitation of the virtual rig: a shaker moving the base, or a force on the mass.
struct ShakerExcitation {
  ShakerSignal signal;
  Drive drive_kind = Drive::base_acceleration;
  double drive(double t, double, double, double m) const {
    return drive_kind == Drive::force ? signal.value(t) : -m * signal.second_derivative(t);
  }
  double ddrive_dz(double, double, double, double) const { return 0.0; }
  double ddrive_dv(double, double, double, double) const { return 0.0; }
  void validate() const {}
};

/// One record per (frequency, amplitude) of the plan, named f<Hz>_a<amplitude>.
template <class Damping, class Stiffness>
std::vector<Record> virtual_stepped_sine(double m, double M, const Damping& damping, const Stiffness& stiffness,
                                         const SteppedSinePlan& plan, const Noise& noise, unsigned seed) {
  plan.validate();
  noise.validate();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const std::size_t n = std::size_t(std::floor(plan.duration_s * plan.sample_rate_hz)) + 1;
  std::vector<double> times(n);
  for (std::size_t i = 0; i < n; ++i) times[i] = double(i) / plan.sample_rate_hz;
  std::vector<Record> records;
  for (double f : plan.frequencies_hz)
    for (double A : plan.amplitudes) {
      ShakerExcitation e{{A, 2 * pi * f, plan.ramp_s, plan.distortion}, plan.drive};
      Oscillator<Damping, Stiffness, ShakerExcitation> osc(m, damping, stiffness, e, M);
      IntegrationOptions o;
      o.rtol = 1e-8;
      const double scale = plan.drive == Drive::force ? A / std::max(M * 1.0, 1e-30) : A;
      o.z_scale = std::max(scale, 1e-9);
      o.v_scale = o.z_scale * 2 * pi * f;
      o.e_scale = 1e-300 + std::abs(m * o.v_scale * o.v_scale);
      const Trajectory tr = simulate(osc, times, 0.0, 0.0, o);
      Record r;
      char name[96];
      std::snprintf(name, sizeof name, "f%.4g_a%.4g", f, A);
      r.name = name;
      r.path = r.name + ".csv";
      r.drive = plan.drive;
      r.t = times;
      r.sample_rate_hz = plan.sample_rate_hz;
      r.z.resize(n);
      r.excitation.resize(n);
      if (plan.drive == Drive::base_acceleration) r.y.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        r.z[i] = tr.z[i] + noise.z_m * gauss(rng);
        if (plan.drive == Drive::force) {
          r.excitation[i] = e.signal.value(times[i]) + noise.force_N * gauss(rng);
        } else {
          r.excitation[i] = e.signal.second_derivative(times[i]) + noise.a_base_m_s2 * gauss(rng);
          r.y[i] = e.signal.value(times[i]) + noise.z_m * gauss(rng);
        }
      }
      r.nominal_frequency_hz = f;
      r.metadata["source"] = "nlh-virtual-rig";
      r.metadata["sample_rate_hz"] = std::to_string(plan.sample_rate_hz);
      r.metadata["nominal_frequency_hz"] = std::to_string(f);
      if (plan.drive == Drive::base_acceleration) {
        r.mass_kg = m;
        r.nominal_amplitude_m = A;
        r.metadata["mass_kg"] = std::to_string(m);
        r.metadata["nominal_amplitude_m"] = std::to_string(A);
      } else {
        r.metadata["nominal_force_N"] = std::to_string(A);
      }
      records.push_back(std::move(r));
    }
  return records;
}

}  // namespace nlh
