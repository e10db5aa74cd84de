// Output error: simulate every record with the library integrator (exact
// stick-slip for set-valued laws), driven by its measured (filtered)
// excitation - or, for a closed-loop drive whose controller is known, by the
// controller acting on the simulated motion (PositionFeedback) - and minimise
// the simulated-vs-measured error by Levenberg-Marquardt with a
// finite-difference Jacobian. Simulations run in parallel.
//
// Cost: each record weighs equally, sum over records of
//   sum_i (z_sim - z)^2 / sum_i (z - mean z)^2,
// plus, for closed-loop records, the same for the simulated controller force
// against the measured force (the DIDIM criterion of the EMPS benchmark): in
// closed loop the position barely depends on the model, the force does.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "../integrate.hpp"
#include "dataset.hpp"
#include "equation_error.hpp"
#include "least_squares.hpp"
#include "model.hpp"

namespace nlh {

struct OutputErrorOptions {
  // integrator tolerance while fitting (relative to the record's scales): with Adams,
  // 1e-6 biased an end-stop stiffness by 0.04% (3.7 standard errors); 1e-7 does not,
  // and is still faster than BDF at 1e-6
  double rtol = 1e-7;
  std::size_t max_fit_samples = 2500;    // per record while fitting (evaluation uses every sample)
  double fd_step = 1e-3;                 // relative finite-difference step (of the parameter's scale)
  unsigned threads = 2;
  LmOptions lm{20, 1e-4, 1e-4, 1e-3, 4};   // a 0.01% cost change is far below what noise can explain;
                                           // Broyden updates between full Jacobians (every 4th iteration)
  // Adams: the oscillator is not stiff, and after every stick-slip restart BDF
  // climbs back up from order 1 with tiny steps; Adams is 1.6x faster on
  // stick-slip records with the same fitted values (to 1e-4 relative).
  Multistep method = Multistep::adams;
  // Explicit steps end on the drive's samples (IntegrationOptions::steps_end_on_drive_samples);
  // the short fits that only rank starts step across them.
  bool steps_end_on_drive_samples = true;
  bool standard_errors = true;           // false: skip the final Jacobian (screening fits)
  // synthetic excitation-noise records propagated through the fitted model for the standard
  // errors (propagated_noise_covariance; 0: the residual-based estimate alone)
  int input_noise_realisations = 8;
};

/// A simulated record: z (and the controller force in closed loop) at the requested samples.
struct SimulatedRecord {
  std::vector<std::size_t> index;
  std::vector<double> z, v, force;
};

/// Simulates record r with `model` at the given samples, from state (z0, v0) at sample index[0].
/// `drive` replaces the record's own (an input perturbed by synthetic sensor noise, see diagnose.hpp).
template <class Model>
SimulatedRecord simulate_span(const Model& model, const DataSet& d, std::size_t r, const RecordDrive& e,
                              const std::vector<std::size_t>& index, double z0, double v0, double rtol,
                              Multistep method, bool steps_end_on_drive_samples = true) {
  if (index.empty()) return {};
  const Record& rec = d.records[r];
  const PreparedRecord& p = d.prepared[r];
  Oscillator<typename Model::forces_type, NoForce, RecordDrive> osc(d.m, model.forces, NoForce{}, e, model.M);
  std::vector<double> times;
  times.reserve(index.size());
  for (std::size_t i : index) times.push_back(rec.t[i]);
  IntegrationOptions o;
  o.rtol = rtol;
  o.method = method;
  o.steps_end_on_drive_samples = steps_end_on_drive_samples;
  o.z_scale = std::max(p.z_rms, 1e-12);
  o.v_scale = std::max(p.v_rms, 1e-12);
  o.e_scale = std::max(model.M * p.v_rms * p.v_rms, 1e-300);
  o.stuck_max_step = p.dt;
  // a trial model whose motion is far faster than anything the record resolves fails at once
  // instead of crawling (a start proposed with a tiny mass)
  o.max_steps_per_second = 1000 * p.fs;
  const Trajectory tr = simulate(osc, times, z0, v0, o);
  SimulatedRecord out;
  out.index = index;
  out.z = tr.z;
  out.v = tr.v;
  if (d.closed_loop) {
    out.force.resize(times.size());
    for (std::size_t k = 0; k < times.size(); ++k) out.force[k] = e.drive(times[k], tr.z[k], tr.v[k], d.m);
  }
  return out;
}

/// Simulates record r of the data set with `model` at the given (increasing) samples: a free run
/// from the record's start state (index[0] = 0) or from the measured state at index[0]; with a
/// shooting horizon, each window of the record from the measured state at its start (the first
/// from the start state), windows that hold none of the samples skipped.
template <class Model>
SimulatedRecord simulate_record_driven(const Model& model, const DataSet& d, std::size_t r, const RecordDrive& e,
                                       const std::vector<std::size_t>& index, double rtol, Multistep method,
                                       bool steps_end_on_drive_samples = true) {
  if (index.empty()) return {};
  const PreparedRecord& p = d.prepared[r];
  auto state = [&](std::size_t i) { return i == 0 ? std::array<double, 2>{p.z_start, p.v_start} : std::array<double, 2>{p.z[i], p.v[i]}; };
  const std::size_t window = d.shooting_window(r);
  if (window == 0) {
    const auto s0 = state(index.front());
    return simulate_span(model, d, r, e, index, s0[0], s0[1], rtol, method, steps_end_on_drive_samples);
  }
  SimulatedRecord out;
  out.index = index;
  out.z.resize(index.size());
  out.v.resize(index.size());
  if (d.closed_loop) out.force.resize(index.size());
  for (std::size_t a = 0; a < index.size();) {
    const std::size_t w0 = index[a] / window * window;
    std::size_t b = a;
    while (b < index.size() && index[b] < w0 + window) ++b;
    std::vector<std::size_t> part;
    if (index[a] != w0) part.push_back(w0);
    part.insert(part.end(), index.begin() + long(a), index.begin() + long(b));
    const auto s0 = state(w0);
    const SimulatedRecord piece = simulate_span(model, d, r, e, part, s0[0], s0[1], rtol, method, steps_end_on_drive_samples);
    const std::size_t skip = part.size() - (b - a);
    for (std::size_t k = a; k < b; ++k) {
      out.z[k] = piece.z[k - a + skip];
      out.v[k] = piece.v[k - a + skip];
      if (d.closed_loop) out.force[k] = piece.force[k - a + skip];
    }
    a = b;
  }
  return out;
}
template <class Model>
SimulatedRecord simulate_record(const Model& model, const DataSet& d, std::size_t r,
                                const std::vector<std::size_t>& index, double rtol = 1e-7,
                                Multistep method = Multistep::bdf) {
  return simulate_record_driven(model, d, r, d.drive_of[r], index, rtol, method);
}

/// Every sample of record r up to `end` (at least two).
inline std::vector<std::size_t> all_samples(std::size_t end) {
  std::vector<std::size_t> idx(std::max<std::size_t>(end, 2));
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  return idx;
}

/// The output-error least-squares problem over the training segments.
template <class Model>
struct OutputErrorProblem {
  Model base;
  const DataSet* data;
  std::vector<Segment> segments;
  std::vector<std::size_t> free;
  std::vector<ModelParameter> info;
  std::vector<double> scale;             // finite-difference scale per parameter (all parameters)
  OutputErrorOptions options;
  std::vector<std::vector<std::size_t>> index;   // simulated samples per segment (start at 0)
  std::vector<std::vector<char>> scored;         // 1 where the sample is in the segment
  std::vector<double> z_weight, f_weight;
  std::vector<double> force_rms;
  std::size_t rows = 0;

  void prepare() {
    index.clear(); scored.clear(); z_weight.clear(); f_weight.clear(); rows = 0;
    // a record that barely moves (held by friction) must not dominate (DataSet::motion_floor_m)
    const double floor = data->motion_floor_m(segments);
    for (const Segment& s : segments) {
      const std::size_t len = s.end - s.begin;
      const std::size_t stride = std::max<std::size_t>(1, len / std::max<std::size_t>(1, options.max_fit_samples));
      std::vector<std::size_t> idx{0};
      std::vector<char> sc{char(s.begin == 0)};
      for (std::size_t i = (s.begin == 0 ? stride : s.begin); i < s.end; i += stride) {
        idx.push_back(i);
        sc.push_back(1);
      }
      std::size_t count = 0;
      for (char c : sc) count += std::size_t(c);
      const PreparedRecord& p = data->prepared[s.record];
      z_weight.push_back(1.0 / (std::max({p.z_rms, floor, 1e-300}) * std::sqrt(double(std::max<std::size_t>(count, 1)))));
      double frms = 0, fmean = 0;
      for (std::size_t i = s.begin; i < s.end; ++i) fmean += p.excitation[i];
      fmean /= double(std::max<std::size_t>(1, len));
      for (std::size_t i = s.begin; i < s.end; ++i) frms += std::pow(p.excitation[i] - fmean, 2);
      frms = std::sqrt(frms / double(std::max<std::size_t>(1, len)));
      f_weight.push_back(data->closed_loop ? 1.0 / (std::max(frms, 1e-300) * std::sqrt(double(std::max<std::size_t>(count, 1)))) : 0.0);
      rows += count * (data->closed_loop ? 2 : 1);
      index.push_back(std::move(idx));
      scored.push_back(std::move(sc));
    }
  }

  Model with(const Eigen::VectorXd& q) const { return with_free_values(base, free, q); }
  Eigen::VectorXd start() const { return free_values(base, free); }
  /// Residual block of segment s for a model (throws if the model fails to simulate); `drive`
  /// replaces the record's own.
  void segment_residual(const Model& m, std::size_t s, double* out, const RecordDrive* drive = nullptr) const {
    const Segment& seg = segments[s];
    const SimulatedRecord sim = simulate_record_driven(m, *data, seg.record, drive ? *drive : data->drive_of[seg.record],
                                                       index[s], options.rtol, options.method,
                                                       options.steps_end_on_drive_samples);
    const Record& rec = data->records[seg.record];
    const PreparedRecord& p = data->prepared[seg.record];
    std::size_t k = 0;
    for (std::size_t j = 0; j < index[s].size(); ++j) {
      if (!scored[s][j]) continue;
      const std::size_t i = index[s][j];
      out[k++] = z_weight[s] * (sim.z[j] - rec.z[i]);
      if (data->closed_loop) out[k++] = f_weight[s] * (sim.force[j] - p.excitation[i]);
    }
  }
  std::vector<std::size_t> offsets() const {
    std::vector<std::size_t> off{0};
    for (std::size_t s = 0; s < segments.size(); ++s) {
      std::size_t count = 0;
      for (char c : scored[s]) count += std::size_t(c);
      off.push_back(off.back() + count * (data->closed_loop ? 2 : 1));
    }
    return off;
  }
  /// Residual; +inf entries when a trial model fails to simulate (LM then rejects the step), or,
  /// with `strict`, the failure rethrown (a start that cannot simulate is an error to report).
  void residual(const Eigen::VectorXd& q, Eigen::VectorXd& r, bool strict = false) const {
    r.resize(Eigen::Index(rows));
    const Model m = with(q);
    const auto off = offsets();
    parallel_for(segments.size(), options.threads, [&](std::size_t s) {
      try {
        segment_residual(m, s, r.data() + off[s]);
      } catch (const IntegrationError&) {
        if (strict) throw;
        for (std::size_t k = off[s]; k < off[s + 1]; ++k) r[Eigen::Index(k)] = std::numeric_limits<double>::infinity();
      } catch (const InvalidParameter&) {
        if (strict) throw;
        for (std::size_t k = off[s]; k < off[s + 1]; ++k) r[Eigen::Index(k)] = std::numeric_limits<double>::infinity();
      }
    });
  }
  double step(std::size_t k, const Eigen::VectorXd& q) const {
    const std::size_t j = free[k];
    return options.fd_step * std::max(std::abs(q[Eigen::Index(k)]), scale[j] * 1e-2);
  }
  void jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd& r0, Eigen::MatrixXd& J) const {
    J.resize(Eigen::Index(rows), Eigen::Index(free.size()));
    const auto off = offsets();
    const std::size_t S = segments.size();
    parallel_for(S * free.size(), options.threads, [&](std::size_t task) {
      const std::size_t k = task / S, s = task % S;
      Eigen::VectorXd q1 = q;
      double h = step(k, q);
      const Bound b = info[free[k]].bound;
      // step away from a bound so the trial model stays valid
      if (b == Bound::positive && q[Eigen::Index(k)] - h <= 0) h = std::abs(h);
      q1[Eigen::Index(k)] += h;
      const Model m = with(q1);
      std::vector<double> block(off[s + 1] - off[s]);
      segment_residual(m, s, block.data());
      for (std::size_t i = 0; i < block.size(); ++i)
        J(Eigen::Index(off[s] + i), Eigen::Index(k)) = (block[i] - r0[Eigen::Index(off[s] + i)]) / h;
    });
  }
};

struct OutputErrorFit {
  double cost = 0.0;               // sum over training records of squared NRMSE (fractions)
  double cost_start = 0.0;
  int iterations = 0, simulations = 0;
  std::size_t residuals = 0;
  double autocorrelation_inflation = 1.0;   // variance factor for correlated residuals
  std::vector<std::size_t> free;
  std::vector<double> standard_error;        // per parameter of Model::parameters() (NaN when not free)
};

/// Variance inflation 1 + 2 sum rho_k of residuals (truncated at the first
/// non-positive lag): independent samples would give 1. Each segment separately.
inline double autocorrelation_inflation(const Eigen::VectorXd& r, const std::vector<std::size_t>& off) {
  double total = 0, weight = 0;
  for (std::size_t s = 0; s + 1 < off.size(); ++s) {
    const Eigen::Index a = Eigen::Index(off[s]), n = Eigen::Index(off[s + 1] - off[s]);
    if (n < 8) continue;
    const Eigen::VectorXd x = r.segment(a, n);
    const double c0 = x.squaredNorm();
    if (!(c0 > 0)) continue;
    double tau = 1.0;
    for (Eigen::Index k = 1; k < std::min<Eigen::Index>(n / 4, 400); ++k) {
      const double rho = x.head(n - k).dot(x.tail(n - k)) / c0;
      if (rho <= 0) break;
      tau += 2 * rho;
    }
    total += tau * double(n);
    weight += double(n);
  }
  return weight > 0 ? total / weight : 1.0;
}

template <class Model>
OutputErrorProblem<Model> output_error_problem(const Model& model, const DataSet& d, const std::vector<Segment>& segments,
                                               const std::vector<double>& scale, const std::vector<std::size_t>& pinned,
                                               const OutputErrorOptions& options) {
  OutputErrorProblem<Model> prob;
  prob.base = model;
  prob.data = &d;
  prob.segments = segments;
  prob.free = free_parameters(model, pinned);
  prob.info = model.parameters();
  prob.scale = scale;
  prob.options = options;
  prob.prepare();
  return prob;
}

/// Covariance of the free parameters that the sensors' noise causes, propagated through the model
/// at q (residual r, Jacobian J there): white z noise of each record's estimated level on every
/// scored sample, and the excitation sensor's noise that drives the simulation, by `realisations`
/// synthetic noise records added to the drive (detail::noisy_drive). The response to the latter is
/// coloured by the model - narrowband near a resonance - so the residual's autocorrelation,
/// truncated at its first non-positive lag, misses most of its correlation. With shooting windows,
/// the noise of the measured states they start from too (with_noisy_states). A residual change dr
/// moves the least-squares estimate by -J^+ dr. Empty in closed loop and when no record has a
/// noisy drive or shooting windows; `sims` counts the simulations.
template <class Model>
Eigen::MatrixXd propagated_noise_covariance(const OutputErrorProblem<Model>& prob, const Eigen::VectorXd& q,
                                            const Eigen::VectorXd& r, const Eigen::MatrixXd& J, int realisations,
                                            int& sims) {
  const DataSet& d = *prob.data;
  bool noisy = false;
  for (const Segment& s : prob.segments) noisy = noisy || detail::has_noisy_drive(d, s.record);
  const bool shooting = d.shooting_horizon_s > 0;
  if (d.closed_loop || !(noisy || shooting) || realisations <= 0 || J.cols() == 0) return {};
  const Eigen::MatrixXd A = J.completeOrthogonalDecomposition().pseudoInverse();   // free x rows
  const auto off = prob.offsets();
  Eigen::VectorXd w(J.rows());   // z noise variance per row
  for (std::size_t s = 0; s < prob.segments.size(); ++s)
    w.segment(Eigen::Index(off[s]), Eigen::Index(off[s + 1] - off[s]))
        .setConstant(std::pow(prob.z_weight[s] * d.prepared[prob.segments[s].record].noise_z, 2));
  Eigen::MatrixXd cov = A * w.asDiagonal() * A.transpose(), input = Eigen::MatrixXd::Zero(J.cols(), J.cols());
  const Model m = prob.with(q);
  int k = 0;
  for (; k < realisations; ++k) {
    Eigen::VectorXd dr = Eigen::VectorXd::Zero(J.rows());
    OutputErrorProblem<Model> noisy_states;
    DataSet states;
    if (shooting) {
      states = detail::with_noisy_states(d, 7919 * std::uint64_t(k + 1));
      noisy_states = prob;
      noisy_states.data = &states;
    }
    const OutputErrorProblem<Model>& pk = shooting ? noisy_states : prob;
    parallel_for(prob.segments.size(), prob.options.threads, [&](std::size_t s) {
      const auto drive = detail::noisy_drive(d, prob.segments[s].record, 1000 * std::uint64_t(k + 1) + prob.segments[s].record);
      if (!drive && !shooting) return;
      try {
        pk.segment_residual(m, s, dr.data() + off[s], drive ? &*drive : nullptr);
        for (std::size_t i = off[s]; i < off[s + 1]; ++i) dr[Eigen::Index(i)] -= r[Eigen::Index(i)];
      } catch (const IntegrationError&) {   // this realisation of this record is left out
        dr.segment(Eigen::Index(off[s]), Eigen::Index(off[s + 1] - off[s])).setZero();
      }
    });
    sims += int(prob.segments.size());
    const Eigen::VectorXd dq = A * dr;
    input += dq * dq.transpose();
    // an input noise whose response is a tenth of the residual's rms cannot set the standard errors
    if (k == 0 && dr.squaredNorm() < 1e-2 * r.squaredNorm()) { ++k; break; }
  }
  return cov + input / double(std::max(k, 1));
}

/// Standard errors and autocorrelation inflation at q (residual r there); J is reused when
/// it is a full Jacobian at q (`exact`), else computed. Each standard error is the larger of the
/// residual-based one and the sensors' noise propagated through the model
/// (propagated_noise_covariance): the first also counts what the model lacks, the second the
/// correlation of the input noise's response. Returns the simulations it took.
template <class Model>
int add_standard_errors(const OutputErrorProblem<Model>& prob, const Eigen::VectorXd& q, const Eigen::VectorXd& r,
                        Eigen::MatrixXd J, bool exact, OutputErrorFit& out) {
  int sims = 0;
  // the covariance needs a full Jacobian at the optimum (not a Broyden update)
  if (!exact || J.rows() != Eigen::Index(prob.rows) || J.cols() != Eigen::Index(prob.free.size())) {
    prob.jacobian(q, r, J);
    sims += int(prob.segments.size() * prob.free.size());
  }
  out.autocorrelation_inflation = autocorrelation_inflation(r, prob.offsets());
  const Eigen::MatrixXd cov = lm_covariance(J, r.squaredNorm(), out.autocorrelation_inflation);
  const Eigen::MatrixXd noise = propagated_noise_covariance(prob, q, r, J, prob.options.input_noise_realisations, sims);
  out.standard_error.assign(prob.info.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t k = 0; k < prob.free.size(); ++k) {
    const Eigen::Index i = Eigen::Index(k);
    const double var = noise.size() ? std::max(cov(i, i), noise(i, i)) : cov(i, i);
    out.standard_error[prob.free[k]] = std::sqrt(std::max(0.0, var));
  }
  return sims;
}

/// Fits the free parameters of `model` by output error on `segments`, in place.
template <class Model>
OutputErrorFit fit_output_error(Model& model, const DataSet& d, const std::vector<Segment>& segments,
                                const std::vector<double>& scale, const std::vector<std::size_t>& pinned = {},
                                const OutputErrorOptions& options = {}) {
  const OutputErrorProblem<Model> prob = output_error_problem(model, d, segments, scale, pinned, options);
  std::vector<Bound> bounds;
  for (std::size_t j : prob.free) bounds.push_back(prob.info[j].bound);
  OutputErrorFit out;
  out.free = prob.free;
  int sims = 0;
  // The start must simulate (LM's first residual): a model that cannot is an error worth reporting as such.
  bool first = true;
  const LmResult fit = levenberg_marquardt(
      prob.start(), bounds,
      [&](const Eigen::VectorXd& q, Eigen::VectorXd& r) {
        prob.residual(q, r, first);
        if (first) out.cost_start = r.squaredNorm();
        first = false;
        sims += int(segments.size());
      },
      [&](const Eigen::VectorXd& q, const Eigen::VectorXd& r, Eigen::MatrixXd& J) {
        prob.jacobian(q, r, J);
        sims += int(segments.size() * prob.free.size());
      },
      options.lm);
  model = prob.with(fit.p);
  out.cost = fit.cost;
  out.iterations = fit.iterations;
  out.residuals = prob.rows;
  out.standard_error.assign(prob.info.size(), std::numeric_limits<double>::quiet_NaN());
  if (options.standard_errors) sims += add_standard_errors(prob, fit.p, fit.r, fit.J, fit.jacobian_exact, out);
  out.simulations = sims;
  return out;
}

/// Standard errors of `model`'s free parameters where it stands (a fit without them, done).
template <class Model>
OutputErrorFit output_error_standard_errors(const Model& model, const DataSet& d, const std::vector<Segment>& segments,
                                            const std::vector<double>& scale, const std::vector<std::size_t>& pinned = {},
                                            const OutputErrorOptions& options = {}) {
  const OutputErrorProblem<Model> prob = output_error_problem(model, d, segments, scale, pinned, options);
  OutputErrorFit out;
  out.free = prob.free;
  Eigen::VectorXd r;
  prob.residual(prob.start(), r);
  out.cost = out.cost_start = r.squaredNorm();
  out.residuals = prob.rows;
  out.simulations = int(segments.size()) + add_standard_errors(prob, prob.start(), r, Eigen::MatrixXd(), false, out);
  return out;
}

/// Output-error cost (as minimised by fit_output_error) of a model on segments, without fitting;
/// +inf when the model fails to simulate.
template <class Model>
double output_error_cost(const Model& model, const DataSet& d, const std::vector<Segment>& segments,
                         const OutputErrorOptions& options) {
  OutputErrorProblem<Model> prob;
  prob.base = model;
  prob.data = &d;
  prob.segments = segments;
  prob.options = options;
  prob.prepare();
  Eigen::VectorXd r;
  prob.residual(Eigen::VectorXd(), r);
  const double c = r.squaredNorm();
  return std::isfinite(c) ? c : std::numeric_limits<double>::infinity();
}

/// Errors of a model on a data set, in percent (NaN where not applicable):
///   NRMSE = 100 sqrt(sum (z_sim - z)^2 / sum (z - mean_record z)^2) pooled over the segments' samples;
///   force NRMSE (force-driven rigs) = the same for the inverse-model force M a + sum f(z, v) on the
///   filtered motion against the filtered measured force (edges of each record skipped).
struct ModelErrors {
  double train = std::numeric_limits<double>::quiet_NaN();
  double holdout = std::numeric_limits<double>::quiet_NaN();
  double force_train = std::numeric_limits<double>::quiet_NaN();
  double force_holdout = std::numeric_limits<double>::quiet_NaN();
  double sim_force_train = std::numeric_limits<double>::quiet_NaN();    // closed loop: simulated controller force
  double sim_force_holdout = std::numeric_limits<double>::quiet_NaN();
  double residual_rms_train_m = std::numeric_limits<double>::quiet_NaN();
};

struct Evaluation {
  std::vector<SimulatedRecord> simulated;   // every sample of every record
  ModelErrors errors;
};

/// Simulates every record in full (at the evaluation tolerance) and scores train and held-out segments.
template <class Model>
Evaluation evaluate(const Model& model, const DataSet& d, unsigned threads = 2, double rtol = 1e-7,
                    Multistep method = Multistep::adams) {
  Evaluation ev;
  ev.simulated.resize(d.size());
  parallel_for(d.size(), threads, [&](std::size_t r) {
    ev.simulated[r] = simulate_record(model, d, r, all_samples(d.records[r].t.size()), rtol, method);
  });
  auto score = [&](const std::vector<Segment>& segs, double& z_err, double& f_err, double& sim_f_err, double* rms) {
    double ez = 0, nz = 0, ef = 0, nf = 0, es = 0, ns = 0;
    std::size_t count = 0;
    for (const Segment& s : segs) {
      const Record& rec = d.records[s.record];
      const PreparedRecord& p = d.prepared[s.record];
      const auto& sim = ev.simulated[s.record];
      double mean = 0;
      for (std::size_t i = s.begin; i < s.end; ++i) mean += rec.z[i];
      mean /= double(std::max<std::size_t>(1, s.end - s.begin));
      double fmean = 0;
      for (std::size_t i = s.begin; i < s.end; ++i) fmean += p.excitation[i];
      fmean /= double(std::max<std::size_t>(1, s.end - s.begin));
      // the laws' forces along the record (laws with internal states: from their state history)
      const std::vector<double> laws =
          d.drive == Drive::force ? model.total_force_along(rec.t, p.z, p.v) : std::vector<double>(rec.t.size(), 0.0);
      for (std::size_t i = s.begin; i < s.end; ++i) {
        ez += std::pow(sim.z[i] - rec.z[i], 2);
        nz += std::pow(rec.z[i] - mean, 2);
        ++count;
        if (d.closed_loop) {
          es += std::pow(sim.force[i] - p.excitation[i], 2);
          ns += std::pow(p.excitation[i] - fmean, 2);
        }
        if (d.drive == Drive::force && i >= p.edge && i + p.edge < p.z.size()) {
          const double pred = model.M * p.a[i] + laws[i];
          ef += std::pow(pred - p.excitation[i], 2);
          nf += std::pow(p.excitation[i] - fmean, 2);
        }
      }
    }
    if (nz > 0) z_err = 100 * std::sqrt(ez / nz);
    if (nf > 0) f_err = 100 * std::sqrt(ef / nf);
    if (ns > 0) sim_f_err = 100 * std::sqrt(es / ns);
    if (rms && count) *rms = std::sqrt(ez / double(count));
  };
  score(d.train, ev.errors.train, ev.errors.force_train, ev.errors.sim_force_train, &ev.errors.residual_rms_train_m);
  score(d.holdout, ev.errors.holdout, ev.errors.force_holdout, ev.errors.sim_force_holdout, nullptr);
  return ev;
}

}  // namespace nlh
