// Closing the loop: fit the starting model from several starts (and say so when
// none explains the data), then in rounds fit every candidate effect in full by
// output error and keep the significant one, dropping terms that have become
// insignificant, until nothing more is significant. The rule (also written into
// the report, see IdentificationLoop::rule):
//   a trial (a candidate added, or - for a law that generalises active terms -
//   put in their place) is significant when its held-out error falls by more
//   than `min_holdout_improvement` AND the training BIC falls,
//   BIC = n_eff ln(cost) + k ln(n_eff), n_eff = residuals / (autocorrelation inflation);
//   of the significant trials of a round the one with the lowest BIC is kept.
// A start that explains less than half of the output variance gets rounds only while they
// rescue it: the loop stops after a round that leaves it failing. A trial is a deterministic
// function of the model it builds on, the candidate and the data, so a candidate met again on
// an unchanged model (the round of the laws with internal states after the others) keeps its trial.
// Every candidate is fitted in full from its best starts; short output-error
// fits only rank the starts (they once vetoed a softening spring a full fit
// accepts). The equation error alone is misled by the filter at velocity
// reversals and does not see effects that act while the mass is stuck
// (Stribeck), so it only proposes starts.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "diagnose.hpp"
#include "equation_error.hpp"
#include "model.hpp"
#include "nonlinear_starts.hpp"
#include "output_error.hpp"

namespace nlh {

struct IdentifyOptions {
  std::vector<std::string> start_laws = default_start_laws();
  std::vector<std::string> candidates;      // empty: every law of the model not in the start
  double min_holdout_improvement = 0.10;    // relative decrease of the held-out error
  double drop_sigmas = 2.0;                 // a law whose amplitudes are all within this many se of 0 is dropped
  int max_effects = 4;                      // rounds of adding effects
  int starts_per_candidate = 2;             // short fits per candidate from its best distinct starts; the best is fitted in full
  double unexplained_ratio = 3.0;           // final residual / noise floor above this: unexplained
  // The start fit failed when its training NRMSE exceeds this (percent): 70.7% = the
  // model explains less than half of the output variance.
  double start_failure_nrmse = 100 * std::sqrt(0.5);
  int start_iterations = 8;                 // short output-error fit refining each start
  double fit_window_min_s = 4;               // output-error fit window: at least this long (the preprocessing sizes it)
  OutputErrorOptions output_error;
  // Short fits (ranking starts) use a shorter, sparser window at a looser tolerance.
  double screen_window_fraction = 0.5;       // of the fit window (at least 2 s)
  std::size_t screen_samples = 600;          // per record
  int screen_iterations = 12;                // short fits of candidates: to convergence, at most this many iterations
  double screen_rtol = 1e-5;
  std::function<void(const std::string&)> progress;   // progress lines during the fits (empty: silent)
  // Laws with internal states (friction with memory) among the default candidates: each of their
  // simulations is a stiff BDF integration, so by default (when_needed) they are candidates from the
  // first round only when the start model's residual surface shows memory (surface_shows_memory),
  // and otherwise only in rounds after the others, if those leave the residual unexplained.
  // Named in `candidates`: always tried.
  enum class MemoryLaws { when_needed, always, never } memory_laws = MemoryLaws::when_needed;
  // When no start explains half of the output in a free run, the starts are fitted again with the
  // records simulated in windows of this many cycles of the fastest record's tone or characteristic
  // frequency, each from the measured state at its start; kept when the best explains half of the
  // output so and its own free runs from starts `shooting_start_spread` of the record's rms apart
  // part by more than half the rms within the record (0 cycles: never).
  double shooting_cycles = 1;
  double shooting_start_spread = 1e-3;
};

struct ParameterEstimate {
  double value = 0, standard_error = std::numeric_limits<double>::quiet_NaN();
};

/// A model fitted by output error, with its errors.
template <class Model>
struct FittedModel {
  Model model;
  ModelErrors errors;
  std::map<std::string, ParameterEstimate> parameters;   // active parameters with standard errors
  std::vector<double> standard_error;                    // per Model::parameters()
  double train_cost = 0;
  std::size_t residuals = 0;
  double inflation = 1;
  int free_count = 0;
  Evaluation evaluation;
  double score_holdout() const {   // the held-out criterion of the acceptance rule
    if (std::isfinite(errors.sim_force_holdout)) return std::hypot(errors.holdout, errors.sim_force_holdout);
    return errors.holdout;
  }
  double score_train() const {     // the training counterpart (start-failure test)
    if (std::isfinite(errors.sim_force_train)) return std::max(errors.train, errors.sim_force_train);
    return errors.train;
  }
};

struct Step {
  int step = 0;                  // loop round
  std::string action;            // "add", "replace" or "drop"
  std::string law;
  std::vector<std::string> replaced;   // action "replace": the active laws switched off
  double screen_reduction_percent = std::numeric_limits<double>::quiet_NaN();   // short output-error cost reduction
  double equation_error_reduction_percent = std::numeric_limits<double>::quiet_NaN();
  double residual_correlation = std::numeric_limits<double>::quiet_NaN();       // force residual vs candidate force
  int starts = 0;                // starts tried (short fits) before the full output-error fit
  int reused_from = 0;           // > 0: this round's trial is the one fitted in that round (same model, candidate, data)
  bool refit = false;
  ModelErrors errors;
  double holdout_score = std::numeric_limits<double>::quiet_NaN();
  double delta_bic = std::numeric_limits<double>::quiet_NaN();
  bool accepted = false;
  std::string decision;
  std::map<std::string, ParameterEstimate> parameters;
};

/// One start of the starting model, refined by a short output-error fit.
struct StartTrial {
  std::string name;
  double initial_nrmse_percent = std::numeric_limits<double>::quiet_NaN();     // as started, rms over records, short window
  double short_fit_nrmse_percent = std::numeric_limits<double>::quiet_NaN();   // after the short fit
  bool chosen = false;
};

template <class Model>
struct Identification {
  FittedModel<Model> before, after;
  std::vector<std::string> effects_added, terms_dropped;
  std::vector<Step> steps;
  std::vector<StartTrial> starts;
  bool start_fit_failed = false;     // even the final model explains less than half the output variance
  std::string start_fit_failure;     // why (empty when the start fit succeeded)
  Diagnosis diagnosis_before, diagnosis_after;
  ResidualSurface surface_before, surface_after;   // restoring-force surfaces of the training residual
  bool unexplained_residual = false;
  std::string rule;
  std::vector<std::string> notes;
  double seconds = 0;
  long simulations = 0;
  double shooting_horizon_s = 0;     // > 0: every record was simulated in windows this long (DataSet)
};

namespace detail {
template <class Model>
std::map<std::string, ParameterEstimate> estimates(const Model& m, const std::vector<double>& se) {
  std::map<std::string, ParameterEstimate> out;
  const auto info = m.parameters();
  const auto p = m.values();
  for (std::size_t j = 0; j < info.size(); ++j)
    if (info[j].law < 0 || m.active(std::size_t(info[j].law)))
      out[info[j].name] = {p[j], j < se.size() ? se[j] : std::numeric_limits<double>::quiet_NaN()};
  return out;
}
/// Uncentred correlation (cosine): a constant candidate force (an offset) must
/// correlate with a constant residual, which a centred correlation cannot show.
inline double correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const double n = a.norm() * b.norm();
  return n > 0 ? a.dot(b) / n : 0.0;
}
/// 'v' if parameter j is a linear damping coefficient (its law's force is p v), 'z' if a
/// linear stiffness (p z), 0 otherwise: how a linear start maps onto the start laws.
template <class Model>
char linear_term(const Model& model, std::size_t j) {
  const auto info = model.parameters();
  if (info[j].law < 0 || info[j].shape) return 0;
  Model m = model;
  auto p = m.values();
  for (std::size_t i = 0; i < info.size(); ++i)
    if (info[i].law == info[j].law && !info[i].shape) p[i] = 0.0;
  p[j] = 1.0;
  m.set_values(p);
  const std::size_t law = std::size_t(info[j].law);
  m.set_active(law, true);
  bool is_v = true, is_z = true;
  for (const auto& zv : {std::array<double, 2>{0.3, 0.7}, std::array<double, 2>{-1.1, 0.2}, std::array<double, 2>{0.5, -2.0}}) {
    const double f = m.law_force(law, zv[0], zv[1]);
    is_v = is_v && std::abs(f - zv[1]) <= 1e-12;
    is_z = is_z && std::abs(f - zv[0]) <= 1e-12;
  }
  return is_v ? 'v' : is_z ? 'z' : 0;
}
inline std::string num_text(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", x);
  return b;
}
inline std::string percent(double fraction) {
  char b[32];
  std::snprintf(b, sizeof b, "%+.1f%%", 100 * fraction);
  return b;
}
}  // namespace detail

/// The identification loop on one data set; identify() below runs it.
template <class Model>
class IdentificationLoop {
 public:
  IdentificationLoop(const DataSet& d, const IdentifyOptions& o) : d_(d), o_(o), clock0_(std::chrono::steady_clock::now()) {
    out_.notes = d.notes;
    if (d.train.empty()) throw InvalidParameter("no training data");
    resolve_laws();
    make_windows();
    ee_ = equation_error_data(d, d.train);
    if (ee_.samples.size() < 16) throw InvalidParameter("too few moving samples to identify from (the mass hardly moves)");
    hold_mass_if_undriven();
  }

  Identification<Model> run() {
    out_.rule = rule();
    FittedModel<Model> current = fit_start();
    // a nonlinear start already holds effects: "before" is the best linear start, so the report
    // compares the model with and without them
    out_.before = linear_start_ ? *linear_start_ : current;
    out_.diagnosis_before = diagnose(out_.before.model, d_, out_.before.evaluation, nullptr, o_.output_error.threads);
    // the residual's shape is read before any candidate is fitted: the user sees what is proposed
    out_.surface_before = residual_surface(out_.before.model, d_, ee_);
    say("start model residual surface: " + describe(out_.surface_before));
    gate_memory_laws(linear_start_ ? residual_surface(current.model, d_, ee_) : out_.surface_before);
    int round = 1;
    bool added = run_rounds(round, current);
    if (try_deferred_memory_laws(current)) added = run_rounds(++round, current) || added;
    // no effect added: test the start terms now (done after every accepted round otherwise)
    if (!added) drop_insignificant(round, current);
    out_.after = current;
    // no step accepted: the final model is the start model, already diagnosed
    const bool changed = linear_start_ || std::any_of(out_.steps.begin(), out_.steps.end(), [](const Step& s) { return s.accepted; });
    out_.diagnosis_after = changed ? diagnose(current.model, d_, current.evaluation, nullptr, o_.output_error.threads)
                                   : out_.diagnosis_before;
    out_.surface_after = changed ? residual_surface(current.model, d_, ee_) : out_.surface_before;
    out_.unexplained_residual = out_.diagnosis_after.residual_to_noise > o_.unexplained_ratio;
    check_fit_failure(out_.before, current);
    const auto names = Model::law_names();
    for (std::size_t i = 0; i < Model::law_count; ++i) {
      const bool in_start = std::find(start_.begin(), start_.end(), i) != start_.end();
      if (current.model.active(i) && !in_start) out_.effects_added.push_back(names[i]);
      if (!current.model.active(i) && in_start) out_.terms_dropped.push_back(names[i]);
    }
    out_.seconds = elapsed();
    out_.simulations = simulations_;
    out_.shooting_horizon_s = d_.shooting_horizon_s;
    return std::move(out_);
  }

 private:
  struct Trial {
    Step step;
    FittedModel<Model> fit;
    std::vector<std::size_t> pinned;
    bool fitted = false;
    bool standard_errors = false;  // trial fits skip them; added to those that pass the error tests
  };
  // A start for a candidate: the model and what distinguishes it from the others
  // (its family - current output-error values or the whole equation-error model - and shape value).
  struct CandidateStart {
    Model model;
    int family = 0;
    double shape = 0;
    double cost = 0;
    bool costed = false;   // cost already known on the screen window (a probe's final cost)
  };

  DataSet d_;   // a copy: the loop may choose the records' shooting horizon
  const IdentifyOptions& o_;
  Identification<Model> out_;
  std::vector<std::size_t> start_, candidates_;
  std::vector<Segment> fit_segments_, screen_segments_;
  EquationErrorData ee_;
  std::vector<std::size_t> pinned_;   // parameters held at their value (collinear with others)
  std::size_t start_count_ = 0;       // starts of the start model
  std::vector<std::size_t> deferred_; // laws with internal states held back (see gate_memory_laws)
  std::string memory_verdict_;        // what the start model's residual surface says of memory
  bool memory_admitted_by_surface_ = false;  // laws with states are candidates because that surface shows memory
  std::optional<FittedModel<Model>> linear_start_;   // the best linear start, when a nonlinear start was chosen
  // Trials by (current model, pinned parameters, candidate): a fit is a deterministic function of
  // these and the data set, so a round that meets the same ones again reuses them.
  std::map<std::string, std::vector<Trial>> trial_cache_;
  std::atomic<long> simulations_{0};
  std::chrono::steady_clock::time_point clock0_;
  std::mutex progress_mutex_;

  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock0_).count(); }
  void say(const std::string& line) {
    if (!o_.progress) return;
    char t[32];
    std::snprintf(t, sizeof t, "[%6.1f s] ", elapsed());
    std::lock_guard<std::mutex> lock(progress_mutex_);
    o_.progress(t + line);
  }
  std::string law_name(std::size_t i) const { return Model::law_names()[i]; }

  void resolve_laws() {
    const auto names = Model::law_names();
    for (const std::string& n : o_.start_laws) {
      const int i = Model::law_index(n);
      if (i < 0) throw InvalidParameter("model: unknown law '" + n + "'");
      start_.push_back(std::size_t(i));
    }
    if (o_.candidates.empty()) {
      for (std::size_t i = 0; i < names.size(); ++i)
        if (std::find(start_.begin(), start_.end(), i) == start_.end()) candidates_.push_back(i);
    } else {
      for (const std::string& n : o_.candidates) {
        const int i = Model::law_index(n);
        if (i < 0) throw InvalidParameter("candidates: unknown law '" + n + "'");
        candidates_.push_back(std::size_t(i));
      }
    }
  }

  /// Undriven records (a free decay, a release test) obey M z'' + f(z, z') = 0 at any common
  /// scale of M and the forces: a fit could shrink them all towards zero. M is held at the mass.
  void hold_mass_if_undriven() {
    if (!d_.undriven()) return;
    pinned_.push_back(0);   // M
    out_.notes.push_back("M held at " + detail::num_text(d_.m) + " kg: no record is driven beyond its noise, and a "
                         "free motion fixes only the forces' ratios to the mass (every force parameter is per " +
                         detail::num_text(d_.m) + " kg of moving mass; give the mass with --mass-kg)");
  }

  /// Rounds from `round` on (at most max_effects of them); true if one kept a trial.
  bool run_rounds(int& round, FittedModel<Model>& current) {
    bool added = false;
    for (const int last = round + o_.max_effects; round < last && run_round(round, current); ++round) {
      added = true;
      drop_insignificant(round, current);
      if (fit_failing(current)) {
        say(give_up_note());
        out_.notes.push_back(give_up_note());
        break;
      }
      regate_memory_laws(round, current);
    }
    return added;
  }
  /// Laws with internal states admitted by the start model's residual stay candidates only while
  /// the current model's residual still shows memory: what looked like memory may have been the
  /// effect just added (a steep force read in coarse cells). Held back again, they are still tried
  /// after the other rounds if those leave the residual unexplained.
  void regate_memory_laws(int round, const FittedModel<Model>& current) {
    if (!memory_admitted_by_surface_) return;
    const ResidualSurface surface = residual_surface(current.model, d_, ee_);
    if (surface_shows_memory(surface)) return;
    memory_admitted_by_surface_ = false;
    hold_back_memory_laws();
    if (deferred_.empty()) return;
    memory_verdict_ = "the residual after round " + std::to_string(round) + " shows no memory (the travel since the "
                      "last velocity reversal explains " + detail::num_text(100 * surface.hysteresis_share) +
                      "% of the scatter in the cells of its residual surface with the sign of hysteresis)";
    out_.notes.push_back("held back again: " + deferred_names() + " (laws with internal states; " + memory_verdict_ + ")");
    say(out_.notes.back());
  }
  /// The start-failure test (check_fit_failure) on a model of the loop.
  bool fit_failing(const FittedModel<Model>& fm) const { return start_error(fm) > o_.start_failure_nrmse; }
  std::string give_up_note() const {
    return "the loop stopped: after a round the model still explains less than half of the output variance (a "
           "missing effect strong enough to make the start fail explains at least half of it once added)";
  }

  /// The laws with internal states are held back from the default candidates (auto) unless the
  /// start model's residual surface shows memory; never: always held back.
  void gate_memory_laws(const ResidualSurface& surface) {
    using ML = IdentifyOptions::MemoryLaws;
    if (!o_.candidates.empty()) return;
    const bool memory = surface_shows_memory(surface);
    memory_verdict_ = std::string("the start model's residual ") + (memory ? "shows" : "shows no") +
                      " memory (the travel since the last velocity reversal explains " +
                      detail::num_text(100 * surface.hysteresis_share) + "% of the scatter in the cells of its residual "
                      "surface with the sign of hysteresis, " + detail::num_text(100 * surface.lag_share) + "% with a lag's; "
                      "threshold " + detail::num_text(100 * surface.options.memory_share) + "%, by chance " +
                      detail::num_text(100 * surface.history_chance) + "%)";
    if (o_.memory_laws == ML::always || (memory && o_.memory_laws == ML::when_needed)) {
      memory_admitted_by_surface_ = o_.memory_laws == ML::when_needed;
      out_.notes.push_back(std::string("laws with internal states are candidates") +
                           (o_.memory_laws == ML::always ? " (always, by the options); " : ": ") + memory_verdict_);
      return;
    }
    hold_back_memory_laws();
    if (o_.memory_laws == ML::never && !deferred_.empty()) {
      out_.notes.push_back("not tried: " + deferred_names() + " (laws with internal states; never, by the options; " +
                           memory_verdict_ + ")");
      deferred_.clear();
    }
  }
  /// Moves the laws with internal states from the candidates to the held-back list.
  void hold_back_memory_laws() {
    std::vector<std::size_t> kept;
    for (std::size_t c : candidates_) (Model::has_states(c) ? deferred_ : kept).push_back(c);
    candidates_ = kept;
  }
  /// After the rounds without them: the held-back laws with internal states become candidates
  /// when the residual is still unexplained (true: more rounds are due).
  bool try_deferred_memory_laws(const FittedModel<Model>& current) {
    if (deferred_.empty()) return false;
    if (fit_failing(current)) {
      out_.notes.push_back("not tried: " + deferred_names() + " (laws with internal states; the model without them "
                           "explains less than half of the output variance: the fit failed)");
      deferred_.clear();
      return false;
    }
    const Diagnosis g = diagnose(current.model, d_, current.evaluation);
    const std::string left = g.noise_floor_unknown.empty()
                                 ? detail::num_text(g.residual_to_noise) + " x the noise floor (unexplained above " +
                                       detail::num_text(o_.unexplained_ratio) + ")"
                                 : "a residual that cannot be compared with the noise floor: " + g.noise_floor_unknown;
    const std::string why = memory_verdict_ + "; the model without them leaves " + left;
    const bool tried = g.residual_to_noise > o_.unexplained_ratio;
    out_.notes.push_back((tried ? "tried after the laws without states: " : "not tried: ") + deferred_names() +
                         " (laws with internal states; " + why + ")");
    say(out_.notes.back());
    if (tried) candidates_.insert(candidates_.end(), deferred_.begin(), deferred_.end());
    deferred_.clear();
    return tried;
  }
  std::string deferred_names() const {
    std::string names;
    for (std::size_t c : deferred_) names += (names.empty() ? "" : ", ") + law_name(c);
    return names;
  }

  void make_windows() {
    // output-error fit window: as long as the preprocessing found the record's response needs
    // (cycles of its tone or slowest substantial component), not the whole of a long record
    std::vector<Segment> fit_segments;
    for (const Segment& s : d_.train) {
      const PreparedRecord& p = d_.prepared[s.record];
      const double window = std::max(o_.fit_window_min_s, p.fit_window_s);
      Segment f = s;
      const std::size_t len = std::size_t(window * p.fs);
      if (f.end - f.begin > len) f.end = f.begin + len;
      fit_segments.push_back(f);
    }
    {
      double full = 0, used = 0;
      for (std::size_t k = 0; k < d_.train.size(); ++k)
        full += double(d_.train[k].end - d_.train[k].begin), used += double(fit_segments[k].end - fit_segments[k].begin);
      if (used < full)
        out_.notes.push_back("output-error fits use the first " + std::to_string(int(std::round(100 * used / full))) +
                             "% of the training samples (" + std::to_string(int(d_.preprocessing.fit_window_cycles)) +
                             " cycles of each record's tone or slowest substantial response component, at least " +
                             std::to_string(int(std::max(o_.fit_window_min_s, d_.preprocessing.fit_window_min_s))) +
                             " s per record), decimated to at most " + std::to_string(o_.output_error.max_fit_samples) +
                             " samples per record; errors are computed on every sample");
    }
    fit_segments_ = fit_segments;
    screen_segments_ = shortened(fit_segments_, o_.screen_window_fraction, 2.0);
  }
  /// The first `fraction` of each segment, at least `min_s` seconds.
  std::vector<Segment> shortened(const std::vector<Segment>& segments, double fraction, double min_s) const {
    std::vector<Segment> out;
    for (const Segment& f : segments) {
      Segment s = f;
      const std::size_t len = std::max(std::size_t(min_s * d_.prepared[f.record].fs), std::size_t(fraction * double(f.end - f.begin)));
      if (s.end - s.begin > len) s.end = s.begin + len;
      out.push_back(s);
    }
    return out;
  }
  OutputErrorOptions short_options(int iterations, unsigned threads) const {
    OutputErrorOptions s = o_.output_error;
    s.max_fit_samples = o_.screen_samples;
    s.lm.max_iterations = iterations;
    s.lm.broyden_every = std::min(iterations, 4);
    s.rtol = std::max(o_.screen_rtol, o_.output_error.rtol);
    s.steps_end_on_drive_samples = false;   // ranking starts needs no order at the drive's samples
    s.standard_errors = false;
    s.threads = threads;
    return s;
  }
  /// Short output-error fit in place; returns its cost (+inf when the model cannot be simulated).
  double short_fit(Model& m, const std::vector<Segment>& segments, const std::vector<std::size_t>& pin,
                   const OutputErrorOptions& so) {
    try {
      const OutputErrorFit f = fit_output_error(m, d_, segments, parameter_scales(m, ee_), pin, so);
      simulations_ += f.simulations;
      return f.cost;
    } catch (const IntegrationError&) {
      return std::numeric_limits<double>::infinity();
    }
  }

  /// A short fit on the screen window. Undriven records have no drive to hold the phase of a free
  /// run, so a model a little off loses it within the window: the fit grows from the records' start.
  double screen_fit(Model& m, const std::vector<std::size_t>& pin, const OutputErrorOptions& so) {
    if (grows_from_start()) grow_from_start(m, screen_segments_, pin, so);
    return short_fit(m, screen_segments_, pin, so);
  }
  /// Free runs of undriven records (shooting windows start from the records' own states).
  bool grows_from_start() const { return d_.undriven() && !(d_.shooting_horizon_s > 0); }
  /// Short fits on windows from the records' start, doubling from four cycles of the fastest
  /// record's characteristic frequency to half of `segments`.
  void grow_from_start(Model& m, const std::vector<Segment>& segments, const std::vector<std::size_t>& pin,
                       const OutputErrorOptions& so) {
    double fastest_hz = 0, longest_s = 0;
    for (const Segment& s : segments) {
      const PreparedRecord& p = d_.prepared[s.record];
      fastest_hz = std::max(fastest_hz, p.characteristic_hz);
      longest_s = std::max(longest_s, double(s.end - s.begin) / p.fs);
    }
    if (!(fastest_hz > 0)) return;
    for (double window_s = 4 / fastest_hz; window_s < 0.5 * longest_s; window_s *= 2)
      short_fit(m, shortened(segments, 0.0, window_s), pin, so);
  }

  /// Full output-error fit on the fit window and evaluation on every sample. Without standard
  /// errors (a trial that may be rejected), add_standard_errors completes it when it is kept.
  FittedModel<Model> refit(Model m, const std::vector<std::size_t>& pin, unsigned threads, bool standard_errors = true) {
    if (grows_from_start()) grow_from_start(m, fit_segments_, pin, short_options(o_.screen_iterations, threads));   // as in screen_fit
    OutputErrorOptions oe = o_.output_error;
    oe.threads = threads;
    oe.standard_errors = standard_errors;
    const OutputErrorFit fit = fit_output_error(m, d_, fit_segments_, parameter_scales(m, ee_), pin, oe);
    simulations_ += fit.simulations + long(d_.size());
    FittedModel<Model> fm;
    fm.model = m;
    fm.standard_error = fit.standard_error;
    fm.parameters = detail::estimates(m, fit.standard_error);
    fm.train_cost = fit.cost;
    fm.residuals = fit.residuals;
    fm.inflation = fit.autocorrelation_inflation;
    fm.free_count = int(fit.free.size());
    fm.evaluation = evaluate(m, d_, threads, 1e-7, o_.output_error.method);
    fm.errors = fm.evaluation.errors;
    return fm;
  }
  void add_standard_errors(FittedModel<Model>& fm, const std::vector<std::size_t>& pin) {
    OutputErrorOptions oe = o_.output_error;
    const OutputErrorFit f = output_error_standard_errors(fm.model, d_, fit_segments_, parameter_scales(fm.model, ee_), pin, oe);
    simulations_ += f.simulations;
    fm.standard_error = f.standard_error;
    fm.parameters = detail::estimates(fm.model, f.standard_error);
    fm.inflation = f.autocorrelation_inflation;
  }
  static double bic_delta(const FittedModel<Model>& a, const FittedModel<Model>& b) {
    const double n = double(a.residuals) / std::max(1.0, a.inflation);
    return n * std::log(b.train_cost / a.train_cost) + double(b.free_count - a.free_count) * std::log(n);
  }
  /// The law a trial adds (or puts in place of others) has no amplitude beyond drop_sigmas
  /// standard errors: the drop rule's Wald test, applied before the law is kept, so that
  /// a gain a law of negligible size brings (fitting noise at the floor) is not an effect.
  bool trial_amplitudes_insignificant(const Trial& t) const {
    if (!t.standard_errors) return false;  // not judged: the trial failed the error tests already
    const auto names = Model::law_names();
    const auto it = std::find(names.begin(), names.end(), t.step.law);
    return it != names.end() && amplitudes_insignificant(t.fit, std::size_t(it - names.begin()));
  }
  /// Every amplitude of the law within drop_sigmas standard errors of zero (or at zero).
  bool amplitudes_insignificant(const FittedModel<Model>& fm, std::size_t law) const {
    const auto info = fm.model.parameters();
    const auto p = fm.model.values();
    bool any = false;
    for (std::size_t j = 0; j < info.size(); ++j) {
      if (info[j].law != int(law) || info[j].shape) continue;
      if (std::find(pinned_.begin(), pinned_.end(), j) != pinned_.end()) continue;
      any = true;
      const double se = fm.standard_error[j];
      if (!(std::abs(p[j]) <= o_.drop_sigmas * (std::isfinite(se) ? se : 0.0)) && p[j] != 0.0) return false;
    }
    return any;
  }
  std::vector<std::size_t> collinear(const Model& m, std::size_t law) const { return collinear_parameters(m, ee_, law); }

  // ---- the starting model ----
  Model start_structure() const {
    Model m;
    m.m = d_.m;
    m.M = d_.m;
    for (std::size_t i : start_) m.set_active(i, true);
    return m;
  }
  /// The starts: equation error; a linear ARX fit mapped to M and the start laws' linear
  /// damping and stiffness; the metadata prior M = m (base-driven rig of known mass). The
  /// start laws' other parameters come from the equation error with those held.
  std::vector<std::pair<std::string, Model>> start_models() {
    const Model s0 = start_structure();
    std::vector<std::size_t> shapes;
    for (std::size_t i : start_) for (std::size_t j : shape_parameters(s0, i)) shapes.push_back(j);
    std::vector<std::pair<std::string, Model>> out;
    Model ee = s0;
    fit_equation_error(ee, d_, ee_, pinned_, shapes, o_.output_error.threads);
    out.emplace_back("equation error", ee);
    const LinearStart frf = linear_frf_fit(d_, d_.train);   // whole records: more steady-state cycles
    if (frf.ok) {
      std::vector<std::size_t> held;
      out.emplace_back("linear frequency response", with_linear(s0, frf, held));
    } else {
      out_.notes.push_back("no frequency-response start: " + frf.failure);
    }
    const LinearStart lin = linear_arx_fit(d_, fit_segments_);
    if (lin.ok) {
      std::vector<std::size_t> held;
      Model m = with_linear(s0, lin, held);
      fit_equation_error(m, d_, ee_, held, shapes, o_.output_error.threads);
      out.emplace_back("linear ARX", m);
    } else {
      out_.notes.push_back("no linear ARX start: " + lin.failure);
    }
    if (d_.drive == Drive::base_acceleration && d_.mass_known) {
      Model m = s0;
      m.M = d_.m;
      fit_equation_error(m, d_, ee_, {0}, shapes, o_.output_error.threads);
      out.emplace_back("mass prior M = m", m);
    }
    if (d_.undriven())
      for (auto& [name, m] : out) m = at_mass_scale(m);
    return out;
  }
  /// The model with M = m and every force amplitude scaled with it: the same free motion.
  Model at_mass_scale(Model m) const {
    const double factor = d_.m / m.M;
    const auto info = m.parameters();
    auto p = m.values();
    for (std::size_t j = 0; j < info.size(); ++j)
      if (info[j].law < 0 || !info[j].shape) p[j] *= factor;
    m.set_values(p);
    return m;
  }
  /// The start structure with M and its first linear damping and stiffness terms from a
  /// linear fit (other amplitudes zero); `held` gets their indices.
  static Model with_linear(const Model& s0, const LinearStart& lin, std::vector<std::size_t>& held) {
    Model m = s0;
    m.M = lin.M;
    held = {0};
    bool have_c = false, have_k = false;
    for (std::size_t j : free_parameters(m)) {
      const char kind = detail::linear_term(m, j);
      if ((kind == 'v' && have_c) || (kind == 'z' && have_k) || kind == 0) continue;
      auto p = m.values();
      p[j] = kind == 'v' ? lin.c : lin.k;
      m.set_values(p);
      (kind == 'v' ? have_c : have_k) = true;
      held.push_back(j);
    }
    return m;
  }
  /// Short fits of every start on the screen window (the starts side by side on the threads);
  /// the best, fitted in full.
  FittedModel<Model> fit_start() {
    const auto starts = start_models();
    start_count_ = starts.size();
    // each fit spreads its Jacobian over the threads too: the last start does not run on one core alone
    const OutputErrorOptions so = short_options(o_.start_iterations, o_.output_error.threads);
    std::vector<Model> fitted(starts.size());
    std::vector<double> initial(starts.size()), cost(starts.size());
    parallel_for(starts.size(), o_.output_error.threads, [&](std::size_t k) {
      fitted[k] = starts[k].second;
      say("start " + starts[k].first + ": short output-error fit");
      initial[k] = output_error_cost(fitted[k], d_, screen_segments_, so);
      cost[k] = screen_fit(fitted[k], pinned_, so);
    });
    double best_cost = std::numeric_limits<double>::infinity();
    Model best = starts.front().second;
    std::size_t chosen = 0;
    for (std::size_t k = 0; k < starts.size(); ++k) {
      out_.starts.push_back({starts[k].first, short_window_nrmse(initial[k]), short_window_nrmse(cost[k]), false});
      if (cost[k] < best_cost || k == 0) best_cost = cost[k], best = fitted[k], chosen = out_.starts.size() - 1;
    }
    say("start model: full output-error fit");
    FittedModel<Model> fm = refit(best, pinned_, o_.output_error.threads);
    if (start_error(fm) > o_.start_failure_nrmse) {
      say("start model explains less than half the output variance: trying harder, with nonlinear starts too");
      auto harder_starts = starts;
      const std::size_t linear = starts.size();
      for (auto& p : nonlinear_starts(start_structure(), d_, ee_, candidates_, pinned_, {}, o_.output_error.threads))
        harder_starts.emplace_back(p.name, p.model);
      start_count_ = harder_starts.size();
      auto [harder, index] = fit_start_growing(harder_starts);
      if (start_error(harder) < start_error(fm)) {
        if (index - (out_.starts.size() - harder_starts.size()) >= linear) {
          linear_start_ = fm;
          note_nonlinear_start(harder.model);
        }
        fm = harder, chosen = index;
      }
      if (start_error(fm) > o_.start_failure_nrmse) try_shooting(harder_starts, linear, fm, chosen);
    }
    out_.starts[chosen].chosen = true;
    return fm;
  }
  /// A free run that no model can follow (chaos) tests no model. Every start fitted again with the
  /// records simulated in shooting windows; kept when the best explains half of the output so and
  /// its own free run cannot be followed (free_run_parting), otherwise the free runs stand.
  void try_shooting(const std::vector<std::pair<std::string, Model>>& starts, std::size_t linear,
                    FittedModel<Model>& fm, std::size_t& chosen) {
    double fastest_hz = 0;
    for (const Segment& s : d_.train)
      fastest_hz = std::max({fastest_hz, d_.prepared[s.record].characteristic_hz, d_.prepared[s.record].f0});
    if (!(fastest_hz > 0) || !(o_.shooting_cycles > 0) || d_.closed_loop) return;
    d_.shooting_horizon_s = o_.shooting_cycles / fastest_hz;
    // windows are independent of each other: the whole training part is fitted (the fit window
    // holds a free run to the cycles it needs to converge)
    const auto free_run_windows = std::make_pair(fit_segments_, screen_segments_);
    fit_segments_ = d_.train;
    screen_segments_ = shortened(fit_segments_, o_.screen_window_fraction, 2.0);
    say("no start explains half of the output in a free run: the starts on shooting windows of " +
        detail::num_text(d_.shooting_horizon_s) + " s");
    const OutputErrorOptions so = short_options(o_.start_iterations, o_.output_error.threads);
    std::vector<Model> fitted(starts.size());
    std::vector<double> cost(starts.size());
    parallel_for(starts.size(), o_.output_error.threads, [&](std::size_t k) {
      fitted[k] = starts[k].second;
      cost[k] = short_fit(fitted[k], screen_segments_, pinned_, so);
    });
    const std::size_t first = out_.starts.size();
    std::size_t best = 0, best_linear = 0;
    for (std::size_t k = 0; k < starts.size(); ++k) {
      out_.starts.push_back({starts[k].first + ", shooting windows", std::numeric_limits<double>::quiet_NaN(),
                             short_window_nrmse(cost[k]), false});
      if (cost[k] < cost[best]) best = k;
      if (k < linear && cost[k] < cost[best_linear]) best_linear = k;
    }
    FittedModel<Model> shot = refit(fitted[best], pinned_, o_.output_error.threads);
    const double parting = start_error(shot) <= o_.start_failure_nrmse ? free_run_parting(shot.model) : 0.0;
    if (!(parting > 0.5)) {
      d_.shooting_horizon_s = 0;
      std::tie(fit_segments_, screen_segments_) = free_run_windows;
      say("shooting windows not used: the best start " +
          (start_error(shot) > o_.start_failure_nrmse ? std::string("explains less than half of them either")
                                                       : "follows the records in a free run"));
      return;
    }
    if (best >= linear) linear_start_ = refit(fitted[best_linear], pinned_, o_.output_error.threads);
    else linear_start_.reset();
    out_.notes.push_back("records simulated in shooting windows of " + detail::num_text(d_.shooting_horizon_s) +
                         " s (" + detail::num_text(o_.shooting_cycles) + " cycle(s) at " + detail::num_text(fastest_hz) +
                         " Hz), each from the measured state at its start, and fitted on the whole training part: no "
                         "start explained half of the output in a free run, and the model fitted so parts from itself by " +
                         detail::num_text(100 * parting) + "% of the rms within the record when started " +
                         detail::num_text(o_.shooting_start_spread) + " of the rms apart (no model can follow its free run)");
    say(out_.notes.back());
    if (best >= linear) note_nonlinear_start(shot.model);
    fm = shot, chosen = first + best;
  }
  /// The rms difference, over the second half of each training record and relative to its rms,
  /// between two free runs of `model` from starts shooting_start_spread of the rms apart
  /// (the largest over records; +inf when a free run fails).
  double free_run_parting(const Model& model) const {
    double worst = 0;
    for (const Segment& s : d_.train) {
      const std::size_t r = s.record;
      const PreparedRecord& p = d_.prepared[r];
      DataSet free_run = d_;
      free_run.shooting_horizon_s = 0;
      const auto idx = all_samples(d_.records[r].t.size());
      try {
        const double dz = o_.shooting_start_spread * p.z_rms;
        const SimulatedRecord a = simulate_span(model, free_run, r, d_.drive_of[r], idx, p.z_start, p.v_start, 1e-7, o_.output_error.method);
        const SimulatedRecord b = simulate_span(model, free_run, r, d_.drive_of[r], idx, p.z_start + dz, p.v_start, 1e-7, o_.output_error.method);
        double e = 0;
        for (std::size_t i = idx.size() / 2; i < idx.size(); ++i) e += std::pow(a.z[i] - b.z[i], 2);
        worst = std::max(worst, std::sqrt(e / double(idx.size() - idx.size() / 2)) / std::max(p.z_rms, 1e-300));
      } catch (const IntegrationError&) {
        return std::numeric_limits<double>::infinity();
      }
    }
    return worst;
  }
  /// The start model holds laws beyond the start laws: say which, and why.
  void note_nonlinear_start(const Model& m) {
    std::string laws;
    for (std::size_t i = 0; i < Model::law_count; ++i)
      if (m.active(i) && std::find(start_.begin(), start_.end(), i) == start_.end()) laws += (laws.empty() ? "" : ", ") + law_name(i);
    if (laws.empty()) return;   // a proposal that kept only start laws: a start like the others
    out_.notes.push_back("the start model has " + laws + " beyond the start laws: no linear start explained half of "
                         "the output variance, and of the nonlinear starts the equation error proposed this one did "
                         "best by output error");
    say(out_.notes.back());
  }
  /// A short-window cost as an NRMSE in percent, rms over the records.
  double short_window_nrmse(double cost) const { return 100 * std::sqrt(cost / double(screen_segments_.size())); }
  /// After the loop: a model that still explains less than half of the output variance means
  /// the fit failed (a strong missing effect may make the start miss it; the loop then adds it).
  void check_fit_failure(const FittedModel<Model>& start, const FittedModel<Model>& final_fit) {
    if (start_error(final_fit) <= o_.start_failure_nrmse) return;
    out_.start_fit_failed = true;
    char why[600];
    std::snprintf(why, sizeof why,
                  "the start model (best of %zu starts, each also fitted on growing windows) leaves a training NRMSE "
                  "of %.1f%% pooled and %.1f%% averaged over records, and the final model %.1f%% and %.1f%% (both > "
                  "%.1f%%: less than half of the output variance explained); the effects and residual listed are "
                  "not a diagnosis",
                  start_count_, start.score_train(), record_averaged_nrmse(start), final_fit.score_train(),
                  record_averaged_nrmse(final_fit), o_.start_failure_nrmse);
    out_.start_fit_failure = why;
    out_.unexplained_residual = false;
    say("start fit failed");
  }
  /// The start-failure measure: the smaller of the pooled training NRMSE (dominated by the
  /// records that move most) and the rms over training records of each record's NRMSE (normalised by at
  /// least DataSet::motion_floor_m: a record held by friction does not count as thousands of percent). A
  /// linear start on a strongly hardening rig misses the jump of the resonant record (pooled
  /// error above 100%) yet explains the other records: that is a missing effect, not a failed fit.
  double start_error(const FittedModel<Model>& fm) const { return std::min(fm.score_train(), record_averaged_nrmse(fm)); }
  double record_averaged_nrmse(const FittedModel<Model>& fm) const {
    double sum = 0;
    const double floor = d_.motion_floor_m(d_.train);
    for (const Segment& s : d_.train) {
      const auto& z = d_.records[s.record].z;
      const auto& sim = fm.evaluation.simulated[s.record].z;
      double mean = 0, e = 0, v = 0;
      for (std::size_t i = s.begin; i < s.end; ++i) mean += z[i];
      mean /= double(std::max<std::size_t>(1, s.end - s.begin));
      for (std::size_t i = s.begin; i < s.end; ++i) e += std::pow(sim[i] - z[i], 2), v += std::pow(z[i] - mean, 2);
      v = std::max(v, double(s.end - s.begin) * floor * floor);
      sum += v > 0 ? e / v : 1.0;
    }
    return 100 * std::sqrt(sum / double(std::max<std::size_t>(1, d_.train.size())));
  }
  /// Trying harder: every start fitted on short windows first (an eighth, a quarter, half
  /// of the fit window), growing, so a start far off cannot lose track of a long record.
  std::pair<FittedModel<Model>, std::size_t> fit_start_growing(const std::vector<std::pair<std::string, Model>>& starts) {
    const OutputErrorOptions so = short_options(o_.start_iterations, o_.output_error.threads);
    std::vector<Model> fitted(starts.size());
    std::vector<double> cost(starts.size());
    parallel_for(starts.size(), o_.output_error.threads, [&](std::size_t k) {
      fitted[k] = starts[k].second;
      for (double fraction : {0.125, 0.25, 0.5, 1.0}) {
        say("start " + starts[k].first + ": short fit on " + std::to_string(int(100 * fraction)) + "% of the fit window");
        short_fit(fitted[k], shortened(fit_segments_, fraction, 0.5), pinned_, so);
      }
      cost[k] = output_error_cost(fitted[k], d_, screen_segments_, so);
    });
    double best_cost = std::numeric_limits<double>::infinity();
    Model best = starts.front().second;
    std::size_t chosen = out_.starts.size();
    for (std::size_t k = 0; k < starts.size(); ++k) {
      out_.starts.push_back({starts[k].first + ", growing windows", std::numeric_limits<double>::quiet_NaN(),
                             short_window_nrmse(cost[k]), false});
      if (cost[k] < best_cost) best_cost = cost[k], best = fitted[k], chosen = out_.starts.size() - 1;
    }
    return {refit(best, pinned_, o_.output_error.threads), chosen};
  }

  // ---- rounds: every candidate fitted in full, the significant one kept ----
  bool run_round(int round, FittedModel<Model>& current) {
    std::vector<std::size_t> todo;
    for (std::size_t c : candidates_) if (!current.model.active(c)) todo.push_back(c);
    if (todo.empty()) return false;
    // equation-error baseline of the current structure (the candidates' equation-error starts build on it)
    Model base = current.model;
    const EquationErrorFit base_fit = fit_equation_error(base, d_, ee_, pinned_);
    const double screen_base = output_error_cost(current.model, d_, screen_segments_, short_options(1, o_.output_error.threads));
    const unsigned threads = o_.output_error.threads;
    // every candidate fit also spreads its simulations over the threads: when the others are done,
    // the last candidate's fit does not run on one core alone
    const unsigned inner = threads;
    std::vector<std::vector<Trial>> results(todo.size());
    std::vector<std::size_t> fresh;   // indices into todo of the candidates not tried on this model yet
    for (std::size_t k = 0; k < todo.size(); ++k)
      if (!reuse_trials(round, todo[k], current, results[k])) fresh.push_back(k);
    say("round " + std::to_string(round) + ": " + std::to_string(fresh.size()) + " candidates, each fitted in full" +
        (fresh.size() < todo.size() ? " (" + std::to_string(todo.size() - fresh.size()) +
                                          " more unchanged since an earlier round: their trials reused)"
                                    : std::string()));
    parallel_for(fresh.size(), threads, [&](std::size_t i) {
      const std::size_t k = fresh[i];
      results[k] = try_candidate(round, todo[k], current, base, base_fit.cost, screen_base, inner);
      say("round " + std::to_string(round) + ": " + law_name(todo[k]) + " done");
    });
    for (std::size_t k : fresh) trial_cache_[trial_key(todo[k], current)] = results[k];
    std::vector<Trial> trials;
    for (auto& r : results) for (auto& t : r) trials.push_back(std::move(t));
    std::stable_sort(trials.begin(), trials.end(), [](const Trial& a, const Trial& b) {
      return a.step.screen_reduction_percent > b.step.screen_reduction_percent;
    });
    complete_passing_trials(trials, current);
    const int best = decide(trials, current);
    for (const Trial& t : trials) out_.steps.push_back(t.step);
    if (best < 0) return false;
    say("round " + std::to_string(round) + ": " + trials[std::size_t(best)].step.decision);
    current = trials[std::size_t(best)].fit;
    pinned_ = trials[std::size_t(best)].pinned;
    if (!trials[std::size_t(best)].standard_errors) add_standard_errors(current, pinned_);
    out_.steps[out_.steps.size() - trials.size() + std::size_t(best)].parameters = current.parameters;
    return true;
  }

  /// The cache key of candidate c's trials on `current`: its active laws, parameter values
  /// (bit for bit) and the pinned parameters.
  std::string trial_key(std::size_t c, const FittedModel<Model>& current) const {
    std::string key = std::to_string(c) + ':';
    for (std::size_t i = 0; i < Model::law_count; ++i) key += current.model.active(i) ? '1' : '0';
    for (double x : current.model.values()) {
      char b[sizeof x];
      std::memcpy(b, &x, sizeof x);
      key.append(b, sizeof b);
    }
    for (std::size_t j : pinned_) key += ',' + std::to_string(j);
    return key;
  }
  /// The trials of candidate c fitted in an earlier round on the same model, renumbered to
  /// this round (false: none).
  bool reuse_trials(int round, std::size_t c, const FittedModel<Model>& current, std::vector<Trial>& out) const {
    const auto hit = trial_cache_.find(trial_key(c, current));
    if (hit == trial_cache_.end()) return false;
    out = hit->second;
    for (Trial& t : out) {
      if (t.step.reused_from == 0) t.step.reused_from = t.step.step;
      t.step.step = round;
    }
    return true;
  }

  /// The full fits of one candidate: added from its best starts, and - if it generalises
  /// active laws (its `replaces`) - put in their place.
  std::vector<Trial> try_candidate(int round, std::size_t c, const FittedModel<Model>& current, const Model& base,
                                   double base_cost, double screen_base, unsigned threads) {
    Trial add;
    add.step.step = round;
    add.step.action = "add";
    add.step.law = law_name(c);
    Model m = base;
    m.set_active(c, true);
    add.pinned = pinned_;
    for (std::size_t j : collinear(m, c)) add.pinned.push_back(j);
    const auto shapes = shape_parameters(m, c);
    Model ee_best = m;
    const EquationErrorFit f = fit_equation_error(ee_best, d_, ee_, add.pinned, shapes, threads);
    add.step.equation_error_reduction_percent = base_cost > 0 ? 100 * (1.0 - f.cost / base_cost) : 0.0;
    add.step.residual_correlation = detail::correlation(force_residual(current.model, ee_), law_force_column(ee_best, c, ee_));
    const auto starts = candidate_starts(c, current.model, m, ee_best, add.pinned, shapes, threads);
    double best_cost = 0;
    const Model best = best_short_fit(starts, add.pinned, threads, add.step, best_cost);
    add.step.screen_reduction_percent = screen_base > 0 ? 100 * (1.0 - best_cost / screen_base) : 0.0;
    say("round " + std::to_string(round) + ": " + add.step.law + " full fit");
    std::string failure;
    try {
      add.fit = refit(best, add.pinned, threads, false);
      add.fitted = true;
    } catch (const IntegrationError& e) {
      failure = e.what();
    }
    std::vector<Trial> out;
    if (add.fitted) record_fit(add, current);
    else add.step.decision = "rejected: the refitted model fails to simulate (" + failure + ")";
    out.push_back(add);
    if (auto replace = try_replace(round, c, add, current, base, threads)) out.push_back(std::move(*replace));
    return out;
  }
  /// Short fits (to convergence on the short window) from the best distinct starts pick the
  /// start of the one full fit: near its optimum already, the full fit needs few iterations.
  Model best_short_fit(const std::vector<CandidateStart>& starts, const std::vector<std::size_t>& pin, unsigned threads,
                       Step& step, double& best_cost) {
    // the starts side by side on the threads (each fit's Jacobian on them too)
    const OutputErrorOptions so = short_options(o_.screen_iterations, threads);
    const std::size_t n = std::min(starts.size(), std::size_t(std::max(1, o_.starts_per_candidate)));
    std::vector<Model> fitted(n);
    std::vector<double> cost(n);
    parallel_for(n, threads, [&](std::size_t s) {
      fitted[s] = starts[s].model;
      cost[s] = screen_fit(fitted[s], pin, so);
    });
    best_cost = std::numeric_limits<double>::infinity();
    Model best = starts.front().model;
    for (std::size_t s = 0; s < n; ++s) {
      ++step.starts;
      if (s == 0 || cost[s] < best_cost) best_cost = cost[s], best = fitted[s];
    }
    return best;
  }
  void record_fit(Trial& t, const FittedModel<Model>& current) const {
    t.step.refit = true;
    t.step.errors = t.fit.errors;
    t.step.holdout_score = t.fit.score_holdout();
    t.step.delta_bic = bic_delta(current, t.fit);
    t.step.parameters = t.fit.parameters;
  }
  /// The candidate in place of the active laws it generalises, its starts searched afresh with
  /// those laws off (beside them its amplitudes may have been pinned as collinear: a law with
  /// memory slides as Coulomb friction does), its added fit (if it simulated) with those laws off one more start.
  std::optional<Trial> try_replace(int round, std::size_t c, const Trial& add, const FittedModel<Model>& current,
                                   const Model& base, unsigned threads) {
    Trial rep;
    rep.step.step = add.step.step;
    rep.step.law = add.step.law;
    rep.step.action = "replace";
    rep.step.screen_reduction_percent = add.step.screen_reduction_percent;
    Model now = current.model, m = base, from_add = add.fit.model;
    for (const std::string& name : Model::replaces(c)) {
      const int i = Model::law_index(name);
      if (i < 0 || !now.active(std::size_t(i))) continue;
      for (Model* x : {&now, &m, &from_add}) x->set_active(std::size_t(i), false);
      rep.step.replaced.push_back(name);
    }
    if (rep.step.replaced.empty()) return std::nullopt;
    say("round " + std::to_string(round) + ": " + add.step.law + " in place of the laws it generalises");
    m.set_active(c, true);
    rep.pinned = pinned_;
    for (std::size_t j : collinear(m, c)) rep.pinned.push_back(j);
    const auto shapes = shape_parameters(m, c);
    Model ee_best = m;
    fit_equation_error(ee_best, d_, ee_, rep.pinned, shapes, threads);
    auto starts = candidate_starts(c, now, m, ee_best, rep.pinned, shapes, threads);
    if (add.fitted) starts.push_back({from_add, 2, 0, output_error_cost(from_add, d_, screen_segments_, short_options(1, threads))});
    std::stable_sort(starts.begin(), starts.end(), [](const CandidateStart& a, const CandidateStart& b) { return a.cost < b.cost; });
    double best_cost = 0;
    const Model best = best_short_fit(starts, rep.pinned, threads, rep.step, best_cost);
    try {
      rep.fit = refit(best, rep.pinned, threads, false);
    } catch (const IntegrationError& e) {
      rep.step.decision = std::string("rejected: the refitted model fails to simulate (") + e.what() + ")";
      return rep;
    }
    rep.fitted = true;
    record_fit(rep, current);
    return rep;
  }
  /// Output-error starts for candidate c, best first by the short-window cost, at most one per
  /// (family, shape value) and the later ones differing from the first in shape (or, without a
  /// shape parameter, in family). Family 0: the current output-error values with the candidate's
  /// equation-error parameters; family 1: the whole equation-error model (better when the
  /// current fit sits in a poor local minimum the missing effect pushed it into). A law with one
  /// shape parameter also starts from every point of a data-scaled grid of that shape
  /// (amplitudes by equation error at each): the equation error is biased by the filter where
  /// the candidate matters most (velocity reversals, displacement extremes).
  std::vector<CandidateStart> candidate_starts(std::size_t c, const Model& current, const Model& m, const Model& ee_best,
                                               const std::vector<std::size_t>& pin,
                                               const std::vector<std::size_t>& shapes, unsigned threads) {
    const auto info = m.parameters();
    auto with_candidate = [&](const Model& from_ee) {
      Model s0 = current;
      s0.set_active(c, true);
      auto p = s0.values();
      const auto pe = from_ee.values();
      for (std::size_t j = 0; j < info.size(); ++j)
        if (info[j].law == int(c)) p[j] = pe[j];
      s0.set_values(p);
      return s0;
    };
    auto shape_of = [&](const Model& x) { return shapes.size() == 1 ? x.values()[shapes[0]] : 0.0; };
    std::vector<CandidateStart> starts{{with_candidate(ee_best), 0, shape_of(ee_best), 0}, {ee_best, 1, shape_of(ee_best), 0}};
    if (shapes.size() == 1) {
      const std::vector<double> grid = shape_grid(ee_);
      std::vector<Model> at(grid.size(), m);   // the grid's fits side by side on the threads
      std::vector<std::size_t> pin_g = pin;
      pin_g.push_back(shapes[0]);
      parallel_for(grid.size(), threads, [&](std::size_t k) {
        at[k].set_value(info[shapes[0]].name, grid[k]);
        fit_equation_error(at[k], d_, ee_, pin_g);
      });
      for (std::size_t k = 0; k < grid.size(); ++k) {
        starts.push_back({with_candidate(at[k]), 0, grid[k], 0});
        starts.push_back({at[k], 1, grid[k], 0});
      }
    }
    probe_invisible_amplitudes(c, current, m, pin, shapes, starts, threads);
    const OutputErrorOptions so = short_options(1, 1);   // the starts side by side on the threads
    parallel_for(starts.size(), threads, [&](std::size_t k) {
      CandidateStart& s = starts[k];
      if (s.costed) return;
      s.cost = output_error_cost(s.model, d_, screen_segments_, so);
      simulations_ += long(screen_segments_.size());
    });
    std::stable_sort(starts.begin(), starts.end(), [](const CandidateStart& a, const CandidateStart& b) { return a.cost < b.cost; });
    std::vector<CandidateStart> out;
    for (const CandidateStart& s : starts) {
      if (!std::isfinite(s.cost) && !out.empty()) continue;
      const bool distinct = out.empty() || (shapes.size() == 1 ? std::abs(std::log(s.shape / out.front().shape)) > std::log(1.5)
                                                                : s.family != out.front().family);
      if (distinct) out.push_back(s);
    }
    return out;
  }
  /// A shape start whose amplitudes the equation error left at zero (an effect it cannot see)
  /// gets one output-error step in those amplitudes alone: otherwise every shape value scores
  /// the same and the grid picks nothing.
  void probe_invisible_amplitudes(std::size_t c, const Model& current, const Model& m, const std::vector<std::size_t>& pin,
                                  const std::vector<std::size_t>& shapes, std::vector<CandidateStart>& starts,
                                  unsigned threads) {
    std::vector<std::size_t> amplitudes, others;
    const auto info = m.parameters();
    for (std::size_t j = 0; j < info.size(); ++j) {
      const bool free_amp = info[j].law == int(c) && !info[j].shape && std::find(pin.begin(), pin.end(), j) == pin.end();
      (free_amp ? amplitudes : others).push_back(j);
    }
    if (shapes.size() != 1 || amplitudes.empty()) return;
    OutputErrorOptions probe = short_options(1, 1);   // the starts side by side on the threads
    probe.lm.broyden_every = 0;
    const auto scale = parameter_scales(m, ee_);
    parallel_for(starts.size(), threads, [&](std::size_t k) {
      CandidateStart& s = starts[k];
      const auto p = s.model.values();
      bool zero = true;
      for (std::size_t j : amplitudes) zero = zero && p[j] == 0.0;
      if (!zero || s.family != 0 || s.model.M != current.M) return;   // only the current-values variants
      try {
        const OutputErrorFit f = fit_output_error(s.model, d_, screen_segments_, scale, others, probe);
        simulations_ += f.simulations;
        s.cost = std::isfinite(f.cost) ? f.cost : std::numeric_limits<double>::infinity();
        s.costed = true;   // the probe ran on the screen window with the ranking's options
      } catch (const IntegrationError&) {
      }
    });
  }

  /// The held-out and BIC parts of the significance rule.
  bool passes_error_tests(const Trial& t, const FittedModel<Model>& current) const {
    const double gain = 1.0 - t.step.holdout_score / current.score_holdout();
    return gain > o_.min_holdout_improvement && t.step.delta_bic < 0;
  }
  /// The Wald part needs the standard errors that trial fits skip: computed for the trials
  /// that pass the error tests (a few per round).
  void complete_passing_trials(std::vector<Trial>& trials, const FittedModel<Model>& current) {
    for (Trial& t : trials) {
      if (!t.fitted || t.standard_errors || !passes_error_tests(t, current)) continue;
      add_standard_errors(t.fit, t.pinned);
      t.standard_errors = true;
      t.step.parameters = t.fit.parameters;
    }
  }
  /// Decides a round: which trials are significant, which one is kept (index, or -1).
  int decide(std::vector<Trial>& trials, const FittedModel<Model>& current) const {
    int best = -1;
    std::vector<char> significant(trials.size(), 0);
    for (std::size_t k = 0; k < trials.size(); ++k) {
      const Trial& t = trials[k];
      if (!t.fitted) continue;
      significant[k] = passes_error_tests(t, current) && !trial_amplitudes_insignificant(t);
      if (significant[k] && (best < 0 || t.step.delta_bic < trials[std::size_t(best)].step.delta_bic)) best = int(k);
    }
    const int added_beside = best;
    best = prefer_replacement(trials, significant, best);
    for (std::size_t k = 0; k < trials.size(); ++k) {
      Step& st = trials[k].step;
      if (!trials[k].fitted) continue;
      char buf[300];
      std::snprintf(buf, sizeof buf, "held-out error %s, training BIC %+.1f; full fit from the best of %d start(s)%s",
                    detail::percent(st.holdout_score / current.score_holdout() - 1.0).c_str(), st.delta_bic, st.starts,
                    st.reused_from > 0 ? (", fitted in round " + std::to_string(st.reused_from) + " on the same model").c_str() : "");
      std::string what = st.action == "replace" ? "replaced " : "added: ";
      if (st.action == "replace") {
        for (std::size_t i = 0; i < st.replaced.size(); ++i) what += (i ? " and " : "") + st.replaced[i];
        what += " by " + st.law + ": ";
      }
      st.accepted = int(k) == best;
      st.decision = st.accepted ? what + buf
                    : int(k) == added_beside ? std::string("rejected: the laws it generalises do not earn their place "
                                                           "beside it (against its replacement, as an added effect "
                                                           "must; ") + buf + ")"
                    : significant[k] ? std::string("rejected: another trial has a lower BIC (") + buf + ")"
                    : trial_amplitudes_insignificant(trials[k])
                        ? std::string("rejected: its amplitudes are all within ") + detail::num_text(o_.drop_sigmas) +
                              " standard errors of zero (" + buf + ")"
                        : std::string("rejected: not significant (") + buf + ")";
    }
    return best;
  }

  /// A law kept beside the laws it generalises (action "add") must beat its own significant
  /// replacement trial by the acceptance rule (held-out error down by min_holdout_improvement and
  /// a lower BIC), as any effect added to the replacement would; otherwise the replacement is kept.
  int prefer_replacement(const std::vector<Trial>& trials, const std::vector<char>& significant, int best) const {
    if (best < 0 || trials[std::size_t(best)].step.action != "add") return best;
    const Step& a = trials[std::size_t(best)].step;
    for (std::size_t k = 0; k < trials.size(); ++k) {
      const Step& r = trials[k].step;
      if (!significant[k] || r.action != "replace" || r.law != a.law) continue;
      const bool earns = 1.0 - a.holdout_score / r.holdout_score > o_.min_holdout_improvement && a.delta_bic < r.delta_bic;
      return earns ? best : int(k);
    }
    return best;
  }

  /// Drops every active law whose amplitudes are all within drop_sigmas standard errors of
  /// zero, unless the held-out error then worsens by more than half the acceptance margin.
  void drop_insignificant(int round, FittedModel<Model>& current) {
    for (std::size_t law = 0; law < Model::law_count; ++law) {
      if (!current.model.active(law) || !amplitudes_insignificant(current, law)) continue;
      Step st;
      st.step = round;
      st.action = "drop";
      st.law = law_name(law);
      Model m = current.model;
      m.set_active(law, false);
      say("round " + std::to_string(round) + ": refit without " + st.law);
      FittedModel<Model> fm;
      try {
        fm = refit(m, pinned_, o_.output_error.threads);
      } catch (const IntegrationError& e) {
        st.decision = std::string("kept: the model without it fails to simulate (") + e.what() + ")";
        out_.steps.push_back(st);
        continue;
      }
      st.refit = true;
      st.starts = 1;
      st.errors = fm.errors;
      st.holdout_score = fm.score_holdout();
      st.delta_bic = bic_delta(current, fm);
      st.parameters = fm.parameters;
      st.accepted = fm.score_holdout() <= current.score_holdout() * (1.0 + 0.5 * o_.min_holdout_improvement);
      st.decision = st.accepted ? "dropped: every amplitude within " + detail::num_text(o_.drop_sigmas) +
                                      " standard errors of zero and the held-out error does not worsen (" +
                                      detail::percent(st.holdout_score / current.score_holdout() - 1.0) + ")"
                                : "kept: its amplitude is insignificant but removing it worsens the held-out error (" +
                                      detail::percent(st.holdout_score / current.score_holdout() - 1.0) + ")";
      if (st.accepted) current = std::move(fm);
      out_.steps.push_back(st);
    }
  }

  std::string rule() const {
    char r[1600];
    std::snprintf(r, sizeof r,
                  "the start model is the best of several starts (equation error, linear frequency response, linear ARX, mass prior) by a short "
                  "output-error fit, fitted in full (on growing windows when it explains less than half the output variance). The fit "
                  "failed when the final model's training NRMSE exceeds %.1f%% both pooled and averaged over records "
                  "(less than half the output variance explained): then its effects are not a diagnosis. In each round every candidate is "
                  "fitted in full by output error (from the best of short fits from its %d best distinct starts), and, "
                  "if it generalises active laws, also in their place; a trial is significant when its held-out error falls "
                  "by more than %.0f%%, the training BIC (n_eff ln cost + k ln n_eff, n_eff = residuals / "
                  "autocorrelation inflation) falls and some amplitude of its law lies beyond %.1f standard errors "
                  "of zero; the significant trial with the lowest BIC is kept (a law added beside "
                  "the laws it generalises only if it beats its replacement trial by this rule); after every "
                  "round a law whose amplitudes are all within %.1f standard errors of zero is dropped unless the "
                  "held-out error worsens by more than %.0f%%; rounds repeat until no trial is significant; the "
                  "residual is unexplained when its rms exceeds %.1f times the noise floor after the loop",
                  o_.start_failure_nrmse, o_.starts_per_candidate, 100 * o_.min_holdout_improvement, o_.drop_sigmas,
                  o_.drop_sigmas, 50 * o_.min_holdout_improvement, o_.unexplained_ratio);
    return std::string(r) + "; laws with internal states (friction with memory, each simulation a stiff integration) "
                            "are candidates from the first round when the start model's residual grows with the travel "
                            "since the last velocity reversal at the same (z, z'), as hysteresis makes it (at least " +
           detail::num_text(100 * ResidualSurfaceOptions{}.memory_share) +
           "% of the scatter inside the cells of its residual surface, twice what chance gives and " +
           detail::num_text(ResidualSurfaceOptions{}.memory_over_lag) + " times what it explains with the opposite "
           "sign, a lag's), and stay "
           "candidates while the residual after each accepted round still does; otherwise, or once held back again, "
           "they are tried, in further rounds, only if the rounds without them leave the residual unexplained; "
           "when after a round the model still explains less than half of the output variance (the failure test "
           "above), the loop stops there and laws with internal states are not tried; a candidate met again on the "
           "same model (same laws, values and pinned parameters) keeps its earlier trial, which a refit would repeat";
  }
};

/// Fits and closes the loop on a prepared data set. Model is an IdentifiedModel<Laws...>.
template <class Model = DefaultModel<>>
Identification<Model> identify(const DataSet& d, const IdentifyOptions& o = {}) {
  return IdentificationLoop<Model>(d, o).run();
}

}  // namespace nlh
