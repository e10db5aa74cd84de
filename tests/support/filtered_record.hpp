// Records that went through a filter before they reached the library: a steep Butterworth band-pass
// run forward and backward (as a measurement chain's zero-phase digital filter), and an impact test
// of a structure's first mode to apply it to.
#pragma once
#include <nlharvest/identify/record.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace nlh::test {

/// 4th-order Butterworth low-pass (high_pass false) or high-pass at fc, as two biquads (bilinear
/// transform, prewarped), run forward then backward over x: zero phase, |H|^4 overall.
inline std::vector<double> butterworth4_zero_phase(std::vector<double> x, double fc, double fs, bool high_pass) {
  const double K = std::tan(3.14159265358979323846 * fc / fs);
  auto pass = [&](std::vector<double>& y) {
    for (double q : {0.54119610, 1.30656296}) {
      const double norm = 1.0 / (1.0 + K / q + K * K);
      const double b0 = high_pass ? norm : K * K * norm, b1 = high_pass ? -2 * b0 : 2 * b0, b2 = b0;
      const double a1 = 2.0 * (K * K - 1.0) * norm, a2 = (1.0 - K / q + K * K) * norm;
      double s1 = 0, s2 = 0;   // transposed direct form II, starting at rest
      for (double& v : y) {
        const double in = v, out = b0 * in + s1;
        s1 = b1 * in - a1 * out + s2;
        s2 = b2 * in - a2 * out;
        v = out;
      }
    }
  };
  pass(x);
  std::reverse(x.begin(), x.end());
  pass(x);
  std::reverse(x.begin(), x.end());
  return x;
}

/// Band-pass [lo_hz, hi_hz] (either 0: that edge left out) of x, forward and backward.
inline std::vector<double> band_pass(std::vector<double> x, double lo_hz, double hi_hz, double fs) {
  if (hi_hz > 0) x = butterworth4_zero_phase(std::move(x), hi_hz, fs, false);
  if (lo_hz > 0) x = butterworth4_zero_phase(std::move(x), lo_hz, fs, true);
  return x;
}

/// An impact test of a structure's first mode (f1 Hz, damping ratio zeta, 1 kg): a half-sine force
/// pulse (peak_N over pulse_s) at 0.1 s, then free decay; z and the force read by sensors with white
/// noise of noise_z_m and noise_force_N. Exact response of the mode by convolution at fs.
inline Record impact_record(const std::string& name, double fs = 1e4, std::size_t n = 40000, double noise_z_m = 1e-7,
                            double noise_force_N = 0.005, double f1 = 120, double zeta = 0.01, double peak_N = 200,
                            double pulse_s = 1e-3, unsigned seed = 7) {
  const double pi = 3.14159265358979323846, w = 2 * pi * f1, wd = w * std::sqrt(1 - zeta * zeta), dt = 1 / fs;
  Record r;
  r.name = name;
  r.path = name + ".csv";
  r.drive = Drive::force;
  r.sample_rate_hz = fs;
  r.t.resize(n);
  r.excitation.assign(n, 0.0);
  r.z.assign(n, 0.0);
  const std::size_t start = std::size_t(0.1 * fs), width = std::size_t(std::round(pulse_s * fs));
  for (std::size_t i = 0; i < n; ++i) r.t[i] = double(i) * dt;
  for (std::size_t k = 0; k <= width; ++k) r.excitation[start + k] = peak_N * std::sin(pi * double(k) / double(width));
  // z = sum of impulse responses h(t) = exp(-zeta w t) sin(wd t) / wd of each force sample times dt
  for (std::size_t k = 0; k <= width; ++k)
    for (std::size_t i = start + k; i < n; ++i) {
      const double tau = double(i - start - k) * dt;
      r.z[i] += r.excitation[start + k] * dt * std::exp(-zeta * w * tau) * std::sin(wd * tau) / wd;
    }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (double& z : r.z) z += noise_z_m * gauss(rng);
  for (double& f : r.excitation) f += noise_force_N * gauss(rng);
  return r;
}

/// The record with both channels band-passed (see band_pass).
inline Record filtered(Record r, double lo_hz, double hi_hz) {
  r.z = band_pass(std::move(r.z), lo_hz, hi_hz, r.sample_rate_hz);
  r.excitation = band_pass(std::move(r.excitation), lo_hz, hi_hz, r.sample_rate_hz);
  return r;
}

}  // namespace nlh::test
