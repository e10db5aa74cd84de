// Preprocessing of a measured record for identification: zero-phase low-pass
// (4th-order Butterworth run forward and backward, so no phase lag between
// channels), velocity and acceleration by central differences of the filtered
// displacement, the same filter on the excitation (so its phase matches), and
// an estimate of the displacement sensor's noise floor - read inside the pass
// band when the record went through a filter before it reached us (stated in
// its metadata or seen in its spectrum), or called unknown.
//
// Nothing here assumes a tone or a number of cycles: records may be stepped
// sines, multisines, noise, chirps, free decays or closed-loop trajectories. The
// cutoff comes from the spectrum of z against its white noise floor (where the
// response sinks into the noise), the simulation's drive is filtered only above
// the band the excitation and the response occupy, and the output-error fit
// window is sized by the slowest substantial component of the response (or the
// nominal frequency of a stepped sine).
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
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

namespace detail {
/// In-place radix-2 FFT (x.size() a power of two).
inline void fft(std::vector<std::complex<double>>& x) {
  const std::size_t n = x.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(x[i], x[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const std::complex<double> step = std::polar(1.0, -2 * pi / double(len));
    for (std::size_t i = 0; i < n; i += len) {
      std::complex<double> w = 1;
      for (std::size_t k = 0; k < len / 2; ++k, w *= step) {
        const std::complex<double> u = x[i + k], v = x[i + k + len / 2] * w;
        x[i + k] = u + v;
        x[i + k + len / 2] = u - v;
      }
    }
  }
}
}  // namespace detail

/// Averaged periodogram (Welch: 4-term Blackman-Harris segments, half overlapping, each segment's
/// mean removed) of a signal, as a variance density per bin: white noise of variance s^2 gives s^2
/// in every bin, and sum_k 2 density_k / L over bins 1 .. L/2 is the variance.
struct Spectrum {
  double df = 0;                   // Hz, bin spacing
  std::vector<double> density;     // bins 0 .. L/2
  std::size_t length = 0;          // L, samples per segment
};

namespace detail {
/// Welch segment length for n samples: a power of two giving at least three half-overlapping segments.
inline std::size_t welch_length(std::size_t n) {
  std::size_t L = 16;
  while (2 * L <= n / 2 && L < (std::size_t(1) << 16)) L *= 2;
  return L;
}
inline Spectrum welch(const std::vector<double>& x, double fs, std::size_t L) {
  Spectrum s;
  s.length = L;
  std::vector<double> w(L);
  double w2 = 0;
  for (std::size_t i = 0; i < L; ++i) {   // 4-term Blackman-Harris: sidelobes 92 dB down
    const double a = 2 * pi * double(i) / double(L);
    w[i] = 0.35875 - 0.48829 * std::cos(a) + 0.14128 * std::cos(2 * a) - 0.01168 * std::cos(3 * a);
    w2 += w[i] * w[i];
  }
  s.df = fs / double(L);
  s.density.assign(L / 2 + 1, 0.0);
  std::vector<std::complex<double>> buf(L);
  std::size_t segments = 0;
  for (std::size_t begin = 0; begin + L <= x.size(); begin += L / 2, ++segments) {
    double mean = 0;
    for (std::size_t i = 0; i < L; ++i) mean += x[begin + i];
    mean /= double(L);
    for (std::size_t i = 0; i < L; ++i) buf[i] = (x[begin + i] - mean) * w[i];
    fft(buf);
    for (std::size_t k = 0; k <= L / 2; ++k) s.density[k] += std::norm(buf[k]) / w2;
  }
  for (double& v : s.density) v /= double(std::max<std::size_t>(segments, 1));
  return s;
}
}  // namespace detail

/// Spectrum of x, estimated on its second differences (prewhitened, so that the window's leakage
/// from a large slow component does not hide a small fast one) and divided by the second
/// difference's gain 16 sin^4(pi f / fs). The bins within the window's main lobe around 0 Hz
/// (bins 0-3) are taken from the spectrum of x itself, where that division
/// would amplify leakage.
inline Spectrum prewhitened_spectrum(const std::vector<double>& x, double fs) {
  const std::size_t n = x.size();
  if (n < 16) return {};
  const std::size_t L = detail::welch_length(n);
  std::vector<double> d(n - 2);
  for (std::size_t i = 1; i + 1 < n; ++i) d[i - 1] = x[i + 1] - 2 * x[i] + x[i - 1];
  Spectrum s = detail::welch(d, fs, L);
  const Spectrum direct = detail::welch(x, fs, L);
  for (std::size_t k = 0; k < s.density.size(); ++k)
    s.density[k] = k < 4 ? direct.density[k] : s.density[k] / std::pow(2 * std::sin(pi * double(k) / double(L)), 4);
  return s;
}

/// Where a signal's spectrum stands above its white noise floor.
struct ResponseBand {
  double edge_hz = 0;       // band edge: the ideal low-pass cutoff that best separates signal from noise; 0: no signal
  double centroid_hz = 0;   // spectral centroid of the signal power (noise removed) below the edge
  double slow_hz = 0;       // frequency below which a quarter of that power lies: the slowest substantial component
  double bulk_hz = 0;       // frequency below which 99% of it lies
};

namespace detail {
/// Bin of the ideal low-pass cutoff that minimises the estimated derivative error: noise power kept
/// below plus signal power lost above, both weighted by f^2 (0: no bin from `first` on is worth keeping).
inline std::size_t best_cutoff_bin(const std::vector<double>& density, double noise, std::size_t first) {
  double lost = 0;   // signal power above the bin, weighted by k^2
  for (std::size_t k = first; k < density.size(); ++k) lost += std::max(0.0, density[k] - noise) * double(k * k);
  double kept_noise = 0, best = lost;
  std::size_t edge = 0;
  for (std::size_t k = first; k < density.size(); ++k) {
    lost -= std::max(0.0, density[k] - noise) * double(k * k);
    kept_noise += noise * double(k * k);
    if (lost + kept_noise < best) best = lost + kept_noise, edge = k;
  }
  return edge;
}
}  // namespace detail

/// Response band of x (sampled at fs, white noise of standard deviation noise_sd). The edge minimises
/// the estimated error of the derivative behind an ideal low-pass at that frequency, so it lies where
/// the signal sinks into the noise, and an isolated spike far above the band (a sensor artefact) does
/// not move it. The first bins (the window's main lobe around 0 Hz) count as slow power only.
inline ResponseBand response_band(const std::vector<double>& x, double fs, double noise_sd) {
  ResponseBand b;
  const Spectrum s = prewhitened_spectrum(x, fs);
  const std::size_t K = s.density.size(), first = 4;
  if (K < 2 * first) return b;
  double peak = 0;
  for (std::size_t k = first; k < K; ++k) peak = std::max(peak, s.density[k]);
  // a noise-free (simulated) record: the floor is then the rounding of the spectrum
  const double noise = std::max(noise_sd * noise_sd, 1e-24 * peak);
  const std::size_t edge = detail::best_cutoff_bin(s.density, noise, first);
  if (edge == 0) return b;
  b.edge_hz = double(edge) * s.df;
  // one-sided power per bin (2 density / L), noise removed; bins 1 .. first-1 come from the direct spectrum
  std::vector<double> power(edge + 1, 0.0);
  const double L = double(s.length);
  for (std::size_t k = 1; k <= edge; ++k) power[k] = 2.0 * std::max(0.0, s.density[k] - noise) / L;
  double total = 0, moment = 0;
  for (std::size_t k = 1; k <= edge; ++k) total += power[k], moment += power[k] * double(k) * s.df;
  if (!(total > 0)) return b;
  b.centroid_hz = moment / total;
  double acc = 0;
  for (std::size_t k = 1; k <= edge; ++k) {
    acc += power[k];
    const double f = double(k) * s.df;
    if (!(b.slow_hz > 0) && acc >= 0.25 * total) b.slow_hz = f;
    if (!(b.bulk_hz > 0) && acc >= 0.99 * total) b.bulk_hz = f;
  }
  return b;
}

/// The noise floor of a channel, and the filter its spectrum shows it went through. A band-passed or
/// low-passed record has lost the top of its spectrum, where the white floor is read (noise_floor):
/// the floor is then read from the flat part of the spectrum left between the signal and the cut, or
/// is unknown when the signal reaches the cut.
struct NoiseEstimate {
  double sd = 0;             // standard deviation of the white noise at the floor's level (before the filter);
                             // when !known only a lower bound (what the cut part shows)
  bool known = true;
  FilterBand cut;            // the pass band: stated in the metadata, or detected (none: not cut)
  bool stated = false;       // cut is the metadata's, not a detection
  double low_depth_decades = 0, high_depth_decades = 0;  // detected: how far the spectrum past each edge
                                                         // lies below the level inside the band
  double read_lo_hz = 0, read_hi_hz = 0;                 // where the floor was read (0: from 4th differences)
  double fourth_difference_sd = 0;                       // noise_floor() of the channel, for comparison
  double upper_sd = 0;       // when !known: the floor lies no higher (the lowest level in the pass band's top octave)
  bool rounding_floor = false;   // detected low-pass whose stop band lies at the rounding of the numbers:
                                 // a noise-free record's band edge looks the same
};

namespace detail {
/// Bands of 1/8 octave from bin 4 (above the window's main lobe around 0 Hz), each at the median of its
/// bins' densities (robust to lines); f_hz at the band's geometric centre.
struct SpectralBand {
  std::size_t begin = 0, end = 0;
  double f_lo_hz = 0, f_hi_hz = 0, f_hz = 0, level = 0;
};
inline std::vector<SpectralBand> octave_bands(const Spectrum& s) {
  std::vector<SpectralBand> out;
  std::vector<double> v;
  const std::size_t K = s.density.size();
  for (std::size_t b = 4; b < K;) {
    const std::size_t e = std::min(K, std::max(b + 1, std::size_t(std::ceil(double(b) * std::pow(2.0, 0.125)))));
    v.assign(s.density.begin() + long(b), s.density.begin() + long(e));
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    out.push_back({b, e, double(b) * s.df, double(e - 1) * s.df, std::sqrt(double(b) * double(e - 1)) * s.df,
                   v[v.size() / 2]});
    b = e;
  }
  return out;
}
inline double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// Least-squares slope of log level against log frequency over the bands [lo, hi]: 0 for white
/// noise, -4 for a structure's displacement above its last mode.
inline double log_slope(const std::vector<SpectralBand>& b, std::size_t lo, std::size_t hi) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0, n = 0;
  for (std::size_t j = lo; j <= hi && j < b.size(); ++j) {
    const double x = std::log10(b[j].f_hz), y = std::log10(std::max(b[j].level, 1e-300));
    sx += x, sy += y, sxx += x * x, sxy += x * y, n += 1;
  }
  const double den = n * sxx - sx * sx;
  return den > 0 ? (n * sxy - sx * sy) / den : 0.0;
}

/// A filter's edge in the band levels.
struct CutEdge {
  double hz = 0, depth_decades = 0;
};

/// How a cut is told from a band-limited signal above a white floor, which also falls by decades
/// at its band's edge. A low-pass leaves no white floor above its edge: the spectrum's top octave
/// (or what lies above the stop side, when higher) keeps falling, steeper than f^-3, or lies at the
/// rounding of the numbers (`rounding_floor`: the 4th differences read below 1e-7 of the signal's
/// range, finer than any sensor). A high-pass removes the sensor's noise too: the spectrum below
/// its edge lies 2 decades below the white level inside the band (`white_level`).
struct CutTest {
  bool upper = true;
  bool rounding_floor = false;
  double white_level = HUGE_VAL;
};

/// Ratio of the lowest level over the half octave on the pass side of band j to the highest over
/// the octave beyond one octave away on the stop side (0 when band j does not qualify, see CutTest).
inline double cut_ratio(const std::vector<SpectralBand>& b, std::size_t j, const CutTest& t) {
  const double f = b[j].f_hz, half = std::sqrt(2.0);
  double pass_min = HUGE_VAL, stop_max = 0;
  std::size_t n_pass = 0, n_stop = 0, beyond = b.size();
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double x = b[i].f_hz;
    const bool pass = t.upper ? x >= f / half && x <= f : x >= f && x <= f * half;
    const bool stop = t.upper ? x >= 2 * f && x <= 4 * f : x <= 0.5 * f && x >= 0.25 * f;
    if (pass) pass_min = std::min(pass_min, b[i].level), ++n_pass;
    if (stop) stop_max = std::max(stop_max, b[i].level), ++n_stop, beyond = std::min(beyond, i);
  }
  // exact zeros past the edge: a constant or a rounding-free synthetic signal, not a filter to detect
  if (n_pass < 2 || n_stop < 2 || !(stop_max > 0)) return 0.0;
  if (t.upper && !t.rounding_floor) {
    // the top octave (from the stop side on when that lies higher, at least the top 3 bands)
    std::size_t top = std::min(beyond, b.size() >= 3 ? b.size() - 3 : 0);
    while (top + 3 < b.size() && b[top].f_hz < 0.5 * b.back().f_hi_hz) ++top;
    if (!(log_slope(b, top, b.size() - 1) < -3)) return 0.0;
  }
  if (!t.upper && !(stop_max <= 1e-2 * t.white_level)) return 0.0;
  return pass_min / stop_max;
}

/// The edge of a low-pass (t.upper) or high-pass cut: the band whose cut_ratio is largest, when it is
/// 2.5 decades (a high-pass: 2) or more: a fall steeper than f^-8 (f^-6.6), where a structure's
/// displacement falls as f^-4 above its last mode and rises no faster than f^4 below its first, and
/// a 4th-order Butterworth run forward and backward falls 4.8 decades per octave. A high-pass edge
/// lies a few bins from 0 Hz, where the window's main lobe (4 bins) smears the fall: the lower
/// threshold. The depth is how far the median level past the edge lies below the level at the edge.
inline CutEdge cut_edge(const std::vector<SpectralBand>& b, const CutTest& t) {
  double best = 0;
  std::size_t at = 0;
  for (std::size_t j = 0; j < b.size(); ++j)
    if (const double r = cut_ratio(b, j, t); r > best) best = r, at = j;
  CutEdge c;
  if (!(best >= std::pow(10.0, t.upper ? 2.5 : 2.0))) return c;
  // the corner: from the far end of the pass side's half octave toward the stop side, the first band
  // from which the local slope (over 3 bands) is steeper than f^-8 (f^8 for a high-pass), as a
  // 4th-order Butterworth forward and backward is at its corner; else the band itself
  const double f = b[at].f_hz, half = std::sqrt(2.0);
  std::size_t k = at;
  if (t.upper) {
    std::size_t i = 0;
    while (i < at && b[i].f_hz < f / half) ++i;
    for (; i + 1 < b.size() && b[i].f_hz < 2 * f; ++i)
      if (i > 0 && log_slope(b, i - 1, i + 1) < -8) { k = i; break; }
    while (k > 1 && log_slope(b, k - 2, k) < -8) --k;   // a steep fall that began below the half octave
  } else {
    std::size_t i = at;
    while (i + 1 < b.size() && b[i + 1].f_hz <= f * half) ++i;
    for (; i > 0 && b[i].f_hz > 0.5 * f; --i)
      if (i + 1 < b.size() && log_slope(b, i - 1, i + 1) > 8) { k = i; break; }
    while (k + 2 < b.size() && log_slope(b, k, k + 2) > 8) ++k;
  }
  c.hz = b[k].f_hz;
  std::vector<double> past;
  for (std::size_t i = 0; i < b.size(); ++i)
    if (t.upper ? i > k : i < k) past.push_back(b[i].level);
  c.depth_decades = std::log10(b[k].level / std::max(median_of(past), 1e-300));
  return c;
}

/// Reads the white floor from the flat part of the spectrum below top_hz: the half octave below it
/// must be flat (every band within a factor 3 of its median, and no trend steeper than f^-1 or f^1);
/// the part extends down while the bands stay within that factor, and must end above a signal: a
/// band a decade or more above it between bin 8 (clear of the window's leakage around 0 Hz) and its
/// lower end. A flat part reaching down to there is the signal itself (a force pulse, band-limited
/// noise driving the rig), not the sensor's floor. The floor is the mean density over the part's
/// bins. False when there is no such part.
inline bool plateau_noise(const Spectrum& s, const std::vector<SpectralBand>& b, double top_hz, NoiseEstimate& e) {
  std::vector<double> levels;
  std::size_t lo = b.size(), hi = 0;
  for (std::size_t j = 0; j < b.size(); ++j)
    if (b[j].f_hz >= top_hz / std::sqrt(2.0) && b[j].f_hz <= top_hz) levels.push_back(b[j].level), lo = std::min(lo, j), hi = j;
  if (levels.size() < 3) return false;
  const double level = median_of(levels);
  const auto flat = [&](double x) { return x >= level / 3 && x <= 3 * level; };
  if (!(level > 0) || !std::all_of(levels.begin(), levels.end(), flat) || std::abs(log_slope(b, lo, hi)) > 1) return false;
  while (lo > 0 && flat(b[lo - 1].level)) --lo;
  double signal = 0;
  for (std::size_t j = 0; j < lo; ++j)
    if (b[j].begin >= 8) signal = std::max(signal, b[j].level);
  if (!(signal >= 10 * level)) return false;
  double sum = 0;
  for (std::size_t k = b[lo].begin; k < b[hi].end; ++k) sum += s.density[k];
  e.sd = std::sqrt(sum / double(b[hi].end - b[lo].begin));
  e.read_lo_hz = b[lo].f_lo_hz;
  e.read_hi_hz = b[hi].f_hi_hz;
  return true;
}

/// The lowest band level over the octave below f_hz: the white floor of a pass band lies no higher.
inline double lowest_level_below(const std::vector<SpectralBand>& b, double f_hz) {
  double lowest = HUGE_VAL;
  for (const SpectralBand& x : b)
    if (x.f_hz <= f_hz && x.f_hz >= 0.5 * f_hz) lowest = std::min(lowest, x.level);
  return lowest;
}
}  // namespace detail

/// Noise floor of x (sampled at fs) and the filter it went through: the `stated` pass band when given
/// (a record's metadata; an empty band: stated unfiltered), else the cut its spectrum shows. Uncut, or
/// cut only below the band, the floor is noise_floor(x); cut above the band, it is read from the flat
/// part of the spectrum inside the pass band (below 0.7 of the upper edge, stated or detected at the
/// corner, where a 4th-order Butterworth run forward and backward is still within 11% of flat), and
/// is unknown when there is none: the signal reaches the cut.
inline NoiseEstimate estimate_noise(const std::vector<double>& x, double fs, const FilterBand* stated = nullptr) {
  NoiseEstimate e;
  e.sd = e.fourth_difference_sd = noise_floor(x);
  const Spectrum s = prewhitened_spectrum(x, fs);
  const std::vector<detail::SpectralBand> bands = detail::octave_bands(s);
  if (stated) {
    e.cut = *stated;
    e.stated = true;
  } else if (!x.empty()) {
    const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
    detail::CutTest upper;
    upper.rounding_floor = e.fourth_difference_sd <= 1e-7 * (*hi - *lo);
    const detail::CutEdge high = detail::cut_edge(bands, upper);
    e.cut.high_hz = high.hz, e.high_depth_decades = high.depth_decades;
    e.rounding_floor = upper.rounding_floor && high.hz > 0;
  }
  const double top = 0.7 * e.cut.high_hz;
  if (e.cut.low_passed() && !detail::plateau_noise(s, bands, top, e)) {
    e.known = false;
    const double lowest = detail::lowest_level_below(bands, top);
    e.upper_sd = std::isfinite(lowest) ? std::sqrt(lowest) : e.sd;
  }
  if (!e.stated) {
    detail::CutTest lower;
    lower.upper = false;
    lower.white_level = e.known ? e.sd * e.sd : e.upper_sd * e.upper_sd;
    const detail::CutEdge low = detail::cut_edge(bands, lower);
    e.cut.low_hz = low.hz, e.low_depth_decades = low.depth_decades;
  }
  return e;
}

/// The stated filter of a record, if its metadata gives one.
inline const FilterBand* stated_filter(const Record& r) { return r.filter_stated ? &r.filter : nullptr; }

/// How records are filtered: chosen once for a data set (see choose_preprocessing)
/// and stored with a fit, so that validation records are processed alike.
struct PreprocessOptions {
  double cutoff_hz = 0.0;        // derivative low-pass (z, and the excitation in the equation error); 0: from the spectra
  double drive_cutoff_hz = 0.0;  // low-pass of the excitation that drives the simulation: at least this, and
                                 // above the band the records' excitation and response occupy
  double cutoff_margin = 1.5;    // cutoffs are this many times the band edge ...
  double bulk_factor = 2.5;      // ... and this many times the frequency below which 99% of z's power lies
  double fit_window_cycles = 25; // output-error fit window: this many cycles of the slowest substantial component ...
  double fit_window_min_s = 4;   // ... and at least this long
};

inline double record_sample_rate(const Record& r) {
  return r.sample_rate_hz > 0 ? r.sample_rate_hz : double(r.t.size() - 1) / (r.t.back() - r.t.front());
}

/// Cutoffs for one record from its spectra: the derivative cutoff above the band where z stands above
/// its noise (margin x band edge, at least 20 cycles per record length and fs/1000, at most fs/5; fs/50
/// when nothing stands above the noise); the drive cutoff above the excitation's own band (at most
/// 0.4 fs): the simulation's input loses only sensor noise.
struct Cutoffs {
  double derivative_hz = 0, drive_hz = 0;
  ResponseBand z_band, excitation_band;
  NoiseEstimate z_noise, excitation_noise;
};
inline Cutoffs record_cutoffs(const Record& r, double fs, const PreprocessOptions& o = {}) {
  Cutoffs c;
  const double T = r.t.back() - r.t.front();
  c.z_noise = estimate_noise(r.z, fs, stated_filter(r));
  c.excitation_noise = estimate_noise(r.excitation, fs, stated_filter(r));
  // an unknown floor's lower bound puts a band edge inside the filter's fall: the cutoffs then pass
  // all the record holds, and never filter out input
  c.z_band = response_band(r.z, fs, c.z_noise.sd);
  c.excitation_band = response_band(r.excitation, fs, c.excitation_noise.sd);
  const double lo = std::min(fs / 5, std::max(20.0 / T, fs / 1000)), hi = fs / 5;
  // where the signal sinks into the noise, with a margin; and far enough above the bulk of the
  // response that the filter leaves it unattenuated (the margin alone is tight when the band edge
  // lies just above a decaying or weak tone)
  const double needed = std::max(o.cutoff_margin * c.z_band.edge_hz, o.bulk_factor * c.z_band.bulk_hz);
  c.derivative_hz = c.z_band.edge_hz > 0 ? std::clamp(needed, lo, hi) : fs / 50;
  // noise on the drive is not noise on the simulated motion: near stick it moves breakaway, and a fit
  // then biases friction; so the drive keeps its own band only. An excitation whose band cannot be told
  // from its noise (white noise, or nothing but sensor noise) is filtered like z: what lies above z's
  // response band moved the mass less than z's noise.
  c.drive_hz = c.excitation_band.edge_hz > 0
                   ? std::min(std::max(o.cutoff_margin * c.excitation_band.edge_hz, lo), 0.4 * fs)
                   : c.derivative_hz;
  return c;
}

/// One preprocessing for a whole data set, so that all its records are filtered alike: the derivative
/// cutoff is the one given, else the widest any record needs (record_cutoffs); the drive cutoff is at
/// least the one given and at least what any record's excitation needs (never filter out input).
struct DataSetCutoffs {
  PreprocessOptions options;        // with both cutoffs fixed
  std::string derivative_from;      // the record that set the derivative cutoff ("" when given)
  double derivative_band_hz = 0;    // the band edge of that record's z ...
  double derivative_bulk_hz = 0;    // ... and the frequency below which 99% of its power lies
  bool drive_widened = false;       // a drive cutoff was given, and the records' excitation needed more
};
inline DataSetCutoffs choose_cutoffs(const std::vector<Record>& records, const PreprocessOptions& o = {}) {
  DataSetCutoffs out;
  out.options = o;
  double derivative = 0, drive = 0;
  for (const Record& r : records) {
    const Cutoffs c = record_cutoffs(r, record_sample_rate(r), o);
    if (c.derivative_hz > derivative) derivative = c.derivative_hz, out.derivative_from = r.name, out.derivative_band_hz = c.z_band.edge_hz,
      out.derivative_bulk_hz = c.z_band.bulk_hz;
    drive = std::max(drive, c.drive_hz);
  }
  if (o.cutoff_hz > 0) out.derivative_from.clear(), out.derivative_band_hz = 0;
  else out.options.cutoff_hz = derivative;
  out.options.drive_cutoff_hz = std::max(o.drive_cutoff_hz, drive);
  out.drive_widened = o.drive_cutoff_hz > 0 && out.options.drive_cutoff_hz > o.drive_cutoff_hz;
  return out;
}

/// A record ready for identification (all arrays have the record's length).
struct PreparedRecord {
  const Record* record = nullptr;
  double fs = 0.0;                  // Hz
  double dt = 0.0;                  // s, mean sampling interval
  double f0 = 0.0;                  // Hz, the nominal (stepped-sine) frequency if known, else characteristic_hz;
                                    // only the per-record harmonic diagnosis uses it
  double characteristic_hz = 0.0;   // Hz, spectral centroid of the response band of z (for sizing only)
  double band_hz = 0.0;             // Hz, edge of the band where z stands above its noise (0: nowhere)
  double fit_window_s = 0.0;        // s, how long an output-error fit window must be
  double cutoff_hz = 0.0;           // Hz, low-pass cutoff used for derivatives (and the excitation beside them)
  double drive_cutoff_hz = 0.0;     // Hz, low-pass of the excitation that drives the simulation
  double noise_z = 0.0;             // m, estimated standard deviation of the z sensor noise (a lower bound
                                    // when !z_noise.known)
  double noise_excitation = 0.0;    // m/s^2 or N, the same for the excitation sensor (its noise drives the simulation)
  NoiseEstimate z_noise, excitation_noise;   // how the two were read, and the filter the spectra show
  double noise_v = 0.0;             // m/s, that noise after filtering and differentiation
  std::vector<double> z, v, a;      // filtered displacement, velocity, acceleration
  std::vector<double> excitation;   // excitation filtered like z (base acceleration or force), for the equation error
  std::vector<double> drive;        // excitation filtered only above its own band: drives the simulation
  std::size_t edge = 0;             // samples at each end spoiled by the filter, skipped by equation error
  double z_start = 0.0, v_start = 0.0;   // state at the first sample, where simulations start (start_state)
  double z_rms = 0.0;               // m, rms of z about its mean (NRMSE denominator)
  double v_rms = 0.0;
  double excitation_rms = 0.0;
};

namespace detail {
/// n samples of reproducible pseudo-random white noise of unit variance (near Gaussian: a sum of
/// 12 uniforms - 6); the same `seed` gives the same samples on every machine and thread count.
inline std::vector<double> unit_white_noise(std::size_t n, std::uint64_t seed = 0) {
  std::vector<double> w(n);
  std::uint64_t state = 0x9E3779B97F4A7C15ull ^ (seed * 0xD1B54A32D192ED03ull);
  for (double& x : w) {
    double acc = 0;
    for (int k = 0; k < 12; ++k) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      acc += double(state >> 11) / 9007199254740992.0;
    }
    x = acc - 6.0;
  }
  return w;
}
/// Standard deviation of the velocity that white noise of unit variance on z gives after the
/// filter and the central difference, measured on pseudo-random noise.
inline double derivative_noise_gain(std::size_t n, double cutoff_hz, double fs, double dt) {
  const std::size_t m = std::min<std::size_t>(n, 8192);
  const std::vector<double> w = unit_white_noise(m);
  const auto wf = zero_phase_lowpass(w, cutoff_hz, fs);
  double g = 0;
  std::size_t count = 0;
  for (std::size_t i = m / 8; i + m / 8 < m; ++i, ++count) g += std::pow((wf[i + 1] - wf[i - 1]) / (2 * dt), 2);
  return std::sqrt(g / double(std::max<std::size_t>(count, 1)));
}
/// Velocity and acceleration by central differences on a possibly non-uniform grid.
inline void differentiate(const std::vector<double>& t, const std::vector<double>& z, std::vector<double>& v,
                          std::vector<double>& a) {
  const std::size_t n = t.size();
  v.assign(n, 0.0);
  a.assign(n, 0.0);
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
    v[i] = (z[i + 1] - z[i - 1]) / (h0 + h1);
    a[i] = 2.0 * (h0 * z[i + 1] - (h0 + h1) * z[i] + h1 * z[i - 1]) / (h0 * h1 * (h0 + h1));
  }
  v[0] = (z[1] - z[0]) / (t[1] - t[0]);
  v[n - 1] = (z[n - 1] - z[n - 2]) / (t[n - 1] - t[n - 2]);
  a[0] = a[1];
  a[n - 1] = a[n - 2];
}
/// Least-squares polynomial of `degree` through z over the first w samples: its value and slope at
/// the first sample, and the slope's weights on the samples.
struct StartPolynomial {
  double z = 0, v = 0;
  Eigen::VectorXd slope_weights;
};
inline StartPolynomial start_polynomial(const std::vector<double>& t, const std::vector<double>& z, std::size_t w, int degree) {
  const double T = t[w - 1] - t[0];
  Eigen::MatrixXd A(Eigen::Index(w), degree + 1);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(Eigen::Index(w));
  for (std::size_t i = 0; i < w; ++i) {
    const double x = (t[i] - t[0]) / T;   // scaled time: a well-conditioned basis
    for (int j = 0; j <= degree; ++j) A(Eigen::Index(i), j) = std::pow(x, j);
    b[Eigen::Index(i)] = z[i];
  }
  const Eigen::MatrixXd pinv = A.completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::VectorXd c = pinv * b;
  return {c[0], c[1] / T, pinv.row(1).transpose() / T};
}

/// The state (z, z') at the first sample, where simulations start, from a least-squares cubic
/// through the raw z. The zero-phase filter cannot give it: its odd reflection at the ends zeroes
/// the curvature there, so a record released from a displacement (a free decay, a record cut from
/// a longer one) would start its simulation with the velocity of a later instant. The window spans
/// half a radian of the highest frequency standing above the noise (`band_hz`), where the cubic's
/// truncation error stays small, and no fewer samples than a cubic needs against the noise. A
/// slope within three of its standard deviations (under the z noise `noise_sd`) of zero is zero:
/// a record that starts at rest does not get a free transient from its first samples' noise.
inline std::array<double, 2> start_state(const std::vector<double>& t, const std::vector<double>& z, double band_hz,
                                         double cutoff_hz, double noise_sd, double fs) {
  if (z.size() < 7) return {z.front(), 0.0};
  const double span_s = band_hz > 0 ? 0.5 / (2 * pi * band_hz) : 1 / (2 * cutoff_hz);
  const std::size_t w = std::min(z.size(), std::max<std::size_t>(7, std::size_t(std::ceil(span_s * fs)) + 1));
  const StartPolynomial c = start_polynomial(t, z, w, 3);
  const bool moving = std::abs(c.v) > 3 * noise_sd * c.slope_weights.norm();
  return {c.z, moving ? c.v : 0.0};
}
}  // namespace detail

/// Filters a record and differentiates it. Cutoffs not fixed by the options are chosen from this
/// record's spectra (record_cutoffs); a data set fixes them for all its records (make_dataset).
inline PreparedRecord preprocess(const Record& r, const PreprocessOptions& o = {}) {
  PreparedRecord p;
  p.record = &r;
  const std::size_t n = r.t.size();
  if (n < 3) throw InvalidParameter(r.path + ": a record needs at least 3 samples");
  p.fs = record_sample_rate(r);
  p.dt = (r.t.back() - r.t.front()) / double(n - 1);
  const Cutoffs c = record_cutoffs(r, p.fs, o);
  p.band_hz = c.z_band.edge_hz;
  p.characteristic_hz = c.z_band.centroid_hz > 0 ? c.z_band.centroid_hz : p.fs / 50;
  const bool tone = std::isfinite(r.nominal_frequency_hz) && r.nominal_frequency_hz > 0;
  p.f0 = tone ? r.nominal_frequency_hz : p.characteristic_hz;
  // a stepped sine needs cycles of its tone; any other record cycles of its slowest substantial component
  const double slow_hz = tone ? r.nominal_frequency_hz : (c.z_band.slow_hz > 0 ? c.z_band.slow_hz : p.characteristic_hz);
  p.fit_window_s = std::max(o.fit_window_min_s, o.fit_window_cycles / slow_hz);
  p.cutoff_hz = o.cutoff_hz > 0 ? std::min(o.cutoff_hz, 0.45 * p.fs) : c.derivative_hz;
  p.drive_cutoff_hz = o.drive_cutoff_hz > 0 ? std::min(o.drive_cutoff_hz, 0.45 * p.fs) : c.drive_hz;
  p.z_noise = c.z_noise;
  p.excitation_noise = c.excitation_noise;
  p.noise_z = c.z_noise.sd;
  p.noise_excitation = c.excitation_noise.sd;
  p.z = zero_phase_lowpass(r.z, p.cutoff_hz, p.fs);
  p.excitation = zero_phase_lowpass(r.excitation, p.cutoff_hz, p.fs);
  p.drive = zero_phase_lowpass(r.excitation, p.drive_cutoff_hz, p.fs);
  detail::differentiate(r.t, p.z, p.v, p.a);
  const auto start = detail::start_state(r.t, r.z, p.band_hz, p.cutoff_hz, p.noise_z, p.fs);
  p.z_start = start[0];
  p.v_start = start[1];
  p.noise_v = p.noise_z * detail::derivative_noise_gain(n, p.cutoff_hz, p.fs, p.dt);
  p.edge = std::min<std::size_t>(n / 4, std::size_t(std::ceil(p.fs / p.cutoff_hz)) + 2);
  double mz = 0;
  for (std::size_t i = 0; i < n; ++i) mz += r.z[i];
  mz /= double(n);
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
