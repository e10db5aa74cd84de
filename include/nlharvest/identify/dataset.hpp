// A data set prepared for identification: the records, their filtered
// derivatives, the training / held-out split, and how each record is driven.
#pragma once
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "../excitation.hpp"
#include "preprocess.hpp"
#include "record.hpp"

namespace nlh {

/// A sampled signal interpolated by cubic Hermite polynomials with
/// Catmull-Rom tangents: continuous slope, so the integrator is not forced to
/// step at every sample kink as it is with linear interpolation (4x fewer steps
/// on noisy measured excitations). Held constant outside the samples.
class SmoothSignal {
 public:
  SmoothSignal() = default;
  SmoothSignal(const std::vector<double>& t, const std::vector<double>& x, const std::string& what)
      : linear_(t, x, what), t_(t), x_(x), d_(t.size(), 0.0) {
    const std::size_t n = t_.size();
    for (std::size_t i = 1; i + 1 < n; ++i) d_[i] = (x_[i + 1] - x_[i - 1]) / (t_[i + 1] - t_[i - 1]);
    d_[0] = (x_[1] - x_[0]) / (t_[1] - t_[0]);
    d_[n - 1] = (x_[n - 1] - x_[n - 2]) / (t_[n - 1] - t_[n - 2]);
    dt_ = (t_.back() - t_.front()) / double(n - 1);
  }
  bool empty() const { return t_.empty(); }
  double operator()(double t) const {
    if (t <= t_.front()) return x_.front();
    if (t >= t_.back()) return x_.back();
    std::size_t i = std::min<std::size_t>(t_.size() - 2, std::size_t((t - t_.front()) / dt_));
    while (i > 0 && t_[i] > t) --i;
    while (i + 2 < t_.size() && t_[i + 1] <= t) ++i;
    const double h = t_[i + 1] - t_[i], s = (t - t_[i]) / h, s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * x_[i] + (s3 - 2 * s2 + s) * h * d_[i] + (-2 * s3 + 3 * s2) * x_[i + 1] +
           (s3 - s2) * h * d_[i + 1];
  }

 private:
  SampledSignal linear_;  // validates the samples (finite, increasing time)
  std::vector<double> t_, x_, d_;
  double dt_ = 1.0;
};

/// How a record drives the model, as one excitation type for every rig kind
/// (one instantiation of the integrator): -m a_base(t), the force F(t), or a
/// cascaded position/velocity controller tracking z_ref(t) (closed loop,
/// F = gain (kv (kp (z_ref - z) - z')), the PositionFeedback law).
struct RecordDrive {
  enum Kind { base_acceleration, force, position_feedback } kind = base_acceleration;
  SmoothSignal signal;   // a_base [m/s^2], F [N] or z_ref [m]
  double kp = 0, kv = 0, gain = 0;
  double drive(double t, double z, double v, double m) const {
    switch (kind) {
      case base_acceleration: return -m * signal(t);
      case force: return signal(t);
      case position_feedback: return gain * (kv * (kp * (signal(t) - z) - v));
    }
    return 0.0;
  }
  double ddrive_dz(double, double, double, double) const { return kind == position_feedback ? -gain * kv * kp : 0.0; }
  double ddrive_dv(double, double, double, double) const { return kind == position_feedback ? -gain * kv : 0.0; }
  void validate() const {
    if (kind == position_feedback) {
      require_positive("controller kp", kp);
      require_positive("controller kv", kv);
      require_positive("controller gain", gain);
    }
  }
};

/// Gains of a cascaded position/velocity controller (see PositionFeedback).
struct Controller {
  double kp = 0.0, kv = 0.0, gain = 0.0;
  bool known() const { return kp > 0 && kv > 0 && gain > 0; }
};

/// Samples [begin, end) of one record.
struct Segment {
  std::size_t record = 0, begin = 0, end = 0;
};

struct DataSetOptions {
  double mass_kg = std::numeric_limits<double>::quiet_NaN();  // overrides the records' mass_kg
  Controller controller;            // closed-loop drives with z_ref (overrides record metadata)
  PreprocessOptions preprocess;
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
  bool closed_loop = false;         // records carry z_ref and the controller gains are known
  bool holdout_by_records = false;
  std::vector<std::string> notes;   // what was assumed (mass scale, split)

  std::size_t size() const { return records.size(); }
  double noise_floor() const {      // rms over records of the z sensor noise estimate
    double s = 0;
    for (const auto& p : prepared) s += p.noise_z * p.noise_z;
    return prepared.empty() ? 0.0 : std::sqrt(s / double(prepared.size()));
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
  // mass the base accelerates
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
  // controller gains: options, else the records' metadata (controller_kp, controller_kv, controller_gain)
  d.controller = o.controller;
  if (!d.controller.known()) {
    const Record& r = d.records.front();
    d.controller.kp = detail::metadata_gain(r, "controller_kp");
    d.controller.kv = detail::metadata_gain(r, "controller_kv");
    d.controller.gain = detail::metadata_gain(r, "controller_gain");
  }
  bool all_ref = true;
  for (const Record& r : d.records) all_ref = all_ref && r.z_ref.size() == r.t.size();
  d.closed_loop = all_ref && d.controller.known() && d.drive == Drive::force;
  if (all_ref && !d.controller.known())
    d.notes.push_back("records carry z_ref but no controller gains were given (--controller KP,KV,GAIN): "
                      "simulated open loop, driven by the measured force");
  for (const Record& r : d.records) {
    d.prepared.push_back(preprocess(r, o.preprocess));
    RecordDrive e;
    if (d.closed_loop) {
      e.kind = RecordDrive::position_feedback;
      e.signal = SmoothSignal(r.t, r.z_ref, r.path + " z_ref");
      e.kp = d.controller.kp;
      e.kv = d.controller.kv;
      e.gain = d.controller.gain;
    } else {
      e.kind = d.drive == Drive::force ? RecordDrive::force : RecordDrive::base_acceleration;
      e.signal = SmoothSignal(r.t, d.prepared.back().excitation, r.path + " excitation");
    }
    d.drive_of.push_back(std::move(e));
  }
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
  return d;
}

}  // namespace nlh
