// Equation error (inverse dynamics): on the filtered signals, the force residual
//   e = drive - M a - sum_laws f(z, v)        (drive = -m a_base, or the force)
// Cheap (no simulation), so it gives initial values and screens candidates.
// Most parameters enter linearly; the few that do not (Stribeck velocity,
// end-stop gap) are handled by the same bounded Levenberg-Marquardt from a few
// data-scaled starts. The Jacobian is by differences on the owning law only,
// which is exact for parameters that enter linearly.
#pragma once
#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "dataset.hpp"
#include "least_squares.hpp"
#include "model.hpp"

namespace nlh {

namespace detail {
/// Force columns of laws with internal states by key (the data and the law's parameter values, see
/// law_force_column): each is an integration along the records, and the fits meet the same values
/// again (a candidate's add and replace trials screen the same grid from the same amplitudes). A
/// column is a deterministic function of its key, so a hit changes no result. Each column keeps the
/// substep counts its integration took on each track (the steps its finite-difference neighbours
/// are integrated on). At most `budget` numbers are held, the oldest dropped first; a copy starts
/// empty; safe on several threads.
class ColumnCache {
 public:
  ColumnCache() = default;
  ColumnCache(const ColumnCache&) {}
  ColumnCache& operator=(const ColumnCache&) {
    std::lock_guard<std::mutex> lock(mutex_);
    columns_.clear(), order_.clear(), held_ = 0;
    return *this;
  }
  struct Entry {
    Eigen::VectorXd column;
    std::vector<StateSteps> steps;   // per track
    std::size_t size() const {       // in doubles
      std::size_t n = std::size_t(column.size());
      for (const StateSteps& s : steps) n += s.size() / 4;
      return n;
    }
  };
  bool find(const std::string& key, Entry& entry) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto hit = columns_.find(key);
    if (hit == columns_.end()) return false;
    entry = hit->second;
    return true;
  }
  void store(const std::string& key, const Entry& entry) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (entry.size() > budget || !columns_.emplace(key, entry).second) return;
    order_.push_back(key);
    held_ += entry.size();
    while (held_ > budget) {
      held_ -= columns_.at(order_.front()).size();
      columns_.erase(order_.front());
      order_.pop_front();
    }
  }

 private:
  static constexpr std::size_t budget = std::size_t(1) << 23;   // doubles (64 MB)
  mutable std::mutex mutex_;
  mutable std::map<std::string, Entry> columns_;
  mutable std::deque<std::string> order_;
  mutable std::size_t held_ = 0;
};
}  // namespace detail

/// Force of a law with internal states at every sample, and the substep counts its states took
/// on each track.
struct StateColumn {
  Eigen::VectorXd force;
  std::vector<StateSteps> steps;
};

/// Samples used by the equation error: a decimated subset of segments, edges skipped. Samples and
/// tracks are fixed once made: the column cache is keyed by their fingerprint, taken then.
struct EquationErrorData {
  struct Sample {
    std::size_t record, index;
    double z, v, a, drive, weight;
    std::size_t track = 0;          // index into tracks (the sample's record)
  };
  /// A record's filtered motion from its first sample to its last used one: a law with internal
  /// states is integrated along it, so its force at a sample has the state history the record gave it.
  struct Track {
    std::size_t record = 0;
    std::vector<double> t, z, v;
  };
  std::vector<Sample> samples;
  std::vector<Track> tracks;
  std::uint64_t fingerprint = 0;       // FNV-1a of the samples' places and the tracks
  detail::ColumnCache state_columns;   // the laws with internal states' columns (law_force_column)
};

namespace detail {
/// FNV-1a of the samples' places and of the tracks' motion: what the columns of laws with internal
/// states depend on in `data`.
inline std::uint64_t fingerprint(const EquationErrorData& data) {
  std::uint64_t hash = 1469598103934665603ull;
  const auto mix = [&](const void* p, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) hash = (hash ^ static_cast<const unsigned char*>(p)[i]) * 1099511628211ull;
  };
  for (const auto& s : data.samples) mix(&s.track, sizeof s.track), mix(&s.index, sizeof s.index);
  for (const auto& tr : data.tracks)
    for (const std::vector<double>* x : {&tr.t, &tr.z, &tr.v}) mix(x->data(), x->size() * sizeof(double));
  return hash;
}

}  // namespace detail

/// Drive force at sample i of record r: -m a_base (base-driven) or the force (force-driven), filtered;
/// 0 for a record simulated undriven (its excitation is its sensor's noise).
inline double drive_force(const DataSet& d, std::size_t r, std::size_t i) {
  if (r < d.drive_of.size() && d.drive_of[r].kind == RecordDrive::none) return 0.0;
  const double e = d.prepared[r].excitation[i];
  return d.drive == Drive::base_acceleration ? -d.m * e : e;
}

namespace detail {
/// The track of record r (made, or lengthened to `end` samples, on first use); its index.
inline std::size_t track_of(const DataSet& d, std::size_t r, std::size_t end, std::vector<EquationErrorData::Track>& tracks) {
  std::size_t k = 0;
  while (k < tracks.size() && tracks[k].record != r) ++k;
  if (k == tracks.size()) tracks.push_back({r, {}, {}, {}});
  EquationErrorData::Track& tr = tracks[k];
  if (tr.t.size() >= end) return k;
  const PreparedRecord& p = d.prepared[r];
  tr.t.assign(d.records[r].t.begin(), d.records[r].t.begin() + long(end));
  tr.z.assign(p.z.begin(), p.z.begin() + long(end));
  tr.v.assign(p.v.begin(), p.v.begin() + long(end));
  return k;
}
}  // namespace detail

/// Each record weighs equally: its residual is divided by the rms of its drive force (of its
/// inertial force m z'' when it is undriven).
/// Samples whose filtered speed is within 3 noise standard deviations of zero are
/// left out: there the mass may be stuck, and a set-valued friction force is then
/// whatever holds it, not what its law gives while sliding.
inline EquationErrorData equation_error_data(const DataSet& d, const std::vector<Segment>& segments,
                                             std::size_t max_samples = 40000) {
  EquationErrorData out;
  std::size_t total = 0;
  for (const Segment& s : segments) total += s.end - s.begin;
  const std::size_t stride = std::max<std::size_t>(1, total / std::max<std::size_t>(1, max_samples));
  for (const Segment& s : segments) {
    const PreparedRecord& p = d.prepared[s.record];
    const std::size_t lo = std::max(s.begin, p.edge), hi = std::min(s.end, p.z.size() - p.edge);
    if (hi <= lo) continue;
    double rms = 0;
    std::size_t count = 0;
    const bool undriven = s.record < d.drive_of.size() && d.drive_of[s.record].kind == RecordDrive::none;
    for (std::size_t i = lo; i < hi; i += stride)
      rms += std::pow(undriven ? d.m * p.a[i] : drive_force(d, s.record, i), 2), ++count;
    rms = std::sqrt(rms / double(std::max<std::size_t>(count, 1)));
    const double w = rms > 0 ? 1.0 / (rms * std::sqrt(double(count))) : 0.0;
    const std::size_t track = detail::track_of(d, s.record, hi, out.tracks);
    for (std::size_t i = lo; i < hi; i += stride)
      if (std::abs(p.v[i]) > 3.0 * p.noise_v)
        out.samples.push_back({s.record, i, p.z[i], p.v[i], p.a[i], drive_force(d, s.record, i), w, track});
  }
  out.fingerprint = detail::fingerprint(out);
  return out;
}

namespace detail {
/// What a column of law `law` depends on, bit for bit: the samples and tracks of `data` (their
/// fingerprint and counts), whether the law is active, and its parameter values.
template <class Model>
std::string state_column_key(const Model& model, std::size_t law, const EquationErrorData& data) {
  std::vector<double> key{double(law), double(data.samples.size()), double(data.tracks.size()),
                          model.active(law) ? 1.0 : 0.0};
  const auto info = model.parameters();
  const auto p = model.values();
  for (std::size_t j = 0; j < info.size(); ++j)
    if (info[j].law == int(law)) key.push_back(p[j]);
  std::string out(reinterpret_cast<const char*>(&data.fingerprint), sizeof data.fingerprint);
  out.append(reinterpret_cast<const char*>(key.data()), key.size() * sizeof(double));
  return out;
}
}  // namespace detail

/// Force of law `law` at every sample (0 when inactive). A law with internal states has them
/// integrated along each record's filtered motion from its start (IdentifiedModel::law_force_along),
/// so its force is the one the measured history gives, not the steady-sliding value; its substep
/// counts go to `column.steps`. With `given` (the counts of another column of the same data), the
/// states are integrated on those steps: a finite-difference neighbour of that column.
template <class Model>
StateColumn law_state_column(const Model& model, std::size_t law, const EquationErrorData& data,
                             const std::vector<StateSteps>* given = nullptr) {
  StateColumn out{Eigen::VectorXd(Eigen::Index(data.samples.size())), {}};
  if (!Model::has_states(law)) {
    model.law_forces(law, data.samples, out.force.data());
    return out;
  }
  const std::string key = given ? std::string() : detail::state_column_key(model, law, data);
  detail::ColumnCache::Entry hit;
  if (!given && data.state_columns.find(key, hit)) return {std::move(hit.column), std::move(hit.steps)};
  std::vector<std::vector<double>> along(data.tracks.size());
  out.steps.resize(data.tracks.size());
  for (std::size_t i = 0; i < data.samples.size(); ++i) {
    const auto& s = data.samples[i];
    const EquationErrorData::Track& tr = data.tracks.at(s.track);
    if (along[s.track].empty())
      along[s.track] = model.law_force_along(law, tr.t, tr.z, tr.v,
                                             given && !given->at(s.track).empty() ? &given->at(s.track) : nullptr,
                                             &out.steps[s.track]);
    out.force[Eigen::Index(i)] = along[s.track].at(s.index);
  }
  if (!given) data.state_columns.store(key, {out.force, out.steps});
  return out;
}

/// Force of law `law` at every sample (law_state_column without its steps).
template <class Model>
Eigen::VectorXd law_force_column(const Model& model, std::size_t law, const EquationErrorData& data) {
  return law_state_column(model, law, data).force;
}

/// Unweighted force residual e_i = drive - M a - sum f of the model at every sample (laws with
/// internal states from their state history along the records, see law_force_column; with
/// `state_columns`, their columns are kept there by law index).
template <class Model>
Eigen::VectorXd force_residual(const Model& model, const EquationErrorData& data,
                               std::map<std::size_t, StateColumn>* state_columns = nullptr) {
  Eigen::VectorXd e(Eigen::Index(data.samples.size()));
  for (std::size_t i = 0; i < data.samples.size(); ++i) {
    const auto& s = data.samples[i];
    e[Eigen::Index(i)] = s.drive - model.M * s.a - model.total_force_without_states(s.z, s.v);
  }
  if (state_columns) state_columns->clear();
  for (std::size_t law = 0; law < Model::law_count; ++law) {
    if (!Model::has_states(law) || !model.active(law)) continue;
    StateColumn column = law_state_column(model, law, data);
    e -= column.force;
    if (state_columns) (*state_columns)[law] = std::move(column);
  }
  return e;
}

/// Which parameters a fit may vary (indices into Model::parameters()).
template <class Model>
std::vector<std::size_t> free_parameters(const Model& model, const std::vector<std::size_t>& pinned = {}) {
  std::vector<std::size_t> out;
  const auto ps = model.parameters();
  for (std::size_t j = 0; j < ps.size(); ++j) {
    if (ps[j].law >= 0 && !model.active(std::size_t(ps[j].law))) continue;
    if (std::find(pinned.begin(), pinned.end(), j) != pinned.end()) continue;
    out.push_back(j);
  }
  return out;
}

/// The shape parameters of one law (indices into Model::parameters()): those a fit starts from a grid.
template <class Model>
std::vector<std::size_t> shape_parameters(const Model& model, std::size_t law) {
  std::vector<std::size_t> out;
  const auto ps = model.parameters();
  for (std::size_t j = 0; j < ps.size(); ++j)
    if (ps[j].law == int(law) && ps[j].shape) out.push_back(j);
  return out;
}

/// Weighted equation-error residual and its Jacobian in the free parameters.
template <class Model>
struct EquationErrorProblem {
  Model base;
  const EquationErrorData* data;
  std::vector<std::size_t> free;
  std::vector<ModelParameter> info;
  // The laws with internal states' force columns at the last residual's parameter values: LM
  // asks for the Jacobian where it last evaluated the residual, and each column is an
  // integration along the records.
  mutable std::vector<double> last_values{};
  mutable std::map<std::size_t, StateColumn> last_state_columns{};

  Model with(const Eigen::VectorXd& q) const { return with_free_values(base, free, q); }
  Eigen::VectorXd start() const { return free_values(base, free); }
  void residual(const Eigen::VectorXd& q, Eigen::VectorXd& r) const {
    const Model m = with(q);
    r = force_residual(m, *data, &last_state_columns);
    last_values = m.values();
    for (std::size_t i = 0; i < data->samples.size(); ++i) r[Eigen::Index(i)] *= data->samples[i].weight;
  }
  void jacobian(const Eigen::VectorXd& q, const Eigen::VectorXd&, Eigen::MatrixXd& J) const {
    const std::size_t N = data->samples.size();
    J.resize(Eigen::Index(N), Eigen::Index(free.size()));
    const Model m0 = with(q);
    std::map<std::size_t, StateColumn> at_q;   // each law's force at q, computed once
    if (m0.values() == last_values) at_q = last_state_columns;
    for (std::size_t k = 0; k < free.size(); ++k) {
      const ModelParameter& par = info[free[k]];
      if (par.law < 0) {  // M: d e / d M = -a
        for (std::size_t i = 0; i < N; ++i) J(Eigen::Index(i), Eigen::Index(k)) = -data->samples[i].a * data->samples[i].weight;
        continue;
      }
      const double x = q[Eigen::Index(k)];
      double h = 1e-6 * std::max(std::abs(x), 1e-12);
      if (x == 0.0) h = 1e-6;  // amplitude parameters enter linearly: any step is exact
      Eigen::VectorXd q1 = q;
      if (par.bound != Bound::any && x - h < 0) q1[Eigen::Index(k)] = x + h; else q1[Eigen::Index(k)] = x + h;
      const Model m1 = with(q1);
      const std::size_t law = std::size_t(par.law);
      if (!at_q.count(law)) at_q[law] = law_state_column(m0, law, *data);
      // on the steps of the column at q, so that the difference is the parameter's effect alone
      const StateColumn& base = at_q[law];
      const Eigen::VectorXd f1 = law_state_column(m1, law, *data, &base.steps).force;
      for (std::size_t i = 0; i < N; ++i)
        J(Eigen::Index(i), Eigen::Index(k)) = -(f1[Eigen::Index(i)] - base.force[Eigen::Index(i)]) / h * data->samples[i].weight;
    }
  }
};

/// Amplitude parameters of `law` whose equation-error column is collinear with another law's
/// (a newly added law's term that an active one already carries): a fit pins them.
template <class Model>
std::vector<std::size_t> collinear_parameters(const Model& m, const EquationErrorData& data, std::size_t law) {
  std::vector<std::size_t> pinned;
  EquationErrorProblem<Model> prob{m, &data, free_parameters(m), m.parameters()};
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
  const Eigen::VectorXd q = prob.start();
  prob.residual(q, r);
  prob.jacobian(q, r, J);
  for (std::size_t a = 0; a < prob.free.size(); ++a) {
    const auto& pa = prob.info[prob.free[a]];
    if (pa.law != int(law) || pa.shape) continue;
    for (std::size_t b = 0; b < prob.free.size(); ++b) {
      if (prob.info[prob.free[b]].law == int(law)) continue;
      const double na = J.col(Eigen::Index(a)).norm(), nb = J.col(Eigen::Index(b)).norm();
      if (na > 0 && nb > 0 && std::abs(J.col(Eigen::Index(a)).dot(J.col(Eigen::Index(b)))) / (na * nb) > 0.995) {
        pinned.push_back(prob.free[a]);
        break;
      }
    }
  }
  return pinned;
}

struct EquationErrorFit {
  double cost = 0.0;                // weighted sum of squares
  double cost_before = 0.0;
  Eigen::MatrixXd J;                // Jacobian at the optimum (free parameters)
  std::vector<std::size_t> free;
};

/// Data-scaled starting values for a shape parameter: fractions of the displacement
/// and of the velocity range (a shape parameter is a length or a velocity scale).
inline std::vector<double> shape_starts(const DataSet& d, const EquationErrorData& data) {
  std::vector<double> az, av;
  for (const auto& s : data.samples) az.push_back(std::abs(s.z)), av.push_back(std::abs(s.v));
  auto q99 = [](std::vector<double>& x) {
    if (x.empty()) return 1.0;
    std::nth_element(x.begin(), x.begin() + long(0.99 * double(x.size() - 1)), x.end());
    return std::max(x[std::size_t(0.99 * double(x.size() - 1))], 1e-12);
  };
  (void)d;
  const double zmax = q99(az), vmax = q99(av);
  return {0.3 * zmax, 0.6 * zmax, 0.85 * zmax, 0.02 * vmax, 0.08 * vmax, 0.25 * vmax};
}

/// Grid of values for a single shape parameter, which is a length or a velocity
/// scale: fractions 0.4 ... 0.95 of the largest |z| (an end-stop gap must lie
/// inside the travel) and a log grid over the sliding speeds, 0.3% ... 30% of
/// the largest |v| (a Stribeck velocity). Both kinds are tried; the wrong kind
/// simply fits badly.
inline std::vector<double> shape_grid(const EquationErrorData& data) {
  std::vector<double> az, av;
  for (const auto& s : data.samples) az.push_back(std::abs(s.z)), av.push_back(std::abs(s.v));
  auto quantile = [](std::vector<double>& x, double q) {
    if (x.empty()) return 1.0;
    const std::size_t k = std::size_t(q * double(x.size() - 1));
    std::nth_element(x.begin(), x.begin() + long(k), x.end());
    return std::max(x[k], 1e-12);
  };
  const double zmax = quantile(az, 0.999), vmax = quantile(av, 0.999);
  std::vector<double> out;
  for (double f : {0.4, 0.55, 0.7, 0.8, 0.9, 0.95}) out.push_back(f * zmax);
  for (double f : {0.003, 0.01, 0.03, 0.1, 0.3}) out.push_back(f * vmax);
  return out;
}

namespace detail {
/// Levenberg-Marquardt on an equation-error problem from its base model (iterations 0: the default).
/// It stops at a relative cost decrease of 1e-6: the equation error only proposes starts for the
/// output error, and a law with internal states pays an integration along the records per evaluation.
template <class Model>
LmResult equation_error_lm(const EquationErrorProblem<Model>& prob, int iterations) {
  std::vector<Bound> bounds;
  for (std::size_t j : prob.free) bounds.push_back(prob.info[j].bound);
  LmOptions o;
  if (iterations > 0) o.max_iterations = iterations;
  o.cost_tolerance = 1e-6;
  return levenberg_marquardt(
      prob.start(), bounds, [&](const Eigen::VectorXd& q, Eigen::VectorXd& r) { prob.residual(q, r); },
      [&](const Eigen::VectorXd& q, const Eigen::VectorXd& r, Eigen::MatrixXd& J) { prob.jacobian(q, r, J); }, o);
}

/// The model at every combination of the data-scaled starts of the shape parameters `shapes`
/// (at most 36 combinations; the model itself when there are none).
template <class Model>
std::vector<Model> shape_start_models(const Model& model, const DataSet& d, const EquationErrorData& data,
                                      const std::vector<std::size_t>& shapes) {
  std::vector<std::vector<double>> grid{{}};
  const auto starts = shape_starts(d, data);
  for (std::size_t k = 0; k < shapes.size(); ++k) {
    std::vector<std::vector<double>> next;
    for (const auto& g : grid)
      for (double s : starts) {
        auto h = g;
        h.push_back(s);
        next.push_back(h);
      }
    grid = next;
    if (grid.size() > 36) grid.resize(36);
  }
  const auto info = model.parameters();
  std::vector<Model> out;
  for (const auto& g : grid) {
    Model start = model;
    for (std::size_t k = 0; k < g.size(); ++k) start.set_value(info[shapes[k]].name, g[k]);
    out.push_back(start);
  }
  return out;
}

/// The `keep` best starts, each screened at its grid point: its shapes held, one Levenberg-Marquardt
/// step in the other free parameters. Where those enter linearly (amplitudes) the step is the
/// least-squares solve of variable projection, one equation error per parameter; iterating in the
/// shapes too costs several times that for a law with internal states, integrated along the
/// records at every evaluation. The starts side by side on the threads; their order decides ties.
template <class Model>
std::vector<Model> screened_starts(const std::vector<Model>& starts, const EquationErrorData& data,
                                   const std::vector<std::size_t>& pinned, const std::vector<std::size_t>& shapes,
                                   std::size_t keep, unsigned threads) {
  std::vector<std::size_t> held = pinned;
  held.insert(held.end(), shapes.begin(), shapes.end());
  std::vector<std::pair<double, Model>> screened(starts.size());
  parallel_for(starts.size(), threads, [&](std::size_t k) {
    const EquationErrorProblem<Model> prob{starts[k], &data, free_parameters(starts[k], held), starts[k].parameters()};
    const LmResult f = equation_error_lm(prob, 1);
    screened[k] = {std::isfinite(f.cost) ? f.cost : std::numeric_limits<double>::infinity(), prob.with(f.p)};
  });
  std::stable_sort(screened.begin(), screened.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Model> out;
  for (std::size_t k = 0; k < screened.size() && k < keep; ++k) out.push_back(screened[k].second);
  return out;
}
}  // namespace detail

/// Fits the free parameters of `model` by equation error, in place. The shape
/// parameters listed in `multistart` are tried from every data-scaled start
/// (a grid over all of them, at most 36 combinations); the best fit is kept.
/// The grid is screened first (detail::screened_starts) and only its best two starts
/// are fitted to convergence. The starts run side by side on `threads`; the result
/// does not depend on their number.
template <class Model>
EquationErrorFit fit_equation_error(Model& model, const DataSet& d, const EquationErrorData& data,
                                    const std::vector<std::size_t>& pinned = {},
                                    const std::vector<std::size_t>& multistart = {}, unsigned threads = 1) {
  const EquationErrorProblem<Model> prob{model, &data, free_parameters(model, pinned), model.parameters()};
  EquationErrorFit best;
  best.free = prob.free;
  {
    Eigen::VectorXd r;
    prob.residual(prob.start(), r);
    best.cost_before = r.squaredNorm();
  }
  std::vector<Model> starts = detail::shape_start_models(model, d, data, multistart);
  if (starts.size() > 2) starts = detail::screened_starts(starts, data, pinned, multistart, 2, threads);
  std::vector<EquationErrorProblem<Model>> problems(starts.size(), prob);
  std::vector<LmResult> fits(starts.size());
  parallel_for(starts.size(), threads, [&](std::size_t k) {
    problems[k].base = starts[k];
    fits[k] = detail::equation_error_lm(problems[k], 0);
  });
  best.cost = std::numeric_limits<double>::infinity();
  std::size_t winner = starts.size();
  for (std::size_t k = 0; k < starts.size(); ++k)
    if (fits[k].cost < best.cost) best.cost = fits[k].cost, winner = k;
  if (winner == starts.size()) return best;
  const LmResult& fit = fits[winner];
  best.J = fit.J;
  if (best.J.size() == 0) problems[winner].jacobian(fit.p, fit.r, best.J);
  model = problems[winner].with(fit.p);
  return best;
}

/// A linear model M z'' + c z' + k z = drive, fitted without differentiating z.
struct LinearStart {
  double M = 0, c = 0, k = 0;      // kg, N s/m, N/m
  bool ok = false;
  std::string failure;             // why there is no linear start (ok == false)
};

/// Linear start by an ARX fit z_n = -a1 z_(n-1) - a2 z_(n-2) + b1 u_(n-1) + b2 u_(n-2) on the
/// filtered z and drive force u of the segments (decimated to about four samples per cutoff
/// period), mapped to continuous time: the discrete poles give the natural frequency and
/// damping, the static gain (b1 + b2) / (1 + a1 + a2) gives 1 / k. Unlike the equation error it
/// needs no derivatives of z, which a filter biases at stick-slip transitions.
inline LinearStart linear_arx_fit(const DataSet& d, const std::vector<Segment>& segments) {
  LinearStart out;
  auto fail = [&](const char* why) { out.failure = why; return out; };
  std::vector<std::array<double, 5>> rows;   // z_n, z_(n-1), z_(n-2), u_(n-1), u_(n-2)
  double T = 0;
  for (const Segment& s : segments) {
    const PreparedRecord& p = d.prepared[s.record];
    const std::size_t stride = std::max<std::size_t>(1, std::size_t(p.fs / (4.0 * p.cutoff_hz)));
    if (T == 0) T = double(stride) * p.dt;
    if (std::abs(double(stride) * p.dt - T) > 1e-6 * T) continue;   // one sampling interval for all rows
    const std::size_t lo = std::max(s.begin, p.edge) + 2 * stride, hi = std::min(s.end, p.z.size() - p.edge);
    for (std::size_t i = lo; i < hi; i += stride)
      rows.push_back({p.z[i], p.z[i - stride], p.z[i - 2 * stride], drive_force(d, s.record, i - stride),
                      drive_force(d, s.record, i - 2 * stride)});
  }
  if (rows.size() < 16) return fail("too few samples for an ARX fit");
  Eigen::MatrixXd A(Eigen::Index(rows.size()), 4);
  Eigen::VectorXd b(Eigen::Index(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    A.row(Eigen::Index(i)) << -r[1], -r[2], r[3], r[4];
    b[Eigen::Index(i)] = r[0];
  }
  // columns of z and force differ by orders of magnitude: solve in unit-norm columns
  const Eigen::VectorXd norm = A.colwise().norm().transpose().cwiseMax(1e-300);
  const Eigen::VectorXd x = (A * norm.cwiseInverse().asDiagonal()).colPivHouseholderQr().solve(b).cwiseQuotient(norm);
  const double a1 = x[0], a2 = x[1], gain = x[2] + x[3], dc = 1 + a1 + a2;
  const std::complex<double> root = std::sqrt(std::complex<double>(a1 * a1 - 4 * a2));
  const std::complex<double> p1 = 0.5 * (-a1 + root), p2 = 0.5 * (-a1 - root);
  if (!(std::abs(p1) < 1 && std::abs(p2) < 1) || (p1.imag() == 0 && (p1.real() <= 0 || p2.real() <= 0)))
    return fail("the ARX poles do not map to a stable oscillator");
  const std::complex<double> s1 = std::log(p1) / T, s2 = std::log(p2) / T;
  const double wn2 = std::real(s1 * s2), two_zeta_wn = -std::real(s1 + s2);
  if (!(gain != 0 && dc / gain > 0 && wn2 > 0))
    return fail("the ARX fit has no positive stiffness");
  out.k = dc / gain;
  out.M = out.k / wn2;
  out.c = std::max(0.0, two_zeta_wn * out.M);
  out.ok = std::isfinite(out.M) && std::isfinite(out.k) && std::isfinite(out.c);
  if (!out.ok) out.failure = "the ARX fit is not finite";
  return out;
}

/// Linear start from the frequency response: on the second half of each segment (Hann
/// window), the DFT of z and of the drive force u at the frequencies where u is strong (at
/// least a tenth of its largest line, at most 20 per record: one line and its distortion for a
/// stepped sine, many for a multisine), and (k - M w^2 + i c w) Z = U solved for M, c, k by
/// least squares, each record's lines weighted equally. Friction appears as equivalent
/// viscous damping, so this start reproduces each record's first harmonic even when the
/// equation error, which leaves out stuck samples, is misled.
inline LinearStart linear_frf_fit(const DataSet& d, const std::vector<Segment>& segments) {
  LinearStart out;
  std::vector<std::array<double, 7>> rows;   // Zr, Zi, Ur, Ui, w, motion |Z|, strongest |U| of the record
  for (const Segment& s : segments) {
    const PreparedRecord& p = d.prepared[s.record];
    const std::size_t lo0 = std::max(p.edge, s.begin + (s.end - s.begin) / 2), hi = std::min(s.end, p.z.size() - p.edge);
    if (hi < lo0 + 16) continue;
    const std::size_t stride = std::max<std::size_t>(1, (hi - lo0) / 2048), n = (hi - lo0) / stride;
    const double T = double(n) * double(stride) * p.dt;
    std::vector<double> z(n), u(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double w = 0.5 * (1 - std::cos(2 * pi * double(i) / double(n)));
      z[i] = w * p.z[lo0 + i * stride];
      u[i] = w * drive_force(d, s.record, lo0 + i * stride);
    }
    std::vector<std::complex<double>> twiddle(n);
    for (std::size_t i = 0; i < n; ++i) twiddle[i] = std::polar(1.0, -2 * pi * double(i) / double(n));
    auto dft = [&](const std::vector<double>& x, std::size_t k) {
      std::complex<double> acc = 0;
      for (std::size_t i = 0; i < n; ++i) acc += x[i] * twiddle[(k * i) % n];
      return acc;
    };
    std::vector<std::pair<double, std::size_t>> lines;   // |U_k|, k (below the filter cutoff)
    for (std::size_t k = 2; k < n / 2 && double(k) / T < p.cutoff_hz; ++k) lines.emplace_back(std::abs(dft(u, k)), k);
    if (lines.empty()) continue;
    std::sort(lines.begin(), lines.end(), std::greater<>());
    const double strongest = lines.front().first;
    const double motion = std::abs(dft(z, lines.front().second));
    for (std::size_t j = 0; j < std::min<std::size_t>(20, lines.size()) && lines[j].first >= 0.1 * strongest; ++j) {
      const std::size_t k = lines[j].second;
      const std::complex<double> Z = dft(z, k), U = dft(u, k);
      rows.push_back({Z.real(), Z.imag(), U.real(), U.imag(), 2 * pi * double(k) / T, motion, strongest});
    }
  }
  // Each record's force equations are divided by its strongest force line and multiplied by its
  // share of the motion: a record where the mass hardly moves (held by friction, z mostly noise)
  // would otherwise demand an infinite stiffness, and it carries little of the output variance.
  double most_motion = 0;
  for (const auto& r : rows) most_motion = std::max(most_motion, r[5]);
  if (rows.size() < 2) {
    out.failure = "too few excited frequencies for a frequency-response fit";
    return out;
  }
  // unknowns x = (k, M, c): real part k Zr - M w^2 Zr - c w Zi = Ur, imaginary k Zi - M w^2 Zi + c w Zr = Ui
  Eigen::MatrixXd A(Eigen::Index(2 * rows.size()), 3);
  Eigen::VectorXd b(Eigen::Index(2 * rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    const double w = r[4], g = r[5] / (std::max(most_motion, 1e-300) * r[6]);
    A.row(Eigen::Index(2 * i)) << g * r[0], -g * w * w * r[0], -g * w * r[1];
    A.row(Eigen::Index(2 * i + 1)) << g * r[1], -g * w * w * r[1], g * w * r[0];
    b[Eigen::Index(2 * i)] = g * r[2];
    b[Eigen::Index(2 * i + 1)] = g * r[3];
  }
  const Eigen::VectorXd norm = A.colwise().norm().transpose().cwiseMax(1e-300);
  const Eigen::VectorXd x = (A * norm.cwiseInverse().asDiagonal()).colPivHouseholderQr().solve(b).cwiseQuotient(norm);
  if (!(x[1] > 0) || !(x[0] > 0) || !x.allFinite()) {
    out.failure = "the frequency response does not give a positive mass and stiffness";
    return out;
  }
  out.k = x[0];
  out.M = x[1];
  out.c = std::max(0.0, x[2]);
  out.ok = true;
  return out;
}

/// rms(drive) / rms(d residual / d parameter): the size of a parameter that would
/// explain the whole drive force; the scale of finite-difference steps in output error.
/// Only M and the active laws' parameters are scaled (an inactive law's are not fitted, and
/// a law with internal states would be integrated along the records for each): the others get 1.
template <class Model>
std::vector<double> parameter_scales(const Model& model, const EquationErrorData& data) {
  Model m = model;
  const auto info = m.parameters();
  std::vector<double> scale(info.size(), 1.0);
  double drive = 0;
  for (const auto& s : data.samples) drive += s.drive * s.drive;
  drive = std::sqrt(drive / double(std::max<std::size_t>(1, data.samples.size())));
  const auto p0 = m.values();
  for (std::size_t j = 0; j < info.size(); ++j) {
    if (info[j].law >= 0 && !m.active(std::size_t(info[j].law))) continue;
    if (info[j].shape) { scale[j] = std::max(std::abs(p0[j]), 1e-12); continue; }
    double col = 0;
    if (info[j].law < 0) {
      for (const auto& s : data.samples) col += s.a * s.a;
    } else {
      Model a = m, b = m;
      auto pa = p0, pb = p0;
      pa[j] = 0.0;
      pb[j] = 1.0;
      a.set_values(pa);
      b.set_values(pb);
      col = (law_force_column(b, std::size_t(info[j].law), data) - law_force_column(a, std::size_t(info[j].law), data)).squaredNorm();
    }
    col = std::sqrt(col / double(std::max<std::size_t>(1, data.samples.size())));
    scale[j] = col > 0 && drive > 0 ? drive / col : std::max(std::abs(p0[j]), 1.0);
  }
  return scale;
}

}  // namespace nlh
