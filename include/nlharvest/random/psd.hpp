// Power spectral densities of a stationary random drive, one-sided and per hertz:
// G(f) in (m/s^2)^2/Hz for a base acceleration (N^2/Hz for a force on the mass), so
// the drive's variance is the integral of G over f >= 0. (A two-sided density per
// rad/s, S(w), is G(f) / (4 pi): the same variance spread over negative frequencies
// and over 2 pi rad/s per Hz.)
//
// Shapes: band-limited white, a Kanai-Tajimi filtered shape (white noise through a
// ground-like filter of frequency f_g and damping ratio zeta_g), a table (a file of
// two columns frequency_Hz, PSD; linear between its points), and the Welch estimate
// of a measured record's excitation (identify/preprocess.hpp).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "../identify/preprocess.hpp"
#include "../identify/record.hpp"
#include "../table.hpp"

namespace nlh {

/// A one-sided PSD G(f) [quantity^2/Hz], zero outside its band [f_min_hz, f_max_hz].
struct Psd {
  std::string description;
  double f_min_hz = 0.0, f_max_hz = 0.0;
  std::function<double(double)> density;   // G(f) inside the band

  double operator()(double f_hz) const {
    return f_hz < f_min_hz || f_hz > f_max_hz || !density ? 0.0 : density(f_hz);
  }
  void validate() const {
    require_nonnegative("psd f_min_hz", f_min_hz);
    require_finite("psd f_max_hz", f_max_hz);
    if (!(f_max_hz > f_min_hz))
      throw InvalidParameter("psd band: f_max_hz " + std::to_string(f_max_hz) + " must exceed f_min_hz " +
                             std::to_string(f_min_hz));
    if (!density) throw InvalidParameter("psd: no density");
  }
};

namespace detail {
inline std::string psd_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}
}  // namespace detail

/// G(f) = G0 on [f_min_hz, f_max_hz].
inline Psd band_limited_white(double G0, double f_min_hz, double f_max_hz) {
  require_positive("psd G0", G0);
  Psd p{"band-limited white G0 = " + detail::psd_text(G0) + " on " + detail::psd_text(f_min_hz) + "-" +
            detail::psd_text(f_max_hz) + " Hz",
        f_min_hz, f_max_hz, [G0](double) { return G0; }};
  p.validate();
  return p;
}

/// Kanai-Tajimi: G0 (1 + 4 zg^2 r^2) / ((1 - r^2)^2 + 4 zg^2 r^2), r = f / f_g, on [f_min_hz, f_max_hz].
inline Psd kanai_tajimi(double G0, double f_g_hz, double zeta_g, double f_min_hz, double f_max_hz) {
  require_positive("psd G0", G0);
  require_positive("kanai-tajimi f_g_hz", f_g_hz);
  require_positive("kanai-tajimi zeta_g", zeta_g);
  Psd p{"Kanai-Tajimi G0 = " + detail::psd_text(G0) + ", f_g = " + detail::psd_text(f_g_hz) +
            " Hz, zeta_g = " + detail::psd_text(zeta_g) + " on " + detail::psd_text(f_min_hz) + "-" +
            detail::psd_text(f_max_hz) + " Hz",
        f_min_hz, f_max_hz, [=](double f) {
          const double r2 = (f / f_g_hz) * (f / f_g_hz), q = 4.0 * zeta_g * zeta_g * r2;
          return G0 * (1.0 + q) / ((1.0 - r2) * (1.0 - r2) + q);
        }};
  p.validate();
  return p;
}

/// A table (f_i, G_i), f increasing, G >= 0, linear in between; errors say `what` and the entry.
inline Psd tabulated_psd(std::vector<double> f, std::vector<double> G, const std::string& what) {
  if (f.size() != G.size() || f.size() < 2)
    throw InvalidParameter(what + ": a PSD table needs at least two (frequency, density) points");
  for (std::size_t i = 0; i < f.size(); ++i)
    if (!std::isfinite(f[i]) || f[i] < 0 || !std::isfinite(G[i]) || G[i] < 0 || (i > 0 && !(f[i] > f[i - 1])))
      throw InvalidParameter(what + ": point " + std::to_string(i + 1) +
                             " must have a frequency >= 0 above the previous one and a finite density >= 0");
  auto table = std::make_shared<const std::pair<std::vector<double>, std::vector<double>>>(std::move(f), std::move(G));
  Psd p{what, table->first.front(), table->first.back(), [table](double x) {
          const auto& [fs, gs] = *table;
          const std::size_t i = std::size_t(std::upper_bound(fs.begin(), fs.end(), x) - fs.begin());
          if (i == 0) return gs.front();
          if (i >= fs.size()) return gs.back();
          const double s = (x - fs[i - 1]) / (fs[i] - fs[i - 1]);
          return gs[i - 1] + s * (gs[i] - gs[i - 1]);
        }};
  p.validate();
  return p;
}

/// A PSD file: a header row naming two columns (frequency [Hz], one-sided PSD), then one row per
/// frequency; '#' lines are comments. Errors name the file, line and column.
inline Psd read_psd_file(const std::string& path) {
  const Table t = read_table(path);
  if (t.names.size() != 2)
    throw input_error(path, t.header_line, 0, "expected two columns (frequency_Hz, PSD), found " +
                                                  std::to_string(t.names.size()));
  double ignored = 0;
  if (detail::parse_number(t.names[0], ',', ignored))
    throw input_error(path, t.header_line, 1, "the first row is numbers; a header row naming the columns "
                                              "(e.g. frequency_Hz,PSD) must come first");
  if (!t.units[0].empty() && t.units[0] != "Hz")
    throw input_error(path, t.header_line, 1, "frequency column is in '" + t.units[0] + "'; expected Hz");
  const auto& f = t.columns[0];
  const auto& G = t.columns[1];
  if (f.size() < 2) throw input_error(path, t.lines.front(), 0, "a PSD table needs at least two rows");
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (f[i] < 0) throw input_error(path, t.lines[i], 1, "frequency " + detail::psd_text(f[i]) + " Hz is negative");
    if (i > 0 && !(f[i] > f[i - 1]))
      throw input_error(path, t.lines[i], 1, "frequency " + detail::psd_text(f[i]) + " Hz does not increase");
    if (G[i] < 0) throw input_error(path, t.lines[i], 2, "PSD " + detail::psd_text(G[i]) + " is negative");
  }
  return tabulated_psd(f, G, "PSD table " + path);
}

/// The Welch estimate (preprocess.hpp's averaged periodogram) of a record's excitation channel
/// (base acceleration or force), as a one-sided PSD: a variance density per bin d_k over the
/// sampling rate fs gives G_k = 2 d_k / fs. The DC and Nyquist bins are left out. Taken directly,
/// not prewhitened: an acceleration or force has no large slow component to leak (a displacement
/// has, which is what prewhitening is for).
inline Psd record_psd(const Record& r) {
  if (r.excitation.size() < 64)
    throw input_error(r.path, 0, 0, "only " + std::to_string(r.excitation.size()) +
                                        " samples; a PSD estimate needs at least 64");
  const double fs = r.sample_rate_hz;
  const Spectrum s = detail::welch(r.excitation, fs, detail::welch_length(r.excitation.size()));
  std::vector<double> f, G;
  for (std::size_t k = 1; k + 1 < s.density.size(); ++k) {
    f.push_back(double(k) * s.df);
    G.push_back(2.0 * s.density[k] / fs);
  }
  return tabulated_psd(f, G, "Welch PSD of " + r.path);
}

}  // namespace nlh
