// Realisations of a stationary random drive by the spectral representation method:
//
//   x(t) = sum_k A_k cos(2 pi f_k t + phi_k),   f_k = k df,   A_k = sqrt(2 G(f_k) df),
//
// over the lines f_k of the PSD's band, df = 1 / T, with phases phi_k independent and
// uniform on [0, 2 pi). Each line carries the variance A_k^2 / 2 = G(f_k) df, so the sum
// holds the PSD's variance; the process is Gaussian in the limit of many lines and periodic
// with T, so one realisation covers one period [0, T]. It is synthesised by one FFT on a
// grid of N = 2^p samples per period (at least `oversampling` per period of the highest
// line) and handed to the integrator as a sampled drive (SampledBaseAcceleration or
// SampledForce of excitation.hpp, linear between samples, Dormand-Prince steps ending on
// them), so the existing integrator takes it unchanged. Linear interpolation filters the
// drive by sinc^2(f / fs), fs the sample rate: the density sags towards the band's top, so a
// response that lives there wants a higher oversampling.
//
// Realisation i of seed s draws its phases from its own generator (seed_seq {s, i}), and
// the phases come from the raw 64-bit output (no library distribution), so a realisation
// is the same whatever the thread count, the order realisations are made in, or the
// standard library.
#pragma once
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <random>
#include <string>
#include <type_traits>
#include <vector>

#include "../excitation.hpp"
#include "psd.hpp"

namespace nlh {

class SpectralRepresentation {
 public:
  static constexpr std::size_t max_samples = std::size_t(1) << 22;

  /// Lines k / period_s of `psd`'s band; `oversampling` samples at least per period of the top line.
  SpectralRepresentation(const Psd& psd, double period_s, double oversampling = 8.0) {
    psd.validate();
    require_positive("period_s", period_s);
    if (!(oversampling >= 2.0)) throw InvalidParameter("oversampling must be >= 2 samples per period of f_max");
    df_ = 1.0 / period_s;
    first_ = std::size_t(std::max(1.0, std::ceil(psd.f_min_hz * period_s - 1e-9)));
    const double last = std::floor(psd.f_max_hz * period_s + 1e-9);
    if (last < double(first_))
      throw InvalidParameter("psd band " + detail::psd_text(psd.f_min_hz) + "-" + detail::psd_text(psd.f_max_hz) +
                             " Hz holds no line k / T for T = " + detail::psd_text(period_s) + " s; lengthen the record");
    const double wanted = std::max(oversampling * last, 2.0 * (last + 1.0));
    if (wanted > double(max_samples))
      throw InvalidParameter("a realisation of the band up to " + detail::psd_text(psd.f_max_hz) + " Hz over " +
                             detail::psd_text(period_s) + " s needs more than " + std::to_string(max_samples) +
                             " samples; shorten the record, lower f_max or the oversampling");
    n_ = 16;
    while (double(n_) < wanted) n_ *= 2;
    for (std::size_t k = first_; double(k) <= last; ++k) {
      const double G = psd(double(k) * df_);
      if (!std::isfinite(G) || G < 0)
        throw InvalidParameter("psd at " + detail::psd_text(double(k) * df_) + " Hz is not a finite density >= 0");
      amplitude_.push_back(std::sqrt(2.0 * G * df_));
    }
  }

  double df() const { return df_; }
  double period() const { return 1.0 / df_; }
  std::size_t samples_per_period() const { return n_; }
  double sample_interval() const { return period() / double(n_); }
  std::size_t line_count() const { return amplitude_.size(); }
  double line_frequency(std::size_t j) const { return double(first_ + j) * df_; }
  double line_amplitude(std::size_t j) const { return amplitude_[j]; }
  /// The variance of every realisation: sum of A_k^2 / 2.
  double variance() const {
    double s = 0.0;
    for (double a : amplitude_) s += 0.5 * a * a;
    return s;
  }

  /// The phases of realisation `index` of `seed`.
  std::vector<double> phases(std::uint64_t seed, std::uint64_t index) const {
    std::seed_seq seq{std::uint32_t(seed), std::uint32_t(seed >> 32), std::uint32_t(index),
                      std::uint32_t(index >> 32), 0x5ec7a1u};
    std::mt19937_64 engine(seq);
    std::vector<double> phi(amplitude_.size());
    for (double& p : phi) p = 2.0 * pi * double(engine() >> 11) * 0x1.0p-53;
    return phi;
  }

  /// Realisation `index` of `seed` sampled over one period, t = 0 .. T (N + 1 samples).
  SampledSignal realise(std::uint64_t seed, std::uint64_t index, const std::string& what = "random drive") const {
    const std::vector<double> phi = phases(seed, index);
    // x_n = Re sum_k A_k e^{-i phi_k} e^{-2 pi i k n / N} = sum_k A_k cos(2 pi k n / N + phi_k)
    std::vector<std::complex<double>> c(n_, 0.0);
    for (std::size_t j = 0; j < amplitude_.size(); ++j) c[first_ + j] = std::polar(amplitude_[j], -phi[j]);
    detail::fft(c);
    std::vector<double> t(n_ + 1), x(n_ + 1);
    for (std::size_t i = 0; i < n_; ++i) t[i] = double(i) * sample_interval(), x[i] = c[i].real();
    t[n_] = period(), x[n_] = x[0];
    return SampledSignal(std::move(t), std::move(x), what);
  }

 private:
  double df_ = 1.0;
  std::size_t first_ = 1, n_ = 16;
  std::vector<double> amplitude_;
};

namespace detail {
/// The sampled drives a random realisation fills, and the gain from the drive's quantity to
/// the force on the mass (base acceleration: -m; force: 1) whose square scales the PSD.
template <class E> struct random_drive_of;
template <> struct random_drive_of<SampledBaseAcceleration> {
  static void set(SampledBaseAcceleration& e, SampledSignal s) { e.a = std::move(s); }
  static double gain(double m) { return m; }
};
template <> struct random_drive_of<SampledForce> {
  static void set(SampledForce& e, SampledSignal s) { e.force = std::move(s); }
  static double gain(double) { return 1.0; }
};
}  // namespace detail

/// |force on the mass per unit drive|: m for a base acceleration, 1 for a force.
template <class Osc>
double random_drive_gain(const Osc& osc) {
  return detail::random_drive_of<typename Osc::excitation_type>::gain(osc.m);
}

}  // namespace nlh
