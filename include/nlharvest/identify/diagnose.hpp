// Residual diagnosis: how far the model is from the noise floor (the z sensor's
// noise and what the excitation sensor's noise, driving the simulation, moves
// the simulated z), and what the
// force residual e = drive - M a - sum f(z, v) looks like - its harmonic
// content at each record's excitation frequency (odd harmonics: symmetric
// nonlinearities such as cubic stiffness or damping; even ones and a mean:
// asymmetry such as a force offset), how the equivalent linear stiffness and
// damping change with amplitude across records, and where in the cycle it
// concentrates (near velocity reversals: friction; near displacement extremes:
// stiffening, end stops).
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dataset.hpp"
#include "model.hpp"
#include "output_error.hpp"
#include "residual_surface.hpp"   // the residual's restoring-force surface, part of the diagnosis

namespace nlh {

struct RecordDiagnosis {
  std::string record;
  double frequency_hz = 0, amplitude_m = 0;          // excitation frequency, half peak-to-peak of z (steady part)
  double k_eq = 0, c_eq = 0;                         // N/m, N s/m: first-harmonic fit of drive - M a
  double harmonic_N[6] = {0, 0, 0, 0, 0, 0};         // force residual amplitude at 0..5 times the frequency
  double odd_N = 0, even_N = 0;                      // sqrt(h3^2 + h5^2), sqrt(h0^2 + h2^2 + h4^2)
  double output_residual_rms_m = 0;                  // rms(z_sim - z), whole record
  double noise_m = 0;                                // noise floor: hypot of the two below
  double z_noise_m = 0;                              // z sensor noise estimate
  double input_noise_m = 0;                          // what the excitation sensor's noise moves the simulated z
  bool noise_known = true;                           // false: the noise floor above is a lower bound only
};

struct Diagnosis {
  double noise_floor_m = 0;              // rms over the segments' samples of the records' noise floors (z and input noise)
  double z_noise_floor_m = 0;            // ... of the z sensor noise alone
  double input_noise_floor_m = 0;        // ... of the input noise alone (input_noise_response)
  bool start_state_noise = false;   // the input floor counts the noise of shooting windows' start states
  double output_residual_rms_m = 0;      // training rms(z_sim - z)
  double residual_to_noise = 0;          // the two above, divided; NaN when the noise floor is unknown
  // why the noise floor is unknown (a record's spectrum was cut with no flat part above the signal:
  // the floor above is then a lower bound, and a ratio to it would be an artefact); empty when known
  std::string noise_floor_unknown;
  double force_residual_rms_N = 0;       // equation-error residual, training, steady parts
  double odd_fraction = std::numeric_limits<double>::quiet_NaN();   // odd / (odd + even) harmonic energy, pooled
  double reversal_concentration = 0;     // residual energy share / time share where |v| < 0.1 max|v|
  double extreme_concentration = 0;      // ... where |z - mean| > 0.8 max|z - mean|
  double k_eq_change_percent = std::numeric_limits<double>::quiet_NaN();   // smallest -> largest amplitude
  double c_eq_change_percent = std::numeric_limits<double>::quiet_NaN();
  // why the two changes above do not apply to the record set (empty when they do)
  std::string amplitude_change_not_applicable;
  std::vector<RecordDiagnosis> records;
};

/// Rms over segment s of what the excitation sensor's noise moves the simulated z: the model
/// driven by its drive plus synthetic white noise of the record's estimated excitation noise
/// (filtered as the drive is), minus the model driven by its drive alone (`nominal`, every
/// sample). The measured drive carries one realisation of that noise, so a perfect model still
/// leaves this much residual beside the z sensor's own noise. With shooting windows, the noise of
/// the measured states they start from is added too. Zero in closed loop: the simulation
/// is then driven by the reference z_ref, not by the force sensor. Throws IntegrationError.
template <class Model>
double input_noise_response(const Model& model, const DataSet& d, const Segment& s, const SimulatedRecord& nominal,
                            double rtol = 1e-7, Multistep method = Multistep::adams) {
  const std::optional<RecordDrive> perturbed = detail::noisy_drive(d, s.record, 1 + s.record);
  const bool shooting = d.shooting_horizon_s > 0;   // the windows' measured start states are noisy too
  if ((!perturbed && !shooting) || s.end <= s.begin) return 0.0;
  const DataSet noisy_states = shooting ? detail::with_noisy_states(d, 7 + s.record) : DataSet{};
  const SimulatedRecord sim = simulate_record_driven(model, shooting ? noisy_states : d, s.record,
                                                     perturbed ? *perturbed : d.drive_of[s.record],
                                                     all_samples(d.records[s.record].t.size()), rtol, method);
  double ss = 0;
  for (std::size_t i = s.begin; i < s.end; ++i) ss += std::pow(sim.z[i] - nominal.z[i], 2);
  return std::sqrt(ss / double(s.end - s.begin));
}

/// The noise floors of the segments (per segment: z noise, input noise) and their rms over the
/// segments' samples in `g`.
template <class Model>
std::vector<std::array<double, 2>> noise_floors(const Model& model, const DataSet& d, const Evaluation& ev,
                                                const std::vector<Segment>& segs, Diagnosis& g, unsigned threads) {
  std::vector<std::array<double, 2>> out(segs.size());
  parallel_for(segs.size(), threads, [&](std::size_t k) {
    out[k] = {d.prepared[segs[k].record].noise_z, input_noise_response(model, d, segs[k], ev.simulated[segs[k].record])};
  });
  double z2 = 0, u2 = 0, n = 0;
  for (std::size_t k = 0; k < segs.size(); ++k) {
    const double len = double(segs[k].end - segs[k].begin);
    z2 += len * out[k][0] * out[k][0], u2 += len * out[k][1] * out[k][1], n += len;
  }
  g.z_noise_floor_m = n > 0 ? std::sqrt(z2 / n) : 0.0;
  g.input_noise_floor_m = n > 0 ? std::sqrt(u2 / n) : 0.0;
  g.start_state_noise = d.shooting_horizon_s > 0;
  g.noise_floor_m = std::hypot(g.z_noise_floor_m, g.input_noise_floor_m);
  return out;
}

/// Why the noise floor of the records behind `segs` is unknown, "" when it is known: a z or excitation
/// channel whose spectrum was cut by a filter with no flat part left above the signal (its floor is then
/// a lower bound only, and the residual's ratio to it says nothing).
inline std::string unknown_noise_floor(const DataSet& d, const std::vector<Segment>& segs) {
  std::string z, excitation;
  std::vector<std::size_t> seen;
  for (const Segment& s : segs) {
    if (std::find(seen.begin(), seen.end(), s.record) != seen.end()) continue;
    seen.push_back(s.record);
    const PreparedRecord& p = d.prepared[s.record];
    if (!p.z_noise.known) z += (z.empty() ? "" : ", ") + d.records[s.record].name;
    if (!p.excitation_noise.known) excitation += (excitation.empty() ? "" : ", ") + d.records[s.record].name;
  }
  if (z.empty() && excitation.empty()) return "";
  std::string who = z.empty() ? "" : "the z noise floor of " + z;
  if (!excitation.empty()) who += (who.empty() ? "" : " and ") + std::string("the excitation noise floor of ") + excitation;
  const bool both = !z.empty() && !excitation.empty();
  return who + (both ? " are lower bounds only" : " is a lower bound only") +
         " (the spectrum was cut by a filter and no flat part is left above the signal): the residual is not "
         "compared with the noise floor, so it is not called unexplained";
}

namespace detail {

/// Rms of z_sim - z over the samples of `segs`.
inline double segments_output_rms(const DataSet& d, const Evaluation& ev, const std::vector<Segment>& segs) {
  double ss = 0, n = 0;
  for (const Segment& s : segs)
    for (std::size_t i = s.begin; i < s.end; ++i) ss += std::pow(ev.simulated[s.record].z[i] - d.records[s.record].z[i], 2), n += 1;
  return n > 0 ? std::sqrt(ss / n) : 0.0;
}

/// The steady part of segment s, [lo, hi): its second half inside the filter edges, cut to a whole
/// number of periods when it spans more than one; none when too short to diagnose.
inline std::optional<std::pair<std::size_t, std::size_t>> steady_part(const Segment& s, const Record& rec,
                                                                      const PreparedRecord& p) {
  const std::size_t hi0 = std::min(s.end, p.z.size() - p.edge);
  const std::size_t lo = std::max(p.edge, s.begin + (s.end - s.begin) / 2);
  if (hi0 <= lo + 8) return std::nullopt;
  const double T = 1.0 / p.f0;
  const double span = rec.t[hi0 - 1] - rec.t[lo];
  std::size_t hi = hi0;
  if (span > T) {
    const double whole = std::floor(span / T) * T;
    while (hi > lo + 8 && rec.t[hi - 1] - rec.t[lo] > whole) --hi;
  }
  return std::make_pair(lo, hi);
}

/// The force residual's energy pooled over the records: all of it, near velocity reversals, near
/// displacement extremes, and its odd and even harmonic energy.
struct ResidualPool {
  double e_all = 0, n_all = 0, e_rev = 0, n_rev = 0, e_ext = 0, n_ext = 0, odd2 = 0, even2 = 0;
};

/// On the steady part [lo, hi) of one record: the equivalent stiffness and damping (least squares of
/// drive - M a on z, v and 1) and the force residual's harmonics, pooling its energy into `pool`.
template <class Model>
void diagnose_steady_part(const Model& model, const DataSet& d, std::size_t record, std::size_t lo, std::size_t hi,
                          RecordDiagnosis& rd, ResidualPool& pool) {
  const Record& rec = d.records[record];
  const PreparedRecord& p = d.prepared[record];
  const std::size_t n = hi - lo;
  // the laws' forces along the record (laws with internal states: from their state history)
  const std::vector<double> laws = model.total_force_along(rec.t, p.z, p.v);
  double zmin = 1e300, zmax = -1e300, vmax = 0, zmean = 0;
  for (std::size_t i = lo; i < hi; ++i) {
    zmin = std::min(zmin, p.z[i]);
    zmax = std::max(zmax, p.z[i]);
    vmax = std::max(vmax, std::abs(p.v[i]));
    zmean += p.z[i];
  }
  zmean /= double(n);
  rd.amplitude_m = 0.5 * (zmax - zmin);
  const double zhalf = std::max(zmax - zmean, zmean - zmin);
  Eigen::MatrixXd A(Eigen::Index(n), 3);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(Eigen::Index(n));
  const double w = 2 * pi * p.f0;
  std::vector<double> cs(6, 0.0), sn(6, 0.0);
  for (std::size_t i = lo; i < hi; ++i) {
    const Eigen::Index k = Eigen::Index(i - lo);
    A(k, 0) = p.z[i];
    A(k, 1) = p.v[i];
    A(k, 2) = 1.0;
    b[k] = drive_force(d, record, i) - model.M * p.a[i];
    const double e = b[k] - laws[i];
    for (int h = 0; h < 6; ++h) {
      cs[std::size_t(h)] += e * std::cos(h * w * rec.t[i]);
      sn[std::size_t(h)] += e * std::sin(h * w * rec.t[i]);
    }
    const bool reversal = std::abs(p.v[i]) < 0.1 * vmax, extreme = std::abs(p.z[i] - zmean) > 0.8 * zhalf;
    pool.e_all += e * e; pool.n_all += 1;
    if (reversal) pool.e_rev += e * e, pool.n_rev += 1;
    if (extreme) pool.e_ext += e * e, pool.n_ext += 1;
  }
  const Eigen::Vector3d x = A.colPivHouseholderQr().solve(b);
  rd.k_eq = x[0];
  rd.c_eq = x[1];
  for (int h = 0; h < 6; ++h)
    rd.harmonic_N[h] = (h == 0 ? 1.0 : 2.0) * std::hypot(cs[std::size_t(h)], sn[std::size_t(h)]) / double(n);
  rd.harmonic_N[0] = std::abs(cs[0]) / double(n);
  rd.odd_N = std::hypot(rd.harmonic_N[3], rd.harmonic_N[5]);
  rd.even_N = std::sqrt(rd.harmonic_N[0] * rd.harmonic_N[0] + rd.harmonic_N[2] * rd.harmonic_N[2] +
                        rd.harmonic_N[4] * rd.harmonic_N[4]);
  pool.odd2 += rd.odd_N * rd.odd_N;
  pool.even2 += rd.even_N * rd.even_N;
}

/// The pooled residual shares and how k_eq and c_eq change from the smallest to the largest amplitude.
inline void pooled_diagnosis(const ResidualPool& pool, Diagnosis& g) {
  g.force_residual_rms_N = pool.n_all > 0 ? std::sqrt(pool.e_all / pool.n_all) : 0.0;
  if (pool.odd2 + pool.even2 > 0) g.odd_fraction = pool.odd2 / (pool.odd2 + pool.even2);
  if (pool.e_all > 0 && pool.n_rev > 0) g.reversal_concentration = (pool.e_rev / pool.e_all) / (pool.n_rev / pool.n_all);
  if (pool.e_all > 0 && pool.n_ext > 0) g.extreme_concentration = (pool.e_ext / pool.e_all) / (pool.n_ext / pool.n_all);
  if (g.records.size() < 2) {
    g.amplitude_change_not_applicable = g.records.empty() ? "no record has a steady part"
                                                          : "one record with a steady part: no amplitude steps to compare";
    return;
  }
  auto by_amplitude = [](const RecordDiagnosis& a, const RecordDiagnosis& b) { return a.amplitude_m < b.amplitude_m; };
  const auto lo = std::min_element(g.records.begin(), g.records.end(), by_amplitude);
  const auto hi = std::max_element(g.records.begin(), g.records.end(), by_amplitude);
  if (!(hi->amplitude_m > 1.2 * lo->amplitude_m)) {
    g.amplitude_change_not_applicable = "the records' amplitudes differ by less than 20%: no amplitude steps to compare";
    return;
  }
  if (lo->k_eq != 0) g.k_eq_change_percent = 100 * (hi->k_eq - lo->k_eq) / std::abs(lo->k_eq);
  if (lo->c_eq != 0) g.c_eq_change_percent = 100 * (hi->c_eq - lo->c_eq) / std::abs(lo->c_eq);
}

}  // namespace detail

/// Diagnoses `model` on `segments` (the training ones by default); `ev` is its evaluation on the data set.
template <class Model>
Diagnosis diagnose(const Model& model, const DataSet& d, const Evaluation& ev, const std::vector<Segment>* segments = nullptr,
                   unsigned threads = 2) {
  const std::vector<Segment>& segs = segments ? *segments : d.train;
  Diagnosis g;
  const auto floors = noise_floors(model, d, ev, segs, g, threads);
  g.output_residual_rms_m = detail::segments_output_rms(d, ev, segs);
  g.noise_floor_unknown = unknown_noise_floor(d, segs);
  g.residual_to_noise = !g.noise_floor_unknown.empty() ? std::numeric_limits<double>::quiet_NaN()
                        : g.noise_floor_m > 0          ? g.output_residual_rms_m / g.noise_floor_m
                                                       : 0.0;
  detail::ResidualPool pool;
  for (std::size_t k = 0; k < segs.size(); ++k) {
    const Segment& s = segs[k];
    const Record& rec = d.records[s.record];
    RecordDiagnosis rd;
    rd.record = rec.name;
    rd.frequency_hz = d.prepared[s.record].f0;
    rd.z_noise_m = floors[k][0];
    rd.input_noise_m = floors[k][1];
    rd.noise_m = std::hypot(rd.z_noise_m, rd.input_noise_m);
    rd.noise_known = d.prepared[s.record].z_noise.known && d.prepared[s.record].excitation_noise.known;
    rd.output_residual_rms_m = detail::segments_output_rms(d, ev, {Segment{s.record, 0, rec.t.size()}});
    const auto steady = detail::steady_part(s, rec, d.prepared[s.record]);
    if (!steady) continue;
    detail::diagnose_steady_part(model, d, s.record, steady->first, steady->second, rd, pool);
    g.records.push_back(rd);
  }
  detail::pooled_diagnosis(pool, g);
  return g;
}

}  // namespace nlh
