// A virtual rig: records in the measured-record format from any model, so
// identification can be tried before touching a real rig. Realistic on
// purpose: the mass starts from rest (or is released, for a free decay), the
// excitation ramps up (a shaker does not start at full amplitude), and every
// sensor channel (z, y, a_base or force) carries noise. The model is driven by
// the true excitation, an analytic signal the integrator evaluates at any t;
// the records hold what the sensors would measure.
//
// Excitation kinds: stepped sine (one record per frequency and amplitude, with
// exciter distortion), random-phase multisine, band-limited Gaussian noise,
// linear chirp, Gaussian noise of growing amplitude, free decay, impulse (a
// Hann pulse of force or base displacement, as a hammer or a bump, then the free
// decay), and closed loop (a position controller F = Kp (z_ref - z) - Kd z' tracking a multisine
// reference; the record holds z, the controller force and z_ref).
#pragma once
#include <cmath>
#include <cstdio>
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

/// Unit Gaussian draws for the sensor noise: one engine and one distribution for a
/// whole set of records (the distribution caches its second draw, so a fresh one per
/// record would shift the sequence).
struct NoiseSource {
  std::mt19937_64 engine;
  std::normal_distribution<double> gauss{0.0, 1.0};
  explicit NoiseSource(unsigned seed) : engine(seed) {}
  double operator()() { return gauss(engine); }
};

enum class ExcitationKind { stepped_sine, multisine, random, chirp, growing_noise, free_decay, impulse, closed_loop };

inline const char* to_string(ExcitationKind k) {
  switch (k) {
    case ExcitationKind::stepped_sine: return "stepped-sine";
    case ExcitationKind::multisine: return "multisine";
    case ExcitationKind::random: return "random";
    case ExcitationKind::chirp: return "chirp";
    case ExcitationKind::growing_noise: return "growing-noise";
    case ExcitationKind::free_decay: return "free-decay";
    case ExcitationKind::impulse: return "impulse";
    case ExcitationKind::closed_loop: return "closed-loop";
  }
  return "?";
}

/// The kind named `name` (as to_string prints it); InvalidParameter listing the kinds otherwise.
inline ExcitationKind excitation_kind(const std::string& name) {
  for (ExcitationKind k : {ExcitationKind::stepped_sine, ExcitationKind::multisine, ExcitationKind::random,
                           ExcitationKind::chirp, ExcitationKind::growing_noise, ExcitationKind::free_decay,
                           ExcitationKind::impulse, ExcitationKind::closed_loop})
    if (name == to_string(k)) return k;
  throw InvalidParameter("excitation '" + name +
                         "' is unknown (expected stepped-sine, multisine, random, chirp, growing-noise, free-decay, "
                         "impulse or closed-loop)");
}

// ---- analytic excitation signals: value and first two time derivatives ----

/// s(t) = sum_k a_k sin(w_k t + phase_k).
struct SineSum {
  std::vector<double> w, a, phase;   // rad/s, signal units, rad
  double derivative(double t, int order) const {
    double s = 0.0;
    for (std::size_t k = 0; k < w.size(); ++k) {
      const double x = w[k] * t + phase[k];
      switch (order) {
        case 0: s += a[k] * std::sin(x); break;
        case 1: s += a[k] * w[k] * std::cos(x); break;
        default: s -= a[k] * w[k] * w[k] * std::sin(x); break;
      }
    }
    return s;
  }
};

/// Linear sweep s(t) = A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)) + phase0) from f0 at t = 0 to f1 at t = T.
struct LinearChirp {
  double A = 0.0, f0_hz = 1.0, f1_hz = 1.0, T = 1.0, phase0 = 0.0;
  double derivative(double t, int order) const {
    const double rate = (f1_hz - f0_hz) / T;
    const double phase = 2 * pi * (f0_hz * t + 0.5 * rate * t * t) + phase0;
    const double dphase = 2 * pi * (f0_hz + rate * t), ddphase = 2 * pi * rate;
    switch (order) {
      case 0: return A * std::sin(phase);
      case 1: return A * std::cos(phase) * dphase;
      default: return A * (std::cos(phase) * ddphase - std::sin(phase) * dphase * dphase);
    }
  }
};

/// A Hann pulse s(t) = A sin^2(pi (t - t0) / T) on [t0, t0 + T], 0 elsewhere: smooth in value
/// and slope, its spectrum half its zero-frequency value at 1 / T and small beyond 2 / T.
struct HannPulse {
  double A = 0.0, t0 = 0.0, T = 1.0;
  double derivative(double t, int order) const {
    if (t <= t0 || t >= t0 + T) return 0.0;
    const double x = 2 * pi * (t - t0) / T, w = 2 * pi / T;
    switch (order) {
      case 0: return 0.5 * A * (1 - std::cos(x));
      case 1: return 0.5 * A * w * std::sin(x);
      default: return 0.5 * A * w * w * std::cos(x);
    }
  }
};

/// Amplitude envelope: a half-cosine fade-in over ramp_s, times t / grow_s when grow_s > 0
/// (noise of growing amplitude). Returns e, e', e''.
struct Envelope {
  double ramp_s = 0.0, grow_s = 0.0;
  void at(double t, double& e, double& e1, double& e2) const {
    double r = 1, r1 = 0, r2 = 0;
    if (t <= 0 && ramp_s > 0) {
      r = 0;
    } else if (ramp_s > 0 && t < ramp_s) {
      const double k = pi / ramp_s;
      r = 0.5 * (1 - std::cos(k * t));
      r1 = 0.5 * k * std::sin(k * t);
      r2 = 0.5 * k * k * std::cos(k * t);
    }
    const double g = grow_s > 0 ? std::max(t, 0.0) / grow_s : 1.0, g1 = grow_s > 0 && t > 0 ? 1.0 / grow_s : 0.0;
    e = r * g;
    e1 = r1 * g + r * g1;
    e2 = r2 * g + 2 * r1 * g1;
  }
};

/// The exciter's true signal: a sine sum, a chirp or a pulse, times an envelope. Base
/// displacement y [m], force F [N] or reference position z_ref [m].
struct ExcitationSignal {
  enum Shape { sines, chirp, pulse } shape = sines;
  SineSum sine_sum;
  LinearChirp sweep;
  HannPulse hann;
  Envelope envelope;
  double carrier(double t, int order) const {
    switch (shape) {
      case chirp: return sweep.derivative(t, order);
      case pulse: return hann.derivative(t, order);
      case sines: break;
    }
    return sine_sum.derivative(t, order);
  }
  double value(double t) const {
    double e, e1, e2;
    envelope.at(t, e, e1, e2);
    return e == 0.0 ? 0.0 : e * carrier(t, 0);
  }
  double second_derivative(double t) const {
    double e, e1, e2;
    envelope.at(t, e, e1, e2);
    if (e1 == 0.0 && e2 == 0.0) return e == 0.0 ? 0.0 : e * carrier(t, 2);   // past the fade-in: one pass
    return e2 * carrier(t, 0) + 2 * e1 * carrier(t, 1) + e * carrier(t, 2);
  }
};

/// What drives the virtual mass: a shaker moving the base (-m y''), a force on
/// the mass (F), or a position controller tracking z_ref (closed loop, gains in
/// the PositionFeedback convention F = gain (kv (kp (z_ref - z) - z'))). One type
/// for every kind, so each model is compiled with the integrator once.
struct VirtualExcitation {
  enum Kind { base, force, closed_loop } kind = base;
  ExcitationSignal signal;
  double kp = 0.0, kv = 0.0, gain = 0.0;   // 1/s, N s/m per gain unit, gain units (closed loop)
  double drive(double t, double z, double v, double m) const {
    switch (kind) {
      case base: return -m * signal.second_derivative(t);
      case force: return signal.value(t);
      case closed_loop: return gain * (kv * (kp * (signal.value(t) - z) - v));
    }
    return 0.0;
  }
  double ddrive_dz(double, double, double, double) const { return kind == closed_loop ? -gain * kv * kp : 0.0; }
  double ddrive_dv(double, double, double, double) const { return kind == closed_loop ? -gain * kv : 0.0; }
  void validate() const {
    if (kind != closed_loop) return;
    require_positive("controller kp", kp);
    require_positive("controller kv", kv);
    require_positive("controller gain", gain);
  }
};

// ---- plans ----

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

/// Every kind but stepped sine: `records` independent realisations of one excitation.
struct BroadbandPlan {
  ExcitationKind kind = ExcitationKind::multisine;
  Drive drive = Drive::base_acceleration;   // closed loop is always force-driven (the controller force)
  double f_min_hz = 1.0, f_max_hz = 10.0;   // band; chirp: sweep from f_min to f_max
  // rms of the base displacement [m] / force [N] / reference z_ref [m] (closed loop);
  // chirp: peak; growing noise: rms at the end; free decay: release displacement [m];
  // impulse: peak of the first record's pulse (record i of n: (n - i) / n of it)
  double amplitude = 1e-3;
  double pulse_width_s = 0.0;               // impulse: duration T of the Hann pulse
  std::size_t records = 1;
  double duration_s = 10.0;
  double sample_rate_hz = 1000.0;
  double ramp_s = 1.0;                      // half-cosine fade-in (not for growing noise or free decay)
  double kp_N_m = 0.0, kd_N_s_m = 0.0;      // closed loop: F = Kp (z_ref - z) - Kd z'
  static constexpr std::size_t max_lines = 20000;

  bool has_band() const { return kind != ExcitationKind::free_decay && kind != ExcitationKind::impulse; }
  bool uses_lines() const { return has_band() && kind != ExcitationKind::chirp; }
  double ramp() const { return has_band() && kind != ExcitationKind::growing_noise ? ramp_s : 0.0; }
  /// Impulse: the pulse starts after a twentieth of the record (a pre-trigger, as an impact test keeps).
  double pulse_start_s() const { return 0.05 * duration_s; }
  /// Period of the line signals: what follows the fade-in is exactly one period, so
  /// its DFT shows each line in one bin.
  double period_s() const { return duration_s - ramp(); }
  /// Lines k / period_s of the band (multisine, noise, closed-loop reference).
  double first_line() const { return std::ceil(f_min_hz * period_s() - 1e-9); }
  double line_count() const { return std::max(0.0, std::floor(f_max_hz * period_s() + 1e-9) - first_line() + 1); }
  std::vector<double> line_frequencies_hz() const {
    std::vector<double> f;
    for (double k = first_line(), n = line_count(); n > 0; ++k, --n) f.push_back(k / period_s());
    return f;
  }
  void validate() const;
};

inline void BroadbandPlan::validate() const {
  const std::string what = std::string(to_string(kind)) + " plan: ";
  if (kind == ExcitationKind::stepped_sine) throw InvalidParameter(what + "use SteppedSinePlan for stepped sine");
  require_positive("duration_s", duration_s);
  require_positive("sample_rate_hz", sample_rate_hz);
  require_nonnegative("ramp_s", ramp_s);
  require_finite("amplitude", amplitude);
  if (duration_s * sample_rate_hz < 3) throw InvalidParameter(what + "fewer than 3 samples per record");
  if (duration_s * sample_rate_hz > 5e7) throw InvalidParameter(what + "more than 5e7 samples per record");
  if (!(ramp() < duration_s))
    throw InvalidParameter(what + "ramp_s " + std::to_string(ramp_s) + " must be shorter than duration_s " +
                           std::to_string(duration_s));
  if (records < 1 || records > 1000) throw InvalidParameter(what + "records must be 1 to 1000, got " + std::to_string(records));
  if (kind == ExcitationKind::free_decay) {
    if (amplitude == 0.0) throw InvalidParameter(what + "release displacement (amplitude) must not be 0");
  } else if (kind == ExcitationKind::impulse) {
    if (amplitude == 0.0) throw InvalidParameter(what + "pulse peak (amplitude) must not be 0");
    require_positive("pulse_width_s", pulse_width_s);
    if (!(pulse_width_s * sample_rate_hz >= 4))
      throw InvalidParameter(what + "pulse_width_s " + std::to_string(pulse_width_s) +
                             " spans fewer than 4 sample intervals; the records could not show the pulse");
    if (!(pulse_start_s() + pulse_width_s < duration_s))
      throw InvalidParameter(what + "pulse_width_s " + std::to_string(pulse_width_s) + " does not fit in the record");
  } else {
    require_positive("amplitude", amplitude);
    require_positive("band f_min_hz", f_min_hz);
    require_finite("band f_max_hz", f_max_hz);
    if (!(f_max_hz > f_min_hz))
      throw InvalidParameter(what + "band f_max_hz " + std::to_string(f_max_hz) + " must exceed f_min_hz " +
                             std::to_string(f_min_hz));
    if (!(f_max_hz < 0.5 * sample_rate_hz))
      throw InvalidParameter(what + "band f_max_hz " + std::to_string(f_max_hz) +
                             " must be below half the sample_rate_hz (" + std::to_string(0.5 * sample_rate_hz) + ")");
  }
  if (uses_lines()) {
    const double lines = line_count();   // counted, not listed: a huge band must not allocate before it is refused
    if (lines == 0)
      throw InvalidParameter(what + "band holds no frequency line k / (duration_s - ramp_s); widen the band or "
                             "lengthen the record");
    if (lines > max_lines)
      throw InvalidParameter(what + "band holds " + std::to_string(std::size_t(lines)) +
                             " lines k / (duration_s - ramp_s), more than " + std::to_string(max_lines) +
                             "; narrow the band or shorten the record");
  }
  if (kind == ExcitationKind::closed_loop) {
    if (drive != Drive::force)
      throw InvalidParameter(what + "a closed-loop record is force-driven (the controller force); not base-driven");
    require_positive("controller Kp_N_m", kp_N_m);
    require_positive("controller Kd_N_s_m", kd_N_s_m);
  }
}

namespace detail {
/// The true excitation of one realisation of a broadband plan; random draws from `rng`.
inline ExcitationSignal broadband_signal(const BroadbandPlan& plan, std::mt19937_64& rng) {
  ExcitationSignal s;
  s.envelope.ramp_s = plan.ramp();
  if (plan.kind == ExcitationKind::growing_noise) s.envelope.grow_s = plan.duration_s;
  if (plan.kind == ExcitationKind::free_decay) return s;   // no drive: an empty sine sum
  if (plan.kind == ExcitationKind::impulse) {
    s.shape = ExcitationSignal::pulse;
    s.hann = {plan.amplitude, plan.pulse_start_s(), plan.pulse_width_s};
    return s;
  }
  std::uniform_real_distribution<double> uniform(0.0, 2 * pi);
  if (plan.kind == ExcitationKind::chirp) {
    s.shape = ExcitationSignal::chirp;
    s.sweep = {plan.amplitude, plan.f_min_hz, plan.f_max_hz, plan.duration_s, uniform(rng)};   // realisations differ in phase
    return s;
  }
  const std::vector<double> f = plan.line_frequencies_hz();
  const double lines = double(f.size());
  std::normal_distribution<double> gauss(0.0, 1.0);
  const bool gaussian = plan.kind == ExcitationKind::random || plan.kind == ExcitationKind::growing_noise;
  for (double fk : f) {
    s.sine_sum.w.push_back(2 * pi * fk);
    if (gaussian) {
      // independent normal cos and sin coefficients: a Gaussian process with a flat expected spectrum
      const double c = gauss(rng), d = gauss(rng);
      s.sine_sum.a.push_back(plan.amplitude * std::hypot(c, d) / std::sqrt(lines));
      s.sine_sum.phase.push_back(std::atan2(c, d));
    } else {
      // flat amplitude, uniformly random phase: rms = amplitude
      s.sine_sum.a.push_back(plan.amplitude * std::sqrt(2.0 / lines));
      s.sine_sum.phase.push_back(uniform(rng));
    }
  }
  return s;
}

/// Integrator tolerances scaled to the expected motion (absolute tolerance = rtol * scale).
inline IntegrationOptions virtual_rig_tolerances(double z_scale, double w_scale, double m) {
  IntegrationOptions o;
  o.rtol = 1e-8;
  o.z_scale = std::max(z_scale, 1e-9);
  o.v_scale = o.z_scale * w_scale;
  o.e_scale = 1e-300 + std::abs(m * o.v_scale * o.v_scale);
  return o;
}

/// A metadata value: enough digits that a number read back (controller gains) is the one used.
inline std::string metadata_value(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

/// Writes the "model" metadata: masses and every law parameter of the model that made a record.
template <class Damping, class Stiffness>
std::string describe_model(double m, double M, const Damping& damping, const Stiffness& stiffness) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "m=%.9g kg; M=%.9g kg", m, M);
  std::string out = buf;
  auto add = [&](const std::string& name, double& value, Bound) {
    std::snprintf(buf, sizeof buf, "; %s=%.9g", name.c_str(), value);
    out += buf;
  };
  Damping d = damping;
  Stiffness k = stiffness;
  for_each_parameter(d, add);
  for_each_parameter(k, add);
  return out;
}
}  // namespace detail

/// Simulates one record of the virtual rig and measures it: the model (m, M, laws)
/// driven by `e` from (z0, 0) at t = 0, sampled at `times`; every sensor channel
/// gets its noise (in the order z, then force or a_base, y per sample, from `draw`).
/// z_ref (closed loop) is the controller's command, known exactly, so it has none.
/// `truth`, if given, receives the noise-free motion.
template <class Damping, class Stiffness>
Record measure_virtual_record(double m, double M, const Damping& damping, const Stiffness& stiffness,
                              const VirtualExcitation& e, const std::vector<double>& times, double z0,
                              const IntegrationOptions& options, const Noise& noise, NoiseSource& draw,
                              Trajectory* truth = nullptr) {
  Oscillator<Damping, Stiffness, VirtualExcitation> osc(m, damping, stiffness, e, M);
  Trajectory tr = simulate(osc, times, z0, 0.0, options);
  const std::size_t n = times.size();
  Record r;
  r.drive = e.kind == VirtualExcitation::base ? Drive::base_acceleration : Drive::force;
  r.t = times;
  r.sample_rate_hz = times.size() > 1 ? double(n - 1) / (times.back() - times.front()) : 0.0;
  r.z.resize(n);
  r.excitation.resize(n);
  if (e.kind == VirtualExcitation::base) r.y.resize(n);
  if (e.kind == VirtualExcitation::closed_loop) r.z_ref.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = times[i];
    r.z[i] = tr.z[i] + noise.z_m * draw();
    if (e.kind == VirtualExcitation::base) {
      r.excitation[i] = e.signal.second_derivative(t) + noise.a_base_m_s2 * draw();
      r.y[i] = e.signal.value(t) + noise.z_m * draw();
    } else {
      r.excitation[i] = e.drive(t, tr.z[i], tr.v[i], m) + noise.force_N * draw();
      if (e.kind == VirtualExcitation::closed_loop) r.z_ref[i] = e.signal.value(t);
    }
  }
  r.metadata["source"] = "nlh-virtual-rig";
  r.metadata["model"] = detail::describe_model(m, M, damping, stiffness);
  r.metadata["drive"] = r.drive == Drive::force ? "force" : "base";
  r.metadata["sample_rate_hz"] = detail::metadata_value(r.sample_rate_hz);
  if (r.drive == Drive::base_acceleration) {
    r.mass_kg = m;
    r.metadata["mass_kg"] = detail::metadata_value(m);
  }
  if (truth) *truth = std::move(tr);
  return r;
}

inline std::vector<double> sample_times(double duration_s, double sample_rate_hz) {
  const std::size_t n = std::size_t(std::floor(duration_s * sample_rate_hz)) + 1;
  std::vector<double> times(n);
  for (std::size_t i = 0; i < n; ++i) times[i] = double(i) / sample_rate_hz;
  return times;
}

/// One record per (frequency, amplitude) of the plan, named f<Hz>_a<amplitude>. The
/// exciter adds distortion: s = r(t) A [sin(w t) + d sin(2 w t + 0.3) + d/2 sin(3 w t + 1.1)].
template <class Damping, class Stiffness>
std::vector<Record> virtual_stepped_sine(double m, double M, const Damping& damping, const Stiffness& stiffness,
                                         const SteppedSinePlan& plan, const Noise& noise, unsigned seed) {
  plan.validate();
  noise.validate();
  NoiseSource draw(seed);
  const std::vector<double> times = sample_times(plan.duration_s, plan.sample_rate_hz);
  std::vector<Record> records;
  for (double f : plan.frequencies_hz)
    for (double A : plan.amplitudes) {
      const double w = 2 * pi * f, d = plan.distortion;
      VirtualExcitation e;
      e.kind = plan.drive == Drive::force ? VirtualExcitation::force : VirtualExcitation::base;
      e.signal.sine_sum = {{w, 2 * w, 3 * w}, {A, A * d, 0.5 * A * d}, {0.0, 0.3, 1.1}};
      e.signal.envelope.ramp_s = plan.ramp_s;
      const double scale = plan.drive == Drive::force ? A / std::max(M * 1.0, 1e-30) : A;
      Record r = measure_virtual_record(m, M, damping, stiffness, e, times, 0.0,
                                        detail::virtual_rig_tolerances(scale, w, m), noise, draw);
      char name[96];
      std::snprintf(name, sizeof name, "f%.4g_a%.4g", f, A);
      r.name = name;
      r.path = r.name + ".csv";
      r.sample_rate_hz = plan.sample_rate_hz;
      r.nominal_frequency_hz = f;
      r.metadata["excitation"] = "stepped-sine";
      r.metadata["seed"] = std::to_string(seed);
      r.metadata["sample_rate_hz"] = detail::metadata_value(plan.sample_rate_hz);
      r.metadata["nominal_frequency_hz"] = detail::metadata_value(f);
      if (plan.drive == Drive::base_acceleration) {
        r.nominal_amplitude_m = A;
        r.metadata["nominal_amplitude_m"] = detail::metadata_value(A);
      } else {
        r.metadata["nominal_force_N"] = detail::metadata_value(A);
      }
      records.push_back(std::move(r));
    }
  return records;
}

namespace detail {
/// Integrator tolerances for a broadband plan, from the motion it is expected to cause; an
/// impulse also bounds the step, so that no step from rest passes over the pulse.
template <class Stiffness>
IntegrationOptions broadband_tolerances(const BroadbandPlan& plan, double m, double M, const Stiffness& stiffness) {
  const bool force = plan.drive == Drive::force;
  const bool impulse = plan.kind == ExcitationKind::impulse;
  // free decay, impulse: the linearised natural frequency at the release amplitude or at rest
  // (1 Hz without a spring)
  const double k_eq = describing(stiffness, impulse ? 1e-9 : std::abs(plan.amplitude), 1.0).stiffness;
  const double w_n = k_eq > 0 ? std::sqrt(k_eq / M) : 2 * pi;
  const double w_top = plan.has_band() ? 2 * pi * plan.f_max_hz : w_n;
  double z_scale = std::abs(plan.amplitude);   // base-like: the base or reference motion, or the release
  if (impulse && force) z_scale = 0.5 * std::abs(plan.amplitude) * plan.pulse_width_s / (M * w_n);   // J / (M w_n)
  else if (force && plan.kind != ExcitationKind::closed_loop && plan.kind != ExcitationKind::free_decay)
    z_scale = plan.amplitude / (M * w_top * w_top);
  IntegrationOptions o = virtual_rig_tolerances(z_scale, w_top, m);
  if (impulse) o.max_step = plan.pulse_width_s / 8;
  return o;
}

/// The metadata of realisation `i` of a broadband plan; `level` is what it was driven at (its
/// release displacement, its pulse peak, or the plan's amplitude).
inline void describe_excitation(Record& r, const BroadbandPlan& plan, std::size_t i, unsigned seed, double level) {
  const bool force = plan.drive == Drive::force;
  r.metadata["sample_rate_hz"] = metadata_value(plan.sample_rate_hz);
  r.metadata["excitation"] = to_string(plan.kind);
  r.metadata["seed"] = std::to_string(seed);
  r.metadata["realisation"] = std::to_string(i);
  if (plan.has_band()) {
    r.metadata["band_min_hz"] = metadata_value(plan.f_min_hz);
    r.metadata["band_max_hz"] = metadata_value(plan.f_max_hz);
  }
  if (plan.kind == ExcitationKind::impulse) {
    r.metadata["pulse_start_s"] = metadata_value(plan.pulse_start_s());
    r.metadata["pulse_width_s"] = metadata_value(plan.pulse_width_s);
  }
  const char* unit = plan.kind == ExcitationKind::closed_loop || !force ? "m" : "N";
  const char* measure = plan.kind == ExcitationKind::chirp           ? "amplitude_peak_"
                        : plan.kind == ExcitationKind::growing_noise ? "amplitude_final_rms_"
                        : plan.kind == ExcitationKind::free_decay    ? "release_displacement_"
                        : plan.kind == ExcitationKind::impulse       ? "pulse_peak_"
                                                                     : "amplitude_rms_";
  r.metadata[std::string(measure) + unit] = metadata_value(level);
}
}  // namespace detail

/// `plan.records` independent realisations of a broadband (or free-decay, impulse or closed-loop)
/// excitation, named KIND_INDEX (e.g. multisine_0). Realisation i draws its excitation from its own
/// generator (seed, i), so it does not depend on the noise levels; the sensor noise
/// comes from one generator seeded by `seed`. Free decay: released from rest at
/// +amplitude (even i) or -amplitude (odd i), no drive. Impulse: hits of falling strength, the
/// pulse of record i of n peaking at (n - i) / n of the amplitude. `truth`, if given, receives
/// the noise-free motion of every record.
template <class Damping, class Stiffness>
std::vector<Record> virtual_broadband(double m, double M, const Damping& damping, const Stiffness& stiffness,
                                      const BroadbandPlan& plan, const Noise& noise, unsigned seed,
                                      std::vector<Trajectory>* truth = nullptr) {
  plan.validate();
  noise.validate();
  NoiseSource draw(seed);
  const std::vector<double> times = sample_times(plan.duration_s, plan.sample_rate_hz);
  const IntegrationOptions options = detail::broadband_tolerances(plan, m, M, stiffness);
  std::vector<Record> records;
  if (truth) truth->clear();
  for (std::size_t i = 0; i < plan.records; ++i) {
    std::seed_seq seq{seed, unsigned(i), 0x5eedu};
    std::mt19937_64 signal_rng(seq);
    VirtualExcitation e;
    e.kind = plan.kind == ExcitationKind::closed_loop ? VirtualExcitation::closed_loop
             : plan.drive == Drive::force             ? VirtualExcitation::force
                                                      : VirtualExcitation::base;
    e.signal = detail::broadband_signal(plan, signal_rng);
    if (e.kind == VirtualExcitation::closed_loop) {   // F = Kp (z_ref - z) - Kd z' = gain (kv (kp (z_ref - z) - z'))
      e.gain = 1.0;
      e.kv = plan.kd_N_s_m;
      e.kp = plan.kp_N_m / plan.kd_N_s_m;
    }
    if (plan.kind == ExcitationKind::impulse) e.signal.hann.A = plan.amplitude * double(plan.records - i) / double(plan.records);
    const double z0 = plan.kind == ExcitationKind::free_decay ? (i % 2 ? -plan.amplitude : plan.amplitude) : 0.0;
    Trajectory tr;
    Record r = measure_virtual_record(m, M, damping, stiffness, e, times, z0, options, noise, draw, &tr);
    char name[64];
    std::snprintf(name, sizeof name, "%s_%03zu", to_string(plan.kind), i);
    r.name = name;
    r.path = r.name + ".csv";
    r.sample_rate_hz = plan.sample_rate_hz;
    const double level = plan.kind == ExcitationKind::free_decay ? z0
                         : plan.kind == ExcitationKind::impulse  ? e.signal.hann.A
                                                                 : plan.amplitude;
    detail::describe_excitation(r, plan, i, seed, level);
    if (e.kind == VirtualExcitation::closed_loop) {
      r.metadata["controller_law"] = "F = controller_gain (controller_kv (controller_kp (z_ref - z) - z'))";
      r.metadata["controller_kp"] = detail::metadata_value(e.kp);
      r.metadata["controller_kv"] = detail::metadata_value(e.kv);
      r.metadata["controller_gain"] = detail::metadata_value(e.gain);
    }
    records.push_back(std::move(r));
    if (truth) truth->push_back(std::move(tr));
  }
  return records;
}

}  // namespace nlh
