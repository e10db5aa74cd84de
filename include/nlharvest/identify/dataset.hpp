// A data set prepared for identification: the records, their filtered
// derivatives, the training / held-out split, and how each record is driven.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "../excitation.hpp"
#include "preprocess.hpp"
#include "record.hpp"

namespace nlh {

/// A sampled signal interpolated by cubic Hermite polynomials with
/// Catmull-Rom tangents: continuous slope, so the integrator is not forced to
/// step at every sample kink as it is with linear interpolation. Held constant
/// outside the samples.
class SmoothSignal {
 public:
  SmoothSignal() = default;
  SmoothSignal(const std::vector<double>& t, const std::vector<double>& x, const std::string& what)
      : linear_(t, x, what), d_(t.size(), 0.0) {
    const std::size_t n = t.size();
    for (std::size_t i = 1; i + 1 < n; ++i) d_[i] = (x[i + 1] - x[i - 1]) / (t[i + 1] - t[i - 1]);
    d_[0] = (x[1] - x[0]) / (t[1] - t[0]);
    d_[n - 1] = (x[n - 1] - x[n - 2]) / (t[n - 1] - t[n - 2]);
  }
  bool empty() const { return d_.empty(); }
  /// The first sample time after t: the second derivative jumps there.
  double next_sample(double t) const { return linear_.next_sample(t); }
  double operator()(double t) const {
    const std::vector<double>& ts = linear_.times();
    const std::vector<double>& xs = linear_.values();
    if (t <= ts.front()) return xs.front();
    if (t >= ts.back()) return xs.back();
    const std::size_t i = linear_.interval(t);
    const double h = ts[i + 1] - ts[i], s = (t - ts[i]) / h, s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * xs[i] + (s3 - 2 * s2 + s) * h * d_[i] + (-2 * s3 + 3 * s2) * xs[i + 1] +
           (s3 - s2) * h * d_[i + 1];
  }

 private:
  SampledSignal linear_;  // the samples, validated (finite, increasing time), and their interval lookup
  std::vector<double> d_;  // tangents at the samples
};

/// A linear position controller of a closed-loop drive,
///   F = Kp (z_ref - z) - Kd z' + Kf z_ref'   [N].
/// The cascaded position/velocity controller of PositionFeedback (the EMPS benchmark's),
/// F = gain (kv (kp (z_ref - z) - z')), is the case Kp = gain kv kp, Kd = gain kv, Kf = 0.
struct Controller {
  double position_gain = 0.0;      // Kp, N/m
  double velocity_gain = 0.0;      // Kd, N s/m
  double feedforward_gain = 0.0;   // Kf, N s/m, velocity feed-forward of the reference
  double kp = 0.0, kv = 0.0, gain = 0.0;   // the cascaded form when it was given so, else 0
  static Controller cascaded(double kp, double kv, double gain) {
    require_positive("controller kp", kp);
    require_positive("controller kv", kv);
    require_positive("controller gain", gain);
    Controller c;
    c.kp = kp, c.kv = kv, c.gain = gain;
    c.position_gain = gain * kv * kp;
    c.velocity_gain = gain * kv;
    return c;
  }
  bool known() const { return position_gain > 0 && velocity_gain > 0; }
};

/// How a record drives the model, as one excitation type for every rig kind
/// (one instantiation of the integrator): -m a_base(t), the force F(t), or a
/// linear position controller tracking z_ref(t) (closed loop, see Controller).
struct RecordDrive {
  // none: the record's drive is within its noise (a free decay, a release test), simulated undriven
  enum Kind { base_acceleration, force, position_feedback, none } kind = base_acceleration;
  SmoothSignal signal;        // a_base [m/s^2], F [N] or z_ref [m]
  SmoothSignal signal_rate;   // z_ref' [m/s] (position feedback with feed-forward only)
  Controller controller;
  double drive(double t, double z, double v, double m) const {
    switch (kind) {
      case base_acceleration: return -m * signal(t);
      case force: return signal(t);
      case position_feedback: {
        const double ff = controller.feedforward_gain != 0 ? controller.feedforward_gain * signal_rate(t) : 0.0;
        return controller.position_gain * (signal(t) - z) - controller.velocity_gain * v + ff;
      }
      case none: return 0.0;
    }
    return 0.0;
  }
  double ddrive_dz(double, double, double, double) const { return kind == position_feedback ? -controller.position_gain : 0.0; }
  double ddrive_dv(double, double, double, double) const { return kind == position_feedback ? -controller.velocity_gain : 0.0; }
  /// The samples of the drive (signal_rate shares them): explicit steps end there (dopri5.hpp).
  double next_breakpoint(double t) const { return signal.empty() ? HUGE_VAL : signal.next_sample(t); }
  void validate() const {
    if (kind == position_feedback) {
      require_positive("controller position gain", controller.position_gain);
      require_positive("controller velocity gain", controller.velocity_gain);
      require_finite("controller feed-forward gain", controller.feedforward_gain);
    }
  }
};

/// A controller fitted to closed-loop records: the measured force as a linear function of
/// the tracking error, the velocity and (when it helps) the reference velocity.
struct ControllerFit {
  Controller controller;
  double force_nrmse_percent = std::numeric_limits<double>::quiet_NaN();      // of the law adopted
  double r2 = std::numeric_limits<double>::quiet_NaN();
  double pd_force_nrmse_percent = std::numeric_limits<double>::quiet_NaN();   // without feed-forward
  bool feedforward = false;        // Kf adopted: it lowered the force NRMSE by more than 10%
  std::size_t samples = 0;
};

/// Samples [begin, end) of one record.
struct Segment {
  std::size_t record = 0, begin = 0, end = 0;
};

struct DataSetOptions {
  double mass_kg = std::numeric_limits<double>::quiet_NaN();  // overrides the records' mass_kg
  Controller controller;            // closed-loop drives with z_ref (overrides record metadata)
  bool identify_controller = true;  // z_ref and no gains: fit the controller to the measured force
  double max_controller_nrmse = 30; // %, a worse controller fit is not used (simulated open loop)
  PreprocessOptions preprocess;     // fixed cutoffs (a fit's, when validating) or automatic
  double holdout_fraction = 0.25;   // of each record, when there are fewer than 3 records
  std::size_t holdout_every = 4;    // with >= 3 records: records 1, 5, 9, ... are held out
};

struct DataSet {
  std::vector<Record> records;
  std::vector<PreparedRecord> prepared;
  std::vector<RecordDrive> drive_of;         // what drives each record in simulation
  std::vector<Segment> train, holdout;
  Drive drive = Drive::base_acceleration;
  double m = 1.0;                   // kg
  bool mass_known = false;
  Controller controller;
  bool closed_loop = false;         // records carry z_ref and the controller is known (given or identified)
  bool controller_identified = false;
  ControllerFit controller_fit;     // when identified (or tried: then closed_loop is false)
  PreprocessOptions preprocessing;  // as applied to every record (both cutoffs fixed)
  bool holdout_by_records = false;
  std::vector<std::string> notes;   // what was assumed (mass scale, split)
  // > 0: every record is simulated in windows of this length, each from the measured (filtered)
  // state at its start - a short-horizon simulation error, for records whose free run no model
  // can follow (chaos); 0: free runs from the records' start
  double shooting_horizon_s = 0.0;

  std::size_t size() const { return records.size(); }
  /// The least rms a record's errors are normalised by: a fifth of the median rms of z over the
  /// segments' records that move beyond 3 times their z noise (over all of them if none does). A
  /// record held by friction, its z within its noise, must not dominate a cost or an average: any
  /// model that lets it slide a little would be "thousands of percent" off there.
  double motion_floor_m(const std::vector<Segment>& segments) const {
    std::vector<double> moving, all;
    for (const Segment& s : segments) {
      const PreparedRecord& p = prepared[s.record];
      all.push_back(p.z_rms);
      if (p.z_rms > 3 * p.noise_z) moving.push_back(p.z_rms);
    }
    std::vector<double>& rms = moving.empty() ? all : moving;
    if (rms.empty()) return 0.0;
    std::nth_element(rms.begin(), rms.begin() + long(rms.size() / 2), rms.end());
    return 0.2 * rms[rms.size() / 2];
  }
  /// Samples per shooting window of record r (0: free run).
  std::size_t shooting_window(std::size_t r) const {
    if (!(shooting_horizon_s > 0)) return 0;
    return std::max<std::size_t>(2, std::size_t(std::lround(shooting_horizon_s * prepared[r].fs)));
  }
  /// No record is driven beyond its noise: a free motion, which fixes only the forces' ratios to M.
  bool undriven() const {
    return !drive_of.empty() && std::all_of(drive_of.begin(), drive_of.end(), [](const RecordDrive& e) { return e.kind == RecordDrive::none; });
  }
};

namespace detail {
inline double metadata_gain(const Record& r, const char* key) {
  auto it = r.metadata.find(key);
  if (it == r.metadata.end()) return 0.0;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || !std::isfinite(v) || v <= 0)
    throw input_error(r.path, 0, 0, std::string("metadata '") + key + "' must be a positive number, got '" +
                                        it->second + "'");
  return v;
}

/// Least squares of b on the columns of A: the coefficients and the residual NRMSE [%] of b.
inline Eigen::VectorXd linear_fit(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double& nrmse_percent) {
  // columns scaled to unit rms so that metres and metres per second share one tolerance
  Eigen::VectorXd scale(A.cols());
  for (Eigen::Index j = 0; j < A.cols(); ++j) scale[j] = std::max(A.col(j).norm(), 1e-300);
  const Eigen::MatrixXd As = A * scale.cwiseInverse().asDiagonal();
  const Eigen::VectorXd x = As.colPivHouseholderQr().solve(b).cwiseQuotient(scale);
  const double spread = (b.array() - b.mean()).matrix().squaredNorm();
  nrmse_percent = spread > 0 ? 100 * std::sqrt((A * x - b).squaredNorm() / spread) : std::numeric_limits<double>::quiet_NaN();
  return x;
}
}  // namespace detail

/// Fits F = Kp (z_ref - z) - Kd z' [+ Kf z_ref'] to the measured force of closed-loop records, on the
/// filtered signals (z_ref filtered like z, filter edges skipped, at most `max_samples` samples). The
/// feed-forward term is kept only when it lowers the force NRMSE by more than 10%.
inline ControllerFit fit_controller(const std::vector<Record>& records, const std::vector<PreparedRecord>& prepared,
                                    std::size_t max_samples = 40000) {
  struct Row { double error, v, ref_rate, force; };
  std::vector<Row> rows;
  std::size_t total = 0;
  for (const PreparedRecord& p : prepared) total += p.z.size();
  const std::size_t stride = std::max<std::size_t>(1, total / max_samples);
  for (std::size_t r = 0; r < records.size(); ++r) {
    const Record& rec = records[r];
    const PreparedRecord& p = prepared[r];
    if (rec.z_ref.size() != rec.t.size()) continue;
    const std::vector<double> ref = zero_phase_lowpass(rec.z_ref, p.cutoff_hz, p.fs);
    std::vector<double> ref_v, ref_a;
    detail::differentiate(rec.t, ref, ref_v, ref_a);
    for (std::size_t i = p.edge; i + p.edge < p.z.size(); i += stride)
      rows.push_back({ref[i] - p.z[i], p.v[i], ref_v[i], p.excitation[i]});
  }
  ControllerFit fit;
  fit.samples = rows.size();
  if (rows.size() < 16) return fit;
  const Eigen::Index n = Eigen::Index(rows.size());
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Row& w = rows[std::size_t(i)];
    A(i, 0) = w.error, A(i, 1) = -w.v, A(i, 2) = w.ref_rate, b[i] = w.force;
  }
  double pd_nrmse = 0, ff_nrmse = 0;
  const Eigen::VectorXd pd = detail::linear_fit(A.leftCols(2), b, pd_nrmse);
  const Eigen::VectorXd ff = detail::linear_fit(A, b, ff_nrmse);
  fit.pd_force_nrmse_percent = pd_nrmse;
  fit.feedforward = ff_nrmse < 0.9 * pd_nrmse;
  const Eigen::VectorXd& x = fit.feedforward ? ff : pd;
  fit.controller.position_gain = x[0];
  fit.controller.velocity_gain = x[1];
  fit.controller.feedforward_gain = fit.feedforward ? x[2] : 0.0;
  fit.force_nrmse_percent = fit.feedforward ? ff_nrmse : pd_nrmse;
  fit.r2 = 1.0 - std::pow(fit.force_nrmse_percent / 100, 2);
  return fit;
}

namespace detail {
/// The mass the base accelerates: options, else the records' metadata, else 1 kg (with a note).
inline void set_mass(DataSet& d, const DataSetOptions& o) {
  if (std::isfinite(o.mass_kg)) {
    require_positive("mass_kg", o.mass_kg);
    d.m = o.mass_kg;
    d.mass_known = true;
  } else if (d.drive == Drive::base_acceleration) {
    d.m = d.records.front().mass_kg;
    d.mass_known = std::isfinite(d.m);
    for (const Record& r : d.records)
      if (std::isfinite(r.mass_kg) && d.mass_known && std::abs(r.mass_kg - d.m) > 1e-9 * d.m)
        throw input_error(r.path, 0, 0, "metadata mass_kg differs from the first record's");
    if (!d.mass_known) {
      d.m = 1.0;
      d.notes.push_back("no mass_kg in the records and no --mass-kg: m fixed to 1 kg, so every force parameter "
                        "and M are known only up to the true mass (ratios to m)");
    }
  } else {
    d.mass_known = true;  // force-driven: drive = measured force, the scale is set by the force channel
    d.m = 1.0;
  }
}

/// What a channel's filter means for its noise floor, as a note ("" when the channel is not cut).
inline std::string cut_note(const Record& r, const char* channel, const char* unit, const NoiseEstimate& e) {
  if (!e.cut.any()) return "";
  char buf[480];
  std::string s = "record " + r.name + ": ";
  if (e.stated) {
    s += "filter stated in the metadata (" + e.cut.text() + "), so the " + channel + " noise floor is read inside its pass band";
  } else {
    s += std::string(channel) + " spectrum falls by ";
    if (e.cut.low_passed()) std::snprintf(buf, sizeof buf, "%.1f decades above %.4g Hz", e.high_depth_decades, e.cut.high_hz), s += buf;
    if (e.cut.low_passed() && e.cut.high_passed()) s += " and by ";
    if (e.cut.high_passed()) std::snprintf(buf, sizeof buf, "%.1f decades below %.4g Hz", e.low_depth_decades, e.cut.low_hz), s += buf;
    s += ": the record was " + e.cut.kind();
    if (e.rounding_floor) s += " (or carries no sensor noise: above the edge lies the rounding of its numbers)";
  }
  if (!e.cut.low_passed())
    std::snprintf(buf, sizeof buf, "; the top of the spectrum is intact: noise floor %.3g %s from the 4th differences", e.sd, unit);
  else if (e.known)
    std::snprintf(buf, sizeof buf, "; noise floor %.3g %s read from the flat part %.4g-%.4g Hz (the 4th differences, "
                  "reading the cut part, give %.3g %s)", e.sd, unit, e.read_lo_hz, e.read_hi_hz, e.fourth_difference_sd, unit);
  else
    std::snprintf(buf, sizeof buf, "; no flat part above the signal inside the pass band: the noise floor is unknown, "
                  "between %.3g %s (from the cut part) and about %.3g %s (the lowest level below the cut), so the residual "
                  "is not compared with it", e.sd, unit, e.upper_sd, unit);
  return s + buf;
}

/// One preprocessing for every record (the options' cutoffs, else the widest any record needs).
inline void prepare_records(DataSet& d, const DataSetOptions& o) {
  const DataSetCutoffs cut = choose_cutoffs(d.records, o.preprocess);
  d.preprocessing = cut.options;
  char buf[480];
  if (!cut.derivative_from.empty())
    std::snprintf(buf, sizeof buf,
                  "derivative low-pass %.4g Hz for every record, the widest any needs (record %s: z stands above "
                  "its noise up to %.4g Hz, 99%% of its power lies below %.4g Hz; cutoff max(%.3g x the first, %.3g "
                  "x the second) within [max(20/duration, fs/1000), fs/5]); the simulation is driven by the "
                  "excitation low-passed at %.4g Hz",
                  d.preprocessing.cutoff_hz, cut.derivative_from.c_str(), cut.derivative_band_hz, cut.derivative_bulk_hz,
                  o.preprocess.cutoff_margin, o.preprocess.bulk_factor, d.preprocessing.drive_cutoff_hz);
  else
    std::snprintf(buf, sizeof buf,
                  "derivative low-pass %.4g Hz (as given), simulation drive low-pass %.4g Hz for every record",
                  d.preprocessing.cutoff_hz, d.preprocessing.drive_cutoff_hz);
  d.notes.push_back(buf);
  if (cut.drive_widened) {
    std::snprintf(buf, sizeof buf,
                  "the records' excitation occupies a wider band than the given drive low-pass (%.4g Hz): the drive "
                  "is low-passed at %.4g Hz, so no input is filtered out",
                  o.preprocess.drive_cutoff_hz, d.preprocessing.drive_cutoff_hz);
    d.notes.push_back(buf);
  }
  for (const Record& r : d.records) {
    d.prepared.push_back(preprocess(r, d.preprocessing));
    const char* excitation_unit = r.drive == Drive::force ? "N" : "m/s^2";
    for (const std::string& note : {cut_note(r, "z", "m", d.prepared.back().z_noise),
                                    cut_note(r, "excitation", excitation_unit, d.prepared.back().excitation_noise)})
      if (!note.empty()) d.notes.push_back(note);
  }
}

/// The controller of closed-loop records: options, else the records' metadata (controller_kp,
/// controller_kv, controller_gain), else fitted to the measured force when it explains it.
inline void set_controller(DataSet& d, const DataSetOptions& o) {
  bool all_ref = true;
  for (const Record& r : d.records) all_ref = all_ref && r.z_ref.size() == r.t.size();
  d.controller = o.controller;
  if (!d.controller.known()) {
    const Record& r = d.records.front();
    const double kp = metadata_gain(r, "controller_kp"), kv = metadata_gain(r, "controller_kv"),
                 gain = metadata_gain(r, "controller_gain");
    if (kp > 0 && kv > 0 && gain > 0) d.controller = Controller::cascaded(kp, kv, gain);
  }
  if (!all_ref || d.drive != Drive::force) return;
  if (!d.controller.known() && o.identify_controller) {
    d.controller_fit = fit_controller(d.records, d.prepared);
    const ControllerFit& f = d.controller_fit;
    const Controller& c = f.controller;
    char buf[480];
    std::snprintf(buf, sizeof buf,
                  "records carry z_ref and no controller gains were given: fitted F = Kp (z_ref - z) - Kd z'%s to the "
                  "measured force (%zu samples): Kp = %.6g N/m, Kd = %.6g N s/m%s%.6g N s/m (cascaded form kp = Kp/Kd "
                  "= %.6g 1/s), force NRMSE %.3g%% (R^2 %.5f; %.3g%% without feed-forward)",
                  f.feedforward ? " + Kf z_ref'" : "", f.samples, c.position_gain, c.velocity_gain,
                  f.feedforward ? ", Kf = " : ", feed-forward not significant: Kf = ", f.feedforward ? c.feedforward_gain : 0.0,
                  c.position_gain / c.velocity_gain, f.force_nrmse_percent, f.r2, f.pd_force_nrmse_percent);
    d.notes.push_back(buf);
    if (c.known() && f.force_nrmse_percent <= o.max_controller_nrmse) {
      d.controller = c;
      d.controller_identified = true;
    } else {
      d.notes.push_back(c.known() ? "the fitted controller explains the measured force poorly (NRMSE above " +
                                        std::to_string(int(o.max_controller_nrmse)) + "%): simulated open loop, "
                                        "driven by the measured force; give the gains with --controller KP,KV,GAIN"
                                  : std::string("the fitted controller has a non-positive gain (not a stable position "
                                                "controller): simulated open loop, driven by the measured force; give "
                                                "the gains with --controller KP,KV,GAIN"));
    }
  } else if (!d.controller.known()) {
    d.notes.push_back("records carry z_ref but no controller gains were given (--controller KP,KV,GAIN): "
                      "simulated open loop, driven by the measured force");
  }
  d.closed_loop = d.controller.known();
}

/// Record i's excitation is its sensor's noise: its spread is within 3 times the noise read from
/// its spectrum, and a linear combination of the filtered motion (z'', z', z and a constant)
/// explains under a tenth of its variance. Either alone misleads: a white drive and white noise
/// look alike in the spectrum, and while friction holds the mass a clear drive moves nothing.
inline bool drive_within_noise(const DataSet& d, std::size_t i) {
  const PreparedRecord& p = d.prepared[i];
  const std::size_t lo = p.edge, hi = p.z.size() > p.edge ? p.z.size() - p.edge : 0;
  if (hi <= lo + 8) return false;
  double mean = 0, spread = 0;
  for (std::size_t k = lo; k < hi; ++k) mean += d.records[i].excitation[k];
  mean /= double(hi - lo);
  for (std::size_t k = lo; k < hi; ++k) spread += std::pow(d.records[i].excitation[k] - mean, 2);
  if (!(std::sqrt(spread / double(hi - lo)) <= 3 * p.noise_excitation)) return false;
  Eigen::MatrixXd A(Eigen::Index(hi - lo), 4);
  Eigen::VectorXd b(Eigen::Index(hi - lo));
  for (std::size_t k = lo; k < hi; ++k) {
    A.row(Eigen::Index(k - lo)) << p.a[k], p.v[k], p.z[k], 1.0;
    b[Eigen::Index(k - lo)] = p.excitation[k];
  }
  const Eigen::VectorXd centred = b.array() - b.mean();
  if (!(centred.squaredNorm() > 0)) return true;   // a constant: no drive at all
  const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  const double unexplained = (A * x - b).squaredNorm() / centred.squaredNorm();
  return unexplained > 0.9;
}

/// What drives each record in simulation.
inline RecordDrive record_drive(const DataSet& d, std::size_t i) {
  const Record& r = d.records[i];
  RecordDrive e;
  if (d.closed_loop) {
    e.kind = RecordDrive::position_feedback;
    e.signal = SmoothSignal(r.t, r.z_ref, r.path + " z_ref");
    if (d.controller.feedforward_gain != 0) {
      std::vector<double> rate, unused;
      differentiate(r.t, r.z_ref, rate, unused);
      e.signal_rate = SmoothSignal(r.t, rate, r.path + " z_ref'");
    }
    e.controller = d.controller;
  } else if (drive_within_noise(d, i)) {
    e.kind = RecordDrive::none;
  } else {
    e.kind = d.drive == Drive::force ? RecordDrive::force : RecordDrive::base_acceleration;
    e.signal = SmoothSignal(r.t, d.prepared[i].drive, r.path + " excitation");
  }
  return e;
}

/// What drives record i with synthetic excitation-sensor noise added: white at the record's estimated
/// level, filtered as the drive is; `seed` picks the realisation. None in closed loop (the simulation
/// is driven by z_ref there, not by the force sensor) or when no excitation noise was estimated.
inline bool has_noisy_drive(const DataSet& d, std::size_t i) {
  return d.drive_of[i].kind != RecordDrive::position_feedback && d.drive_of[i].kind != RecordDrive::none &&
         d.prepared[i].noise_excitation > 0;
}
inline std::optional<RecordDrive> noisy_drive(const DataSet& d, std::size_t i, std::uint64_t seed) {
  if (!has_noisy_drive(d, i)) return std::nullopt;
  const PreparedRecord& p = d.prepared[i];
  const Record& r = d.records[i];
  std::vector<double> x = zero_phase_lowpass(unit_white_noise(r.t.size(), seed), p.drive_cutoff_hz, p.fs);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = p.drive[k] + p.noise_excitation * x[k];
  RecordDrive e = d.drive_of[i];
  e.signal = SmoothSignal(r.t, x, r.path + " excitation with synthetic noise");
  return e;
}

/// The data set with white noise of each record's estimated levels added to its filtered state
/// (noise_z, noise_v), from which shooting windows start; `seed` picks the realisation.
inline DataSet with_noisy_states(const DataSet& d, std::uint64_t seed) {
  DataSet out = d;
  for (std::size_t i = 0; i < out.size(); ++i) {
    PreparedRecord& p = out.prepared[i];
    const std::vector<double> nz = unit_white_noise(p.z.size(), seed + 2 * i), nv = unit_white_noise(p.v.size(), seed + 2 * i + 1);
    for (std::size_t k = 0; k < p.z.size(); ++k) p.z[k] += p.noise_z * nz[k], p.v[k] += p.noise_v * nv[k];
  }
  return out;
}

/// Training and held-out segments (every record held out when only evaluating).
inline void split(DataSet& d, const DataSetOptions& o, bool evaluation_only) {
  const std::size_t n = d.records.size();
  if (evaluation_only) {
    for (std::size_t i = 0; i < n; ++i) d.holdout.push_back({i, 0, d.records[i].t.size()});
    d.holdout_by_records = true;
  } else if (n >= 3) {
    d.holdout_by_records = true;
    for (std::size_t i = 0; i < n; ++i) {
      const Segment s{i, 0, d.records[i].t.size()};
      (i % o.holdout_every == 1 ? d.holdout : d.train).push_back(s);
    }
    d.notes.push_back("held out whole records: every " + std::to_string(o.holdout_every) + "th from the second (" +
                      std::to_string(d.holdout.size()) + " of " + std::to_string(n) + ")");
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t len = d.records[i].t.size();
      const std::size_t cut = std::size_t(std::round(double(len) * (1.0 - o.holdout_fraction)));
      d.train.push_back({i, 0, cut});
      d.holdout.push_back({i, cut, len});
    }
    d.notes.push_back("fewer than 3 records: held out the last " +
                      std::to_string(int(std::round(100 * o.holdout_fraction))) + "% of each record");
  }
}
}  // namespace detail

/// Prepares records for identification. `evaluation_only` puts every record in the held-out set.
inline DataSet make_dataset(std::vector<Record> records, const DataSetOptions& o = {}, bool evaluation_only = false) {
  DataSet d;
  if (records.empty()) throw InvalidParameter("no records to identify from");
  d.records = std::move(records);
  d.drive = d.records.front().drive;
  for (const Record& r : d.records) {
    if (r.drive != d.drive) throw input_error(r.path, 0, 0, "drive kind differs from the other records");
    if (r.t.size() < 16) throw input_error(r.path, 0, 0, "too short to identify from (" + std::to_string(r.t.size()) + " samples; need 16)");
    if (std::abs(r.sample_rate_hz - d.records.front().sample_rate_hz) > 1e-3 * d.records.front().sample_rate_hz)
      throw input_error(r.path, 0, 0, "sampling rate differs from the other records'");
  }
  detail::set_mass(d, o);
  detail::prepare_records(d, o);
  detail::set_controller(d, o);
  std::string undriven;
  for (std::size_t i = 0; i < d.records.size(); ++i) {
    d.drive_of.push_back(detail::record_drive(d, i));
    if (d.drive_of.back().kind == RecordDrive::none) undriven += (undriven.empty() ? "" : ", ") + d.records[i].name;
  }
  if (!undriven.empty())
    d.notes.push_back("simulated undriven, their excitation being its sensor's noise: " + undriven);
  detail::split(d, o, evaluation_only);
  return d;
}

}  // namespace nlh
