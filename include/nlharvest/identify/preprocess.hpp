// Preprocessing of a measured record for identification: zero-phase low-pass
// (4th-order Butterworth run forward and backward, so no phase lag between
// channels), velocity and acceleration by central differences of the filtered
// displacement, the same filter on the excitation (so its phase matches), and
// an estimate of the displacement sensor's noise floor.
#pragma once
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "record.hpp"

namespace nlh {

namespace detail {
struct Biquad {
  double b0, b1, b2, a1, a2;
};
/// 2nd-order Butterworth low-pass sections (bilinear transform, prewarped) of a 4th-order filter.
inline std::vector<Biquad> butterworth4(double fc, double fs) {
  const double K = std::tan(pi * fc / fs);
  std::vector<Biquad> sections;
  for (double q : {0.54119610, 1.30656296}) {  // 1/(2 cos) of the 4th-order pole angles
    const double norm = 1.0 / (1.0 + K / q + K * K);
    Biquad s;
    s.b0 = K * K * norm;
    s.b1 = 2.0 * s.b0;
    s.b2 = s.b0;
    s.a1 = 2.0 * (K * K - 1.0) * norm;
    s.a2 = (1.0 - K / q + K * K) * norm;
    sections.push_back(s);
  }
  return sections;
}
inline void run_biquad(const Biquad& s, std::vector<double>& x) {
  if (x.empty()) return;
  // start in the steady state of the first value (no start-up transient)
  double s1 = (1.0 - s.b0) * x[0], s2 = (s.b2 - s.a2) * x[0];
  for (double& xi : x) {
    const double in = xi;
    const double y = s.b0 * in + s1;
    s1 = s.b1 * in - s.a1 * y + s2;
    s2 = s.b2 * in - s.a2 * y;
    xi = y;
  }
}
}  // namespace detail

/// Zero-phase low-pass: forward and backward through a 4th-order Butterworth at fc,
/// the ends padded by odd reflection so they do not ring.
inline std::vector<double> zero_phase_lowpass(const std::vector<double>& x, double fc, double fs) {
  const std::size_t n = x.size();
  if (n < 3 || !(fc < 0.49 * fs)) return x;
  const std::size_t pad = std::min<std::size_t>(n - 1, std::size_t(std::ceil(4.0 * fs / fc)));
  std::vector<double> y;
  y.reserve(n + 2 * pad);
  for (std::size_t i = pad; i >= 1; --i) y.push_back(2.0 * x[0] - x[i]);
  y.insert(y.end(), x.begin(), x.end());
  for (std::size_t i = 1; i <= pad; ++i) y.push_back(2.0 * x[n - 1] - x[n - 1 - i]);
  const auto sections = detail::butterworth4(fc, fs);
  for (const auto& s : sections) detail::run_biquad(s, y);
  std::reverse(y.begin(), y.end());
  for (const auto& s : sections) detail::run_biquad(s, y);
  std::reverse(y.begin(), y.end());
  return std::vector<double>(y.begin() + long(pad), y.begin() + long(pad + n));
}

/// Standard deviation of white noise on x, from its 4th differences (var = 70 sigma^2
/// for white noise; a smooth signal sampled well above its bandwidth adds almost
/// nothing), robustly by the median absolute value.
inline double noise_floor(const std::vector<double>& x) {
  if (x.size() < 8) return 0.0;
  std::vector<double> d;
  d.reserve(x.size());
  for (std::size_t i = 2; i + 2 < x.size(); ++i)
    d.push_back(std::abs(x[i - 2] - 4 * x[i - 1] + 6 * x[i] - 4 * x[i + 1] + x[i + 2]));
  std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
  return d[d.size() / 2] / 0.6744897501960817 / std::sqrt(70.0);
}

/// Frequency [Hz] of the largest spectral peak of x (mean removed, Hann window),
/// searched on a log grid between two cycles per record and fs/4.
inline double dominant_frequency(const std::vector<double>& x, double fs) {
  const std::size_t n = x.size();
  if (n < 16) return fs / 8;
  const std::size_t stride = std::max<std::size_t>(1, n / 4096);
  std::vector<double> s;
  double mean = 0;
  for (std::size_t i = 0; i < n; i += stride) s.push_back(x[i]);
  for (double v : s) mean += v;
  mean /= double(s.size());
  const double fsd = fs / double(stride), T = double(s.size()) / fsd;
  const double f_lo = 2.0 / T, f_hi = std::min(fs / 4, fsd / 2.5);
  if (!(f_hi > f_lo)) return f_lo;
  double best = f_lo, best_power = -1;
  const int grid = 400;
  for (int k = 0; k < grid; ++k) {
    const double f = f_lo * std::pow(f_hi / f_lo, double(k) / (grid - 1));
    std::complex<double> acc = 0, rot = std::polar(1.0, -2 * pi * f / fsd), ph = 1;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double w = 0.5 - 0.5 * std::cos(2 * pi * double(i) / double(s.size() - 1));
      acc += (s[i] - mean) * w * ph;
      ph *= rot;
      if ((i & 255) == 255) ph /= std::abs(ph);
    }
    if (std::norm(acc) > best_power) best_power = std::norm(acc), best = f;
  }
  return best;
}

/// A record ready for identification (all arrays have the record's length).
struct PreparedRecord {
  const Record* record = nullptr;
  double fs = 0.0;                  // Hz
  double dt = 0.0;                  // s, mean sampling interval
  double f0 = 0.0;                  // Hz, excitation (or dominant) frequency
  double cutoff_hz = 0.0;           // Hz, low-pass cutoff used for derivatives
  double noise_z = 0.0;             // m, estimated standard deviation of the z sensor noise
  double noise_v = 0.0;             // m/s, that noise after filtering and differentiation
  std::vector<double> z, v, a;      // filtered displacement, velocity, acceleration
  std::vector<double> excitation;   // filtered excitation (base acceleration or force)
  std::size_t edge = 0;             // samples at each end spoiled by the filter, skipped by equation error
  double z_rms = 0.0;               // m, rms of z about its mean (NRMSE denominator)
  double v_rms = 0.0;
  double excitation_rms = 0.0;
};

struct PreprocessOptions {
  double cutoff_hz = 0.0;           // 0: automatic, clamp(10 f0, fs/50, fs/5)
  double cutoff_harmonics = 10.0;
};

/// Filters a record and differentiates it. f0 is the record's nominal frequency if
/// its metadata gives one, else the dominant spectral peak of z.
inline PreparedRecord preprocess(const Record& r, const PreprocessOptions& o = {}) {
  PreparedRecord p;
  p.record = &r;
  const std::size_t n = r.t.size();
  if (n < 3) throw InvalidParameter(r.path + ": a record needs at least 3 samples");
  p.fs = r.sample_rate_hz > 0 ? r.sample_rate_hz : double(n - 1) / (r.t.back() - r.t.front());
  p.dt = (r.t.back() - r.t.front()) / double(n - 1);
  p.f0 = std::isfinite(r.nominal_frequency_hz) && r.nominal_frequency_hz > 0 ? r.nominal_frequency_hz
                                                                              : dominant_frequency(r.z, p.fs);
  p.cutoff_hz = o.cutoff_hz > 0 ? std::min(o.cutoff_hz, 0.45 * p.fs)
                                : std::clamp(o.cutoff_harmonics * p.f0, p.fs / 50.0, p.fs / 5.0);
  p.noise_z = noise_floor(r.z);
  p.z = zero_phase_lowpass(r.z, p.cutoff_hz, p.fs);
  p.excitation = zero_phase_lowpass(r.excitation, p.cutoff_hz, p.fs);
  p.v.assign(n, 0.0);
  p.a.assign(n, 0.0);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h0 = r.t[i] - r.t[i - 1], h1 = r.t[i + 1] - r.t[i];
    p.v[i] = (p.z[i + 1] - p.z[i - 1]) / (h0 + h1);
    p.a[i] = 2.0 * (h0 * p.z[i + 1] - (h0 + h1) * p.z[i] + h1 * p.z[i - 1]) / (h0 * h1 * (h0 + h1));
  }
  p.v[0] = (p.z[1] - p.z[0]) / (r.t[1] - r.t[0]);
  p.v[n - 1] = (p.z[n - 1] - p.z[n - 2]) / (r.t[n - 1] - r.t[n - 2]);
  p.a[0] = p.a[1];
  p.a[n - 1] = p.a[n - 2];
  {
    // noise gain of filter + central difference, measured on unit pseudo-random white noise
    const std::size_t m = std::min<std::size_t>(n, 8192);
    std::vector<double> w(m);
    std::uint64_t state = 0x9E3779B97F4A7C15ull;
    for (double& x : w) {
      double acc = 0;  // sum of 12 uniforms - 6: unit variance, near Gaussian
      for (int k = 0; k < 12; ++k) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        acc += double(state >> 11) / 9007199254740992.0;
      }
      x = acc - 6.0;
    }
    const auto wf = zero_phase_lowpass(w, p.cutoff_hz, p.fs);
    double g = 0;
    std::size_t count = 0;
    for (std::size_t i = m / 8; i + m / 8 < m; ++i, ++count) g += std::pow((wf[i + 1] - wf[i - 1]) / (2 * p.dt), 2);
    p.noise_v = p.noise_z * std::sqrt(g / double(std::max<std::size_t>(count, 1)));
  }
  p.edge = std::min<std::size_t>(n / 4, std::size_t(std::ceil(p.fs / p.cutoff_hz)) + 2);
  double mz = 0, me = 0;
  for (std::size_t i = 0; i < n; ++i) mz += r.z[i], me += r.excitation[i];
  mz /= double(n);
  me /= double(n);
  for (std::size_t i = 0; i < n; ++i) {
    p.z_rms += (r.z[i] - mz) * (r.z[i] - mz);
    p.v_rms += p.v[i] * p.v[i];
    p.excitation_rms += r.excitation[i] * r.excitation[i];
  }
  p.z_rms = std::sqrt(p.z_rms / double(n));
  p.v_rms = std::sqrt(p.v_rms / double(n));
  p.excitation_rms = std::sqrt(p.excitation_rms / double(n));
  return p;
}

}  // namespace nlh
