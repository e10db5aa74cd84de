// The restoring-force surface of the residual (Masri and Caughey, 1979): the
// equation-error force residual e = drive - M z'' - sum f(z, z') (on the same
// filtered motion and samples the equation error uses; the model's forces are
// low-passed along each record like the measured drive and z'', see
// ResidualSurfaceOptions::filter_law_forces) binned over the phase plane
// (z, z'), the grid reflected about the middle of the travel and z' = 0 to
// split it into four symmetry parts (odd/even in z x odd/even in z').
// First the model's own parameters (M, the active laws' amplitudes) are
// re-fitted on the surface: a fit elsewhere leaves parameter offsets that no
// new law should be credited with. What is left is read before any candidate
// is fitted: which part dominates and beyond the noise (cell-mean standard
// errors), how it grows (a power law of z or z' with the own laws free), what
// share of it each other law of the model explains (linear least squares of
// its amplitudes on the surface, a single shape parameter scanned over a
// data-scaled grid), and where the residual lives (velocity reversals,
// displacement extremes, large amplitude, one direction of motion). Laws with
// internal states (friction with memory) are not functions of (z, z'): their
// force is integrated along each record's motion (IdentifiedModel::law_force_along)
// and binned like the residual. Memory the model lacks shows as scatter inside
// the cells that the travel since the last velocity reversal explains, with the
// sign passive hysteresis gives it: at the same (z, z') the force is larger the
// farther the mass has travelled since it reversed (each branch of a hysteresis
// loop rises along the motion). A filter, a delay or a frequency-dependent
// estimation error makes the residual lag instead, with the opposite sign, and
// on stepped sines travel and frequency go together in every cell: an unsigned
// share mistakes those for memory. describe() says it in one sentence.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dataset.hpp"
#include "equation_error.hpp"
#include "model.hpp"
#include "output_error.hpp"

namespace nlh {

/// True for a law with internal states (friction with memory), also when wrapped in Switchable:
/// not a function of (z, z'), so the surface integrates it along the records.
template <class L>
inline constexpr bool has_internal_state_v = has_states_v<std::decay_t<L>>;

// ---- the symmetry parts ----
enum SymmetryPart : int { odd_z_odd_v = 0, odd_z_even_v = 1, even_z_odd_v = 2, even_z_even_v = 3 };
constexpr int symmetry_part_count = 4;
inline bool part_odd_in_z(int part) { return part == odd_z_odd_v || part == odd_z_even_v; }
inline bool part_odd_in_v(int part) { return part == odd_z_odd_v || part == even_z_odd_v; }
/// Column and key name, e.g. "odd_z_even_v".
inline std::string symmetry_part_key(int part) {
  return std::string(part_odd_in_z(part) ? "odd" : "even") + "_z_" + (part_odd_in_v(part) ? "odd" : "even") + "_v";
}
/// In words, with what the symmetry means physically: a force odd in z' does work over a cycle.
inline std::string symmetry_part_words(int part) {
  static const char* what[symmetry_part_count] = {"a cross term of z and z'", "stiffness-like", "damping-like",
                                                  "one-sided: the same push in both directions of motion"};
  return std::string(part_odd_in_z(part) ? "odd" : "even") + " in z and " + (part_odd_in_v(part) ? "odd" : "even") +
         " in z' (" + what[part] + ")";
}

struct ResidualSurfaceOptions {
  std::size_t max_bins = 16;       // per axis, even: no cell straddles z' = 0 or the middle of the travel
  std::size_t min_count = 8;       // samples for a cell to be filled (fewer: the cell is empty)
  double span_quantile = 0.995;    // the grid spans this quantile of |z - centre| and of |z'|: robust to outliers
  double significance = 3.0;       // energy / expected noise energy above this: beyond the noise
  double dominant_share = 0.5;     // a part holding this share of the surface energy dominates
  double propose_share = 0.3;      // a law explaining this share of the surface is proposed
  double concentration = 2.0;      // a location holding this multiple of its sample share is named
  double memory_share = 0.025;     // travel since the last reversal explaining this share of the scatter, with
                                   // the sign of passive hysteresis (twice what chance gives, and
                                   // memory_over_lag times what it explains with the opposite sign): memory
  // A softening spring's stepped-sine residual leans to the hysteresis sign a little, a Bouc-Wen
  // law's on the same excitation more: this ratio lies between the two.
  double memory_over_lag = 1.7;
  // Low-pass the model's forces along the record with the filter that made z'' and the drive, as
  // the measured forces were: otherwise a set-valued law's jump, which the filtered drive shows
  // smeared over the filter's width, leaves its own shape in the surface at every reversal.
  bool filter_law_forces = true;
  // Fits of laws to the surface weigh each cell by its samples, so a share is a share of the
  // residual's energy (as the equation error counts it); false: every cell alike (the phase plane
  // uniformly, rare large-amplitude cells as much as the crowded ones). The symmetry parts always
  // weigh cells alike: only then are the four parts orthogonal.
  bool count_weighted_fits = true;
};

struct SurfaceCell {
  double z_m = 0, v_m_s = 0;       // cell centre
  std::size_t count = 0;           // samples in the cell
  double F_N = std::numeric_limits<double>::quiet_NaN();    // mean residual; NaN when too few samples
  double se_N = std::numeric_limits<double>::quiet_NaN();   // its standard error
  double missing_N = std::numeric_limits<double>::quiet_NaN();   // what is left after re-fitting the model's own laws
  // symmetry parts of missing_N (NaN unless the cell and its three reflections are filled)
  double part_N[symmetry_part_count] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN(),
                                        std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
};

struct SurfaceCandidate {
  std::string law;
  double share = 0;                            // of what re-adjusting the model's own laws leaves of the surface energy
  std::map<std::string, double> parameters;    // least-squares amplitudes and the shape values used ("law.param")
};

/// |part| ~ |axis|^exponent (with the model's own laws free).
struct SurfaceGrowth {
  char axis = 'v';                                                  // 'z' or 'v' (z')
  double exponent = std::numeric_limits<double>::quiet_NaN();
  double explained = std::numeric_limits<double>::quiet_NaN();      // of what the own laws leave of the part
};

struct ResidualSurface {
  std::string note;                 // why it was not computed (empty when it was)
  std::size_t bins_z = 0, bins_v = 0;
  double z_center_m = 0, z_span_m = 0, v_span_m_s = 0;   // grid: z_center +- z_span, +- v_span
  std::vector<SurfaceCell> cells;                       // index iz * bins_v + iv
  std::size_t samples = 0, samples_outside = 0, cells_filled = 0;
  double residual_rms_N = 0;        // over the samples inside the grid
  double surface_rms_N = 0;         // rms of the filled cells' means
  double missing_rms_N = 0;         // rms of what the model's own laws, re-fitted on the surface, leave of it
  double noise_rms_N = 0;           // rms of the cell means' standard errors
  double noise_inflation = 1;       // their variance factor for residuals correlated in time (the filter's)
  double signal_to_noise = 0;       // missing energy / noise energy (about 1: what is missing is noise)
  double function_share = 0;        // share of the residual energy that is a function of (z, z')
  double part_share[symmetry_part_count] = {0, 0, 0, 0};          // of the reflected missing surface's energy
  double part_signal_to_noise[symmetry_part_count] = {0, 0, 0, 0};
  int largest = -1;                 // part with the largest share
  bool dominates = false;           // it holds dominant_share and is beyond the noise
  bool beyond_noise = false;        // the surface is
  SurfaceGrowth growth;             // of the largest part
  double own_laws_share = 0;        // of the surface, explained by re-fitting M and the model's active laws on it
  std::vector<SurfaceCandidate> candidates;   // inactive laws, largest share first
  // where the residual lives: its energy share over its sample share (1 = uniform)
  double reversal_concentration = 0;          // |z'| < 0.1 v_span
  double extreme_concentration = 0;           // |z - centre| > 0.8 z_span
  double outer_concentration = 0;             // outside radius 0.7 of the normalised phase plane (large amplitude)
  double forward_energy_share = 0.5, forward_sample_share = 0.5;   // while z' > 0
  double history_share = 0;         // of the scatter inside cells (slope across the cell removed), explained by
                                    // the travel since the last reversal, whatever its sign
  double hysteresis_share = 0;      // ... by cells where the residual grows with the travel (passive hysteresis)
  double lag_share = 0;             // ... by cells where it falls with the travel (a lag: filter, delay)
  double history_chance = 0;        // what a share is by chance (one more regressor on the independent residuals)
  ResidualSurfaceOptions options;
};

namespace detail {
inline double sample_quantile(std::vector<double> x, double q) {
  if (x.empty()) return 0.0;
  const std::size_t k = std::size_t(q * double(x.size() - 1));
  std::nth_element(x.begin(), x.begin() + long(k), x.end());
  return x[k];
}

/// Sample-level inputs of the surface: residual, normalised coordinates and cell of every sample.
struct SurfaceSamples {
  const DataSet* d = nullptr;
  const EquationErrorData* data = nullptr;
  bool filter = true;
  std::vector<double> e, u, w, travel;   // residual N; (z - centre)/span, z'/span; z - z at the last reversal
  std::vector<int> cell;                 // -1: outside the grid or not finite

  /// A force along each whole record (series(t, z, z') gives it at every sample of the record's
  /// filtered motion: a law with internal states needs the history), low-passed like the measured
  /// signals when `filter` is set, at every sample; 0 outside the grid.
  template <class S> std::vector<double> values_along(S&& series_of) const {
    std::vector<double> out(data->samples.size(), 0.0), series;
    std::size_t current = std::size_t(-1);
    for (std::size_t i = 0; i < out.size(); ++i) {
      const auto& q = data->samples[i];
      if (cell[i] < 0) continue;
      if (q.record != current) {
        const PreparedRecord& p = d->prepared.at(q.record);
        series = series_of(d->records.at(q.record).t, p.z, p.v);
        if (filter) series = zero_phase_lowpass(series, p.cutoff_hz, p.fs);
        current = q.record;
      }
      out[i] = series.at(q.index);
    }
    return out;
  }
  /// f(z, z') at every sample, evaluated along each whole record and low-passed like the measured
  /// signals when `filter` is set; 0 outside the grid.
  template <class F> std::vector<double> law_values(F&& f) const {
    if (filter)
      return values_along([&](const std::vector<double>&, const std::vector<double>& z, const std::vector<double>& v) {
        std::vector<double> series(z.size());
        for (std::size_t k = 0; k < z.size(); ++k) series[k] = f(z[k], v[k]);
        return series;
      });
    std::vector<double> out(data->samples.size(), 0.0);
    for (std::size_t i = 0; i < out.size(); ++i)
      if (cell[i] >= 0) out[i] = f(data->samples[i].z, data->samples[i].v);
    return out;
  }
};

/// z - z at the last sign change of the filtered velocity, for every sample of the records used.
inline std::vector<double> travel_since_reversal(const DataSet& d, const EquationErrorData& data) {
  std::map<std::size_t, std::vector<double>> per_record;
  for (const auto& s : data.samples) {
    if (per_record.count(s.record)) continue;
    const PreparedRecord& p = d.prepared.at(s.record);
    std::vector<double> t(p.z.size(), 0.0);
    double z_rev = p.z.empty() ? 0.0 : p.z.front();
    for (std::size_t i = 0; i < p.z.size(); ++i) {
      if (i > 0 && (p.v[i] > 0) != (p.v[i - 1] > 0)) z_rev = p.z[i];
      t[i] = p.z[i] - z_rev;
    }
    per_record[s.record] = std::move(t);
  }
  std::vector<double> out;
  out.reserve(data.samples.size());
  for (const auto& s : data.samples) out.push_back(per_record[s.record].at(s.index));
  return out;
}

/// Sets the grid (centre, spans, bins) and bins every sample.
template <class Model>
SurfaceSamples bin_samples(const Model& model, const DataSet& d, const EquationErrorData& data, ResidualSurface& out) {
  const ResidualSurfaceOptions& o = out.options;
  SurfaceSamples s;
  s.d = &d;
  s.data = &data;
  s.filter = o.filter_law_forces;
  std::vector<double> z, av;
  for (const auto& x : data.samples) z.push_back(x.z), av.push_back(std::abs(x.v));
  const double lo = sample_quantile(z, 1 - o.span_quantile), hi = sample_quantile(z, o.span_quantile);
  out.z_center_m = 0.5 * (lo + hi);
  out.z_span_m = std::max(0.5 * (hi - lo), 1e-300);
  out.v_span_m_s = std::max(sample_quantile(av, o.span_quantile), 1e-300);
  // as many cells as keep about 4 x min_count samples in each of a filled quarter of the grid
  const double per_axis = std::sqrt(double(data.samples.size()) / (4.0 * double(o.min_count)));
  const std::size_t bins = std::min(o.max_bins, std::max<std::size_t>(2, 2 * std::size_t(per_axis / 2)));
  out.bins_z = out.bins_v = bins;
  s.travel = travel_since_reversal(d, data);
  for (std::size_t i = 0; i < data.samples.size(); ++i) {
    const double u = (data.samples[i].z - out.z_center_m) / out.z_span_m, w = data.samples[i].v / out.v_span_m_s;
    s.u.push_back(u);
    s.w.push_back(w);
    const auto index = [&](double x) { return std::min(bins - 1, std::size_t((x + 1) / 2 * double(bins))); };
    s.cell.push_back(std::abs(u) <= 1 && std::abs(w) <= 1 ? int(index(u) * bins + index(w)) : -1);
  }
  const std::vector<double> f = s.values_along([&](const std::vector<double>& t, const std::vector<double>& z,
                                                   const std::vector<double>& v) { return model.total_force_along(t, z, v); });
  for (std::size_t i = 0; i < data.samples.size(); ++i) {
    const auto& q = data.samples[i];
    s.e.push_back(q.drive - model.M * q.a - f[i]);
    if (!std::isfinite(s.e.back())) s.cell[i] = -1;   // a model that fails somewhere: left out, counted
    if (s.cell[i] < 0) ++out.samples_outside;
  }
  out.samples = data.samples.size();
  return s;
}

/// Cell means, counts and standard errors; fills out.cells.
inline void fill_cells(const SurfaceSamples& s, ResidualSurface& out) {
  const std::size_t nb = out.bins_z, nc = nb * out.bins_v;
  out.cells.assign(nc, SurfaceCell{});
  std::vector<double> sum(nc, 0.0), sum2(nc, 0.0);
  for (std::size_t i = 0; i < s.e.size(); ++i) {
    if (s.cell[i] < 0) continue;
    const std::size_t c = std::size_t(s.cell[i]);
    ++out.cells[c].count;
    sum[c] += s.e[i];
    sum2[c] += s.e[i] * s.e[i];
  }
  for (std::size_t c = 0; c < nc; ++c) {
    SurfaceCell& cell = out.cells[c];
    cell.z_m = out.z_center_m + out.z_span_m * ((double(c / out.bins_v) + 0.5) * 2.0 / double(nb) - 1.0);
    cell.v_m_s = out.v_span_m_s * ((double(c % out.bins_v) + 0.5) * 2.0 / double(out.bins_v) - 1.0);
    if (cell.count < std::max<std::size_t>(2, out.options.min_count)) continue;
    const double n = double(cell.count), mean = sum[c] / n;
    const double var = std::max(0.0, (sum2[c] - n * mean * mean) / (n - 1));
    cell.F_N = mean;
    cell.se_N = std::sqrt(var / n);
    ++out.cells_filled;
  }
  // the filter correlates neighbouring samples: a cell mean averages fewer independent ones
  Eigen::VectorXd deviation = Eigen::VectorXd::Zero(Eigen::Index(s.e.size()));
  std::vector<std::size_t> offsets{0};
  for (std::size_t i = 0; i < s.e.size(); ++i) {
    if (i > 0 && s.data->samples[i].record != s.data->samples[i - 1].record) offsets.push_back(i);
    if (s.cell[i] >= 0 && std::isfinite(out.cells[std::size_t(s.cell[i])].F_N))
      deviation[Eigen::Index(i)] = s.e[i] - out.cells[std::size_t(s.cell[i])].F_N;
  }
  offsets.push_back(s.e.size());
  out.noise_inflation = std::max(1.0, autocorrelation_inflation(deviation, offsets));
  for (SurfaceCell& cell : out.cells) cell.se_N *= std::sqrt(out.noise_inflation);
}

/// Means over each filled cell of a per-sample quantity (NaN for empty cells).
inline std::vector<double> cell_means(const SurfaceSamples& s, const ResidualSurface& out, const std::vector<double>& x) {
  std::vector<double> sum(out.cells.size(), 0.0), mean(out.cells.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < x.size(); ++i)
    if (s.cell[i] >= 0) sum[std::size_t(s.cell[i])] += x[i];
  for (std::size_t c = 0; c < out.cells.size(); ++c)
    if (std::isfinite(out.cells[c].F_N)) mean[c] = sum[c] / double(out.cells[c].count);
  return mean;
}

/// The symmetry part `part` of a grid function (NaN unless the cell and its three reflections are finite).
inline std::vector<double> symmetry_part(const std::vector<double>& f, std::size_t bins_z, std::size_t bins_v, int part) {
  std::vector<double> out(f.size(), std::numeric_limits<double>::quiet_NaN());
  const double sz = part_odd_in_z(part) ? -1.0 : 1.0, sv = part_odd_in_v(part) ? -1.0 : 1.0;
  for (std::size_t iz = 0; iz < bins_z; ++iz)
    for (std::size_t iv = 0; iv < bins_v; ++iv) {
      const std::size_t rz = bins_z - 1 - iz, rv = bins_v - 1 - iv;
      const double a = f[iz * bins_v + iv], b = f[rz * bins_v + iv], c = f[iz * bins_v + rv], d = f[rz * bins_v + rv];
      out[iz * bins_v + iv] = 0.25 * (a + sz * b + sv * c + sz * sv * d);   // NaN propagates
    }
  return out;
}

/// Weight of each cell in the fits of laws to the surface (see ResidualSurfaceOptions::count_weighted_fits).
inline std::vector<double> fit_weights(const ResidualSurface& out) {
  std::vector<double> w;
  for (const SurfaceCell& c : out.cells) w.push_back(out.options.count_weighted_fits ? double(c.count) : 1.0);
  return w;
}

/// Share of the weighted energy of y (over the cells where y is finite) explained by weighted
/// least squares on the columns.
inline double explained_share(const std::vector<double>& y, const std::vector<std::vector<double>>& columns,
                              const std::vector<double>& weights, Eigen::VectorXd* coefficients = nullptr) {
  std::vector<std::size_t> rows;
  for (std::size_t c = 0; c < y.size(); ++c) {
    bool ok = std::isfinite(y[c]);
    for (const auto& col : columns) ok = ok && std::isfinite(col[c]);
    if (ok) rows.push_back(c);
  }
  Eigen::VectorXd b(Eigen::Index(rows.size()));
  Eigen::MatrixXd A(Eigen::Index(rows.size()), Eigen::Index(columns.size()));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const double sw = std::sqrt(weights[rows[r]]);
    b[Eigen::Index(r)] = sw * y[rows[r]];
    for (std::size_t k = 0; k < columns.size(); ++k) A(Eigen::Index(r), Eigen::Index(k)) = sw * columns[k][rows[r]];
  }
  const double total = b.squaredNorm();
  if (!(total > 0)) return 0.0;
  if (columns.empty()) return 0.0;
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  if (coefficients) *coefficients = x;
  return std::clamp(1.0 - (b - A * x).squaredNorm() / total, 0.0, 1.0);
}

/// The surface (cell means) of each amplitude parameter's force d f / d p of one law, at the
/// law's current shape parameters. Amplitudes enter linearly, so f(p = 1) - f(p = 0) is exact
/// (for LuGre, whose bristle equation depends on the ratio of its levels, it is the force of that
/// level alone).
struct LawColumns {
  std::vector<std::string> names;
  std::vector<Bound> bounds;
  std::vector<std::vector<double>> cells;
};
template <class Model>
LawColumns amplitude_columns(Model model, std::size_t law, const EquationErrorData& data, const SurfaceSamples& s,
                             const ResidualSurface& out) {
  const auto info = model.parameters();
  model.set_active(law, true);
  auto p = model.values();
  std::vector<std::size_t> amplitudes;
  for (std::size_t j = 0; j < info.size(); ++j)
    if (info[j].law == int(law) && !info[j].shape) amplitudes.push_back(j), p[j] = 0.0;
  Model zero = model;
  zero.set_values(p);
  LawColumns cols;
  (void)data;
  for (std::size_t j : amplitudes) {
    auto pj = p;
    pj[j] = 1.0;
    Model unit = model;
    unit.set_values(pj);
    std::vector<double> x;
    if (Model::has_states(law)) {
      x = s.values_along([&](const std::vector<double>& t, const std::vector<double>& z, const std::vector<double>& v) {
        std::vector<double> f = unit.law_force_along(law, t, z, v);
        const std::vector<double> f0 = zero.law_force_along(law, t, z, v);
        for (std::size_t k = 0; k < f.size(); ++k) f[k] -= f0[k];
        return f;
      });
    } else {
      x = s.law_values([&](double z, double v) { return unit.law_force(law, z, v) - zero.law_force(law, z, v); });
    }
    cols.names.push_back(info[j].name);
    cols.bounds.push_back(info[j].bound);
    cols.cells.push_back(cell_means(s, out, x));
  }
  return cols;
}

/// Energy and noise of the missing surface, and the shares of its four symmetry parts.
inline void surface_energy(ResidualSurface& out) {
  std::vector<double> F;
  double raw = 0, energy = 0, noise = 0;
  for (const SurfaceCell& c : out.cells) {
    F.push_back(c.missing_N);
    if (std::isfinite(c.F_N)) raw += c.F_N * c.F_N, energy += c.missing_N * c.missing_N, noise += c.se_N * c.se_N;
  }
  const double filled = double(std::max<std::size_t>(1, out.cells_filled));
  out.surface_rms_N = std::sqrt(raw / filled);
  out.missing_rms_N = std::sqrt(energy / filled);
  out.noise_rms_N = std::sqrt(noise / filled);
  out.signal_to_noise = noise > 0 ? energy / noise : (energy > 0 ? std::numeric_limits<double>::infinity() : 0.0);
  out.beyond_noise = out.signal_to_noise > out.options.significance;
  double total = 0, part_noise = 0, part_energy[symmetry_part_count] = {0, 0, 0, 0};
  for (int k = 0; k < symmetry_part_count; ++k) {
    const std::vector<double> P = symmetry_part(F, out.bins_z, out.bins_v, k);
    for (std::size_t c = 0; c < P.size(); ++c) {
      out.cells[c].part_N[k] = P[c];
      if (!std::isfinite(P[c])) continue;
      part_energy[k] += P[c] * P[c];
      if (k == 0) total += F[c] * F[c], part_noise += 0.25 * out.cells[c].se_N * out.cells[c].se_N;
    }
  }
  // the parts are orthogonal: their energies add up to the reflected surface's
  for (int k = 0; k < symmetry_part_count; ++k) {
    out.part_share[k] = total > 0 ? part_energy[k] / total : 0.0;
    out.part_signal_to_noise[k] = part_noise > 0 ? part_energy[k] / part_noise : 0.0;
    if (out.largest < 0 || out.part_share[k] > out.part_share[out.largest]) out.largest = k;
  }
  out.dominates = total > 0 && out.part_share[out.largest] >= out.options.dominant_share &&
                  out.part_signal_to_noise[out.largest] > out.options.significance;
}

/// Where the residual lives (energy share / sample share) and how much of it is a function of (z, z').
inline void locate(const SurfaceSamples& s, ResidualSurface& out) {
  double E = 0, n = 0, Er = 0, nr = 0, Ex = 0, nx = 0, Eo = 0, no = 0, Ef = 0, nf = 0;
  for (std::size_t i = 0; i < s.e.size(); ++i) {
    if (s.cell[i] < 0) continue;
    const double e2 = s.e[i] * s.e[i];
    E += e2, n += 1;
    if (std::abs(s.w[i]) < 0.1) Er += e2, nr += 1;
    if (std::abs(s.u[i]) > 0.8) Ex += e2, nx += 1;
    if (s.u[i] * s.u[i] + s.w[i] * s.w[i] > 0.49) Eo += e2, no += 1;
    if (s.w[i] > 0) Ef += e2, nf += 1;
  }
  auto ratio = [&](double Ea, double na) { return E > 0 && na > 0 ? (Ea / E) / (na / n) : 0.0; };
  out.reversal_concentration = ratio(Er, nr);
  out.extreme_concentration = ratio(Ex, nx);
  out.outer_concentration = ratio(Eo, no);
  out.forward_energy_share = E > 0 ? Ef / E : 0.5;
  out.forward_sample_share = n > 0 ? nf / n : 0.5;
  out.residual_rms_N = n > 0 ? std::sqrt(E / n) : 0.0;
}

/// The independent residuals in each cell: the samples of one pass through a cell share the noise
/// of the filtered signals over the filter's correlation length (half a period of the cutoff), so
/// a pass of n samples counts min(n, 1 + n / length). Counting every sample would make chance
/// look small where the travel, constant through a pass and different in the next, meets the
/// noise, also constant through a pass: on a record sampled far above its cutoff.
inline std::vector<double> independent_samples(const SurfaceSamples& s, const std::vector<char>& skip, std::size_t cells) {
  std::vector<double> n(cells, 0.0);
  const auto& q = s.data->samples;
  std::size_t run = 0;
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (s.cell[i] < 0 || skip[i]) continue;
    ++run;
    const bool next_continues = i + 1 < q.size() && s.cell[i + 1] == s.cell[i] && !skip[i + 1] &&
                                q[i + 1].record == q[i].record && q[i + 1].index == q[i].index + 1;
    if (next_continues) continue;
    const PreparedRecord& p = s.d->prepared.at(q[i].record);
    const double length = p.cutoff_hz > 0 ? std::max(1.0, 0.5 * p.fs / p.cutoff_hz) : 1.0;
    n[std::size_t(s.cell[i])] += std::min(double(run), 1.0 + double(run) / length);
    run = 0;
  }
  return n;
}

/// Samples in free motion: the record's filtered drive within four times its filtered noise over
/// four correlation lengths of the filter either side (a free decay, the decay after an impulse; a
/// driven record's drive crosses zero too briefly to count). A closed loop's controller always drives.
inline std::vector<char> free_motion(const SurfaceSamples& s) {
  std::vector<char> out(s.data->samples.size(), 0);
  std::map<std::size_t, std::vector<char>> per_record;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t record = s.data->samples[i].record;
    auto it = per_record.find(record);
    if (it == per_record.end()) {
      const PreparedRecord& p = s.d->prepared.at(record);
      const RecordDrive::Kind kind = s.d->drive_of.at(record).kind;
      std::vector<char> free(p.excitation.size(), kind == RecordDrive::none);
      if (kind == RecordDrive::base_acceleration || kind == RecordDrive::force) {
        const double length = p.cutoff_hz > 0 ? std::max(1.0, 0.5 * p.fs / p.cutoff_hz) : 1.0;
        const double level = 4 * p.noise_excitation * std::sqrt(std::min(1.0, 2 * p.cutoff_hz / p.fs));
        const long half = long(std::ceil(4 * length)), n = long(p.excitation.size());
        long last_loud = -2 * half - 1;   // latest sample above the level, scanning forward
        std::vector<long> next_loud(std::size_t(n), 2 * n + 2 * half);
        for (long k = n - 1, next = 2 * n + 2 * half; k >= 0; --k) {
          if (std::abs(p.excitation[std::size_t(k)]) > level) next = k;
          next_loud[std::size_t(k)] = next;
        }
        for (long k = 0; k < n; ++k) {
          if (std::abs(p.excitation[std::size_t(k)]) > level) last_loud = k;
          free[std::size_t(k)] = k - last_loud > half && next_loud[std::size_t(k)] - k > half;
        }
      }
      it = per_record.emplace(record, std::move(free)).first;
    }
    out[i] = it->second.at(s.data->samples[i].index);
  }
  return out;
}

/// Scatter inside the cells: the share of the residual that is a function of (z, z'), and the
/// share of what scatters that the travel since the last velocity reversal explains beyond the
/// surface's own slope across the cell, a mass error and `shape`, the force of the missing
/// memoryless law the candidates found (empty: none), whose curvature inside a cell the travel
/// would otherwise take. Samples in free motion are left out of that share: there the state
/// alone fixes what comes before it, the travel with it, so the travel is a function of (z, z')
/// and any residual that curves inside a cell would read as memory.
inline void memory(const SurfaceSamples& s, const std::vector<double>& shape, ResidualSurface& out) {
  constexpr int N = 7, TRAVEL = 5, E = 6;   // [1, u, w, z'', shape, travel, e]
  using Mat = Eigen::Matrix<double, N, N>;
  std::vector<Mat> moments(out.cells.size(), Mat::Zero());
  const std::vector<char> free = free_motion(s);
  const std::vector<double> independent = independent_samples(s, free, out.cells.size());
  for (std::size_t i = 0; i < s.e.size(); ++i) {
    if (s.cell[i] < 0 || free[i] || !std::isfinite(out.cells[std::size_t(s.cell[i])].F_N)) continue;
    Eigen::Matrix<double, N, 1> x;
    x << 1.0, s.u[i], s.w[i], s.data->samples[i].a, shape.empty() ? 0.0 : shape[i], s.travel[i], s.e[i];
    moments[std::size_t(s.cell[i])] += x * x.transpose();
  }
  // e regressed on the first k regressors, in one cell: the residual sum of squares and the coefficients
  const auto fit = [](const Mat& m, int k, Eigen::VectorXd* x = nullptr) {
    const Eigen::MatrixXd A = m.topLeftCorner(k, k);
    const Eigen::VectorXd b = m.block(0, E, k, 1);
    const Eigen::VectorXd c = A.completeOrthogonalDecomposition().solve(b);
    if (x) *x = c;
    return std::max(0.0, m(E, E) - b.dot(c));
  };
  double all = 0, scatter = 0, known = 0, rising = 0, falling = 0, chance = 0;
  for (std::size_t c = 0; c < moments.size(); ++c) {
    const Mat& m = moments[c];
    if (m(0, 0) < 2 * N) continue;
    all += m(E, E);
    scatter += fit(m, 1);
    const double before = fit(m, TRAVEL);
    Eigen::VectorXd x;
    const double explained = std::max(0.0, before - fit(m, TRAVEL + 1, &x));
    known += before;
    (x[TRAVEL] > 0 ? rising : falling) += explained;
    // one more regressor on n independent residuals explains 1 / (n - regressors) of them by chance
    chance += before / std::max(1.0, independent[c] - TRAVEL);
  }
  const auto share = [&](double part) { return known > 0 ? std::clamp(part / known, 0.0, 1.0) : 0.0; };
  out.function_share = all > 0 ? std::clamp(1.0 - scatter / all, 0.0, 1.0) : 0.0;
  out.history_share = share(rising + falling);
  out.hysteresis_share = share(rising);
  out.lag_share = share(falling);
  out.history_chance = share(chance);
}

/// The force at every sample of the memoryless candidate that explains most of the surface, at the
/// amplitudes and shape it was fitted with there; empty when no memoryless law is a candidate.
template <class Model>
std::vector<double> best_memoryless_force(Model model, const SurfaceSamples& s, const ResidualSurface& out) {
  for (const SurfaceCandidate& c : out.candidates) {
    const int law = Model::law_index(c.law);
    if (law < 0 || Model::has_states(std::size_t(law)) || !(c.share > 0)) continue;
    model.set_active(std::size_t(law), true);
    for (const auto& p : model.parameters())
      if (p.law == law && !p.shape) model.set_value(p.name, 0.0);
    for (const auto& [name, value] : c.parameters) model.set_value(name, value);
    Model zero = model;
    for (const auto& p : model.parameters())
      if (p.law == law && !p.shape) zero.set_value(p.name, 0.0);
    const Model& fitted = model;
    return s.law_values([&](double z, double v) {
      return fitted.law_force(std::size_t(law), z, v) - zero.law_force(std::size_t(law), z, v);
    });
  }
  return {};
}

/// Share of what the model's own laws leave of the surface that a candidate explains, its amplitudes
/// bounded as the law bounds them (an amplitude fitted below its bound is removed and the rest refitted).
inline double candidate_share(const std::vector<double>& F, const std::vector<std::vector<double>>& own, double own_share,
                              const std::vector<double>& weights, LawColumns cand, std::map<std::string, double>& amplitudes) {
  // an amplitude whose surface an own law already has (cosine > 0.995, as the loop pins them) is left at 0
  for (std::size_t k = cand.cells.size(); k-- > 0;) {
    if (explained_share(cand.cells[k], own, weights) <= 0.995 * 0.995) continue;
    amplitudes[cand.names[k]] = 0.0;
    cand.cells.erase(cand.cells.begin() + long(k));
    cand.names.erase(cand.names.begin() + long(k));
    cand.bounds.erase(cand.bounds.begin() + long(k));
  }
  while (!cand.cells.empty()) {
    std::vector<std::vector<double>> cols = own;
    cols.insert(cols.end(), cand.cells.begin(), cand.cells.end());
    Eigen::VectorXd x;
    const double share = explained_share(F, cols, weights, &x);
    int worst = -1;
    for (std::size_t k = 0; k < cand.cells.size(); ++k) {
      const double value = x.size() ? x[Eigen::Index(own.size() + k)] : 0.0;
      if (cand.bounds[k] != Bound::any && value < 0 && (worst < 0 || value < x[Eigen::Index(own.size()) + worst]))
        worst = int(k);
    }
    if (worst < 0) {
      for (std::size_t k = 0; k < cand.cells.size(); ++k)
        amplitudes[cand.names[k]] = x.size() ? x[Eigen::Index(own.size() + k)] : 0.0;
      return own_share < 1 ? std::max(0.0, share - own_share) / (1 - own_share) : 0.0;
    }
    amplitudes[cand.names[std::size_t(worst)]] = 0.0;
    cand.cells.erase(cand.cells.begin() + worst);
    cand.names.erase(cand.names.begin() + worst);
    cand.bounds.erase(cand.bounds.begin() + worst);
  }
  return 0.0;
}

/// The power law |part| ~ |z|^p or |z'|^p (with the part's own sign pattern) that, together with
/// the model's own laws, explains most of the largest part; p on a 0.1 grid in [0, 6], refined to 0.02.
inline SurfaceGrowth fit_growth(const SurfaceSamples& s, const ResidualSurface& out, int part,
                                const std::vector<std::vector<double>>& own) {
  std::vector<double> F;
  for (const SurfaceCell& c : out.cells) F.push_back(c.missing_N);
  const std::vector<double> P = symmetry_part(F, out.bins_z, out.bins_v, part);
  std::vector<std::vector<double>> cols;
  for (const auto& col : own) cols.push_back(symmetry_part(col, out.bins_z, out.bins_v, part));
  const std::vector<double> weights = fit_weights(out);
  const double own_share = explained_share(P, cols, weights);
  cols.emplace_back();
  auto share_at = [&](char axis, double p) {
    const auto x = s.law_values([&](double z, double v) {
      const double u = (z - out.z_center_m) / out.z_span_m, w = v / out.v_span_m_s;
      const double sign = (part_odd_in_z(part) && u < 0 ? -1.0 : 1.0) * (part_odd_in_v(part) && w < 0 ? -1.0 : 1.0);
      return sign * (p == 0 ? 1.0 : std::pow(std::abs(axis == 'z' ? u : w), p));
    });
    cols.back() = symmetry_part(cell_means(s, out, x), out.bins_z, out.bins_v, part);
    return own_share < 1 ? std::max(0.0, explained_share(P, cols, weights) - own_share) / (1 - own_share) : 0.0;
  };
  SurfaceGrowth g;
  g.explained = -1;
  for (char axis : {'z', 'v'})
    for (int k = 0; k <= 60; ++k) {
      const double share = share_at(axis, 0.1 * k);
      if (share > g.explained) g = {axis, 0.1 * k, share};
    }
  const double centre = g.exponent;
  for (double p = std::max(0.0, centre - 0.1); p <= std::min(6.0, centre + 0.1) + 1e-9; p += 0.02) {
    const double share = share_at(g.axis, p);
    if (share > g.explained) g.exponent = p, g.explained = share;
  }
  const double constant = share_at(g.axis, 0.0);
  if (constant >= g.explained - 0.01) g.exponent = 0.0, g.explained = constant;   // no growth is the simpler reading
  return g;
}

/// The surfaces of the model's own parameters (M and the active laws' amplitudes); re-fitted on
/// the surface, they give what is missing (cells' missing_N): a fit elsewhere (output error,
/// other weights) leaves parameter offsets in the residual that no new law should be credited with.
template <class Model>
std::vector<std::vector<double>> own_columns(const Model& model, const EquationErrorData& data, const SurfaceSamples& s,
                                             ResidualSurface& out) {
  const auto names = Model::law_names();
  std::vector<double> F, minus_a(data.samples.size(), 0.0);
  for (const SurfaceCell& c : out.cells) F.push_back(c.F_N);
  for (std::size_t i = 0; i < data.samples.size(); ++i) minus_a[i] = -data.samples[i].a;
  std::vector<std::vector<double>> own{cell_means(s, out, minus_a)};
  for (std::size_t law = 0; law < names.size(); ++law) {
    if (!model.active(law)) continue;
    const LawColumns cols = amplitude_columns(model, law, data, s, out);
    own.insert(own.end(), cols.cells.begin(), cols.cells.end());
  }
  Eigen::VectorXd x;
  out.own_laws_share = explained_share(F, own, fit_weights(out), &x);
  for (std::size_t c = 0; c < out.cells.size(); ++c) {
    if (!std::isfinite(F[c])) continue;
    double fitted = 0;
    for (std::size_t k = 0; k < own.size() && Eigen::Index(k) < x.size(); ++k) fitted += x[Eigen::Index(k)] * own[k][c];
    out.cells[c].missing_N = F[c] - fitted;
  }
  return own;
}

/// Every other law's best share of what the own laws leave (out.candidates, largest first).
template <class Model>
void project_candidates(const Model& model, const EquationErrorData& data, const SurfaceSamples& s,
                        const std::vector<std::vector<double>>& own, ResidualSurface& out) {
  const auto names = Model::law_names();
  const auto info = model.parameters();
  std::vector<double> F;
  for (const SurfaceCell& c : out.cells) F.push_back(c.F_N);
  const std::vector<double> weights = fit_weights(out);
  for (std::size_t law = 0; law < names.size(); ++law) {
    if (model.active(law)) continue;
    std::vector<std::size_t> shapes;
    for (std::size_t j = 0; j < info.size(); ++j)
      if (info[j].law == int(law) && info[j].shape) shapes.push_back(j);
    // one shape parameter: tried over the data-scaled grid; more: at their current values
    const std::vector<double> grid = shapes.size() == 1 ? shape_grid(data) : std::vector<double>{0.0};
    SurfaceCandidate best{names[law], -1.0, {}};
    for (double value : grid) {
      Model m = model;
      if (shapes.size() == 1) m.set_value(info[shapes[0]].name, value);
      LawColumns cols = amplitude_columns(m, law, data, s, out);
      if (cols.cells.empty()) continue;
      std::map<std::string, double> parameters;
      const double share = candidate_share(F, own, out.own_laws_share, weights, std::move(cols), parameters);
      if (share <= best.share) continue;
      if (shapes.size() == 1) parameters[info[shapes[0]].name] = value;
      best = {names[law], share, parameters};
    }
    if (best.share >= 0) out.candidates.push_back(best);
  }
  std::stable_sort(out.candidates.begin(), out.candidates.end(),
                   [](const SurfaceCandidate& a, const SurfaceCandidate& b) { return a.share > b.share; });
}
}  // namespace detail

/// The residual surface of `model` on the equation-error samples `data` of `d` (see the top of this file).
/// Too few samples for a grid is not an error: the surface then carries a note saying so.
template <class Model>
ResidualSurface residual_surface(const Model& model, const DataSet& d, const EquationErrorData& data,
                                 const ResidualSurfaceOptions& o = {}) {
  if (o.max_bins < 2 || o.max_bins % 2 != 0) throw InvalidParameter("residual surface: max_bins must be even and >= 2");
  if (o.min_count < 2) throw InvalidParameter("residual surface: min_count must be >= 2");
  if (!(o.span_quantile > 0.5 && o.span_quantile <= 1)) throw InvalidParameter("residual surface: span_quantile must be in (0.5, 1]");
  ResidualSurface out;
  out.options = o;
  const std::size_t needed = 16 * o.min_count;   // a 2 x 2 grid at the least, four times filled
  if (data.samples.size() < needed) {
    out.note = "not computed: " + std::to_string(data.samples.size()) + " moving samples, at least " +
               std::to_string(needed) + " needed";
    return out;
  }
  const detail::SurfaceSamples s = detail::bin_samples(model, d, data, out);
  detail::fill_cells(s, out);
  if (out.cells_filled < 4) {
    out.note = "not computed: only " + std::to_string(out.cells_filled) + " cells of the (z, z') grid hold " +
               std::to_string(o.min_count) + " samples";
    return out;
  }
  const auto own = detail::own_columns(model, data, s, out);
  detail::surface_energy(out);
  detail::locate(s, out);
  detail::project_candidates(model, data, s, own, out);
  detail::memory(s, detail::best_memoryless_force(model, s, out), out);
  out.growth = detail::fit_growth(s, out, out.largest, own);
  return out;
}

/// The residual has memory the model lacks: at the same (z, z') it grows with the travel since the
/// last velocity reversal, as passive hysteresis makes it, in a share of the cells' scatter of at
/// least `memory_share`, twice what chance gives and `memory_over_lag` times the share that falls
/// with the travel.
/// Where a frequency-dependent error (a filter, a delay, the derivative estimate near the sampling
/// limit) makes most cells fall, hysteresis cannot be read this way and the gate stays shut: the
/// loop then tries the laws with states only if the others leave the residual unexplained.
inline bool surface_shows_memory(const ResidualSurface& r) {
  const double share = r.hysteresis_share;
  return r.note.empty() && share >= r.options.memory_share && share > 2 * r.history_chance &&
         share > r.options.memory_over_lag * r.lag_share;
}

/// Laws proposed by the surface: those explaining at least `propose_share` of it, when it is beyond the noise.
inline std::vector<SurfaceCandidate> proposed_candidates(const ResidualSurface& r) {
  std::vector<SurfaceCandidate> out;
  if (!r.note.empty() || !r.beyond_noise) return out;
  for (const auto& c : r.candidates)
    if (c.share >= r.options.propose_share) out.push_back(c);
  return out;
}

namespace detail {
inline std::string share_text(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.0f%%", 100 * x);
  return b;
}
inline std::string fixed(double x, const char* fmt) {
  char b[48];
  std::snprintf(b, sizeof b, fmt, x);
  return b;
}
inline std::string shape_phrase(const ResidualSurface& r) {
  if (r.dominates)
    return "the missing force is " + symmetry_part_words(r.largest) + ", " + share_text(r.part_share[r.largest]) +
           " of the surface energy";
  std::vector<int> order{0, 1, 2, 3};
  std::sort(order.begin(), order.end(), [&](int a, int b) { return r.part_share[a] > r.part_share[b]; });
  std::string s = "the missing force has no dominant symmetry (";
  for (std::size_t k = 0; k < order.size() && (k < 2 || r.part_share[order[k]] >= 0.15); ++k)
    s += (k ? ", " : "") + symmetry_part_key(order[k]) + " " + share_text(r.part_share[order[k]]);
  return s + ")";
}
inline std::string growth_phrase(const ResidualSurface& r) {
  const SurfaceGrowth& g = r.growth;
  if (!std::isfinite(g.exponent)) return "";
  const std::string var = g.axis == 'z' ? "|z|" : "|z'|";
  const std::string part = r.dominates ? "it" : "its largest part";
  if (g.explained < 0.5)
    return part + " follows no single power law of z or z' (best, " + var + "^" + fixed(g.exponent, "%.1f") +
           ", explains " + share_text(g.explained) + ")";
  if (g.exponent == 0.0) return part + " does not grow with z or z' (a constant size explains " + share_text(g.explained) + ")";
  return part + " grows like " + var + "^" + fixed(g.exponent, "%.1f") + " (explains " + share_text(g.explained) + ")";
}
inline std::string candidates_phrase(const ResidualSurface& r) {
  const auto proposed = proposed_candidates(r);
  if (proposed.empty()) {
    std::string s = "no law of the model explains " + share_text(r.options.propose_share) + " of it";
    if (!r.candidates.empty()) s += " (best: " + r.candidates.front().law + " " + share_text(r.candidates.front().share) + ")";
    return s;
  }
  std::string s = "candidates: ";
  for (std::size_t k = 0; k < proposed.size() && k < 3; ++k)
    s += (k ? ", " : "") + proposed[k].law + (k ? " " : " explains ") + share_text(proposed[k].share);
  return s + (r.own_laws_share >= 0.3 ? " of what the own laws leave" : "");
}
inline std::string where_phrase(const ResidualSurface& r) {
  std::vector<std::string> parts;
  const double c = r.options.concentration;
  const auto times = [](double x) { return fixed(x, "%.1f") + "x uniform"; };
  if (r.reversal_concentration >= c) parts.push_back("at velocity reversals (" + times(r.reversal_concentration) + ")");
  if (r.extreme_concentration >= c) parts.push_back("at the displacement extremes (" + times(r.extreme_concentration) + ")");
  if (r.outer_concentration >= c) parts.push_back("at large amplitude (" + times(r.outer_concentration) + ")");
  if (std::abs(r.forward_energy_share - r.forward_sample_share) > 0.2)
    parts.push_back(std::string("mostly while z' ") + (r.forward_energy_share > r.forward_sample_share ? ">" : "<") +
                    " 0 (" + share_text(r.forward_energy_share > r.forward_sample_share ? r.forward_energy_share
                                                                                      : 1 - r.forward_energy_share) +
                    " of its energy)");
  std::string s;
  for (std::size_t k = 0; k < parts.size(); ++k) s += (k ? (k + 1 == parts.size() ? " and " : ", ") : "the residual lives ") + parts[k];
  if (r.function_share < 0.5)
    s += (s.empty() ? "" : "; ") + std::string("only ") + share_text(r.function_share) +
         " of the residual energy is a function of (z, z')";
  if (surface_shows_memory(r))
    s += (s.empty() ? "" : "; ") + std::string("at the same (z, z') it grows with the travel since the last velocity reversal (") +
         share_text(r.hysteresis_share) + " of the scatter, " + share_text(r.history_chance) + " by chance): memory, as in hysteresis";
  else if (r.lag_share >= r.options.memory_share && r.lag_share > 2 * r.history_chance &&
           r.options.memory_over_lag * r.lag_share >= r.hysteresis_share)
    s += (s.empty() ? "" : "; ") + std::string("at the same (z, z') it falls with the travel since the last velocity reversal (") +
         share_text(r.lag_share) + " of the scatter): it lags the motion, as a frequency-dependent error (a filter, a delay, the derivative "
         "estimate) makes it, not as hysteresis does";
  return s;
}
}  // namespace detail

/// One sentence: the dominant symmetry part, its growth, the laws that explain it, where the residual lives.
inline std::string describe(const ResidualSurface& r) {
  if (!r.note.empty()) return "residual surface " + r.note + ".";
  std::string s = "residual surface: ";
  if (r.own_laws_share >= 0.3)
    s += "re-fitting the model's own laws on it explains " + detail::share_text(r.own_laws_share) + "; ";
  if (!r.beyond_noise) {
    s += "what is left is within its noise (rms " + detail::fixed(r.missing_rms_N, "%.3g") +
         " N, the cell means' standard errors rms " + detail::fixed(r.noise_rms_N, "%.3g") +
         " N): no missing force of (z, z') stands out";
  } else {
    s += detail::shape_phrase(r);
    const std::string growth = detail::growth_phrase(r);
    if (!growth.empty()) s += "; " + growth;
    s += "; " + detail::candidates_phrase(r);
  }
  const std::string where = detail::where_phrase(r);
  if (!where.empty()) s += "; " + where;
  return s + ".";
}

}  // namespace nlh
