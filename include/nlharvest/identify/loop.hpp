// Closing the loop: fit the starting model, drop starting terms the data shows
// absent, then repeatedly add the candidate effect that best explains the
// residual, refit everything by output error, and keep it only if it is
// significant. The rule (also written into the report):
//   a candidate is kept when its held-out error (NRMSE; closed loop: the rms of
//   the position and simulated-force NRMSE) falls by more than
//   `min_holdout_improvement` (default 10%) AND the training BIC falls,
//   BIC = n_eff ln(cost) + k ln(n_eff), n_eff = residuals / (autocorrelation inflation).
// Starting terms are tested for absence at the end, on the final model.
// Every candidate is screened by a short output-error fit (a few Levenberg-
// Marquardt iterations with Broyden updates, on a shorter and sparser window,
// from the best of its equation-error starts; shape parameters from a
// data-scaled grid); the best `refit_per_step` by that screen are refitted in
// full. The equation error alone is misled by the filter at velocity reversals
// and does not see effects that act while the mass is stuck (Stribeck).
#pragma once
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "diagnose.hpp"
#include "equation_error.hpp"
#include "model.hpp"
#include "output_error.hpp"

namespace nlh {

struct IdentifyOptions {
  std::vector<std::string> start_laws = default_start_laws();
  std::vector<std::string> candidates;      // empty: every law of the model not in the start
  double min_holdout_improvement = 0.10;    // relative decrease of the held-out error
  double drop_sigmas = 2.0;                 // a start law whose amplitudes are all within this many se of 0 is dropped
  int refit_per_step = 2;                   // full refits per round, of the best-screened candidates
  double runner_up_fraction = 0.7;
  int max_effects = 4;
  // short output-error cost reduction for a candidate to be refitted in full: the
  // acceptance needs 10% off the held-out NRMSE (19% off its square), so a
  // candidate whose short fit takes less than 5% off the training cost is not worth a full fit
  double min_screen_reduction = 0.05;
  double unexplained_ratio = 3.0;           // final residual / noise floor above this: unexplained
  double fit_window_cycles = 25;            // output-error fit uses at most this many excitation cycles ...
  double fit_window_min_s = 4;               // ... but at least this long, of each training segment
  OutputErrorOptions output_error;
  // Screening: every candidate gets a short output-error fit on a shorter,
  // sparser window of the training records at a looser tolerance.
  double screen_window_fraction = 0.5;       // of the fit window (at least 2 s)
  std::size_t screen_samples = 600;          // per record
  int screen_iterations = 4;
  double screen_rtol = 1e-5;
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
};

struct Step {
  int step = 0;                  // loop round (0: dropping starting terms)
  std::string action;            // "add" or "drop"
  std::string law;
  double screen_reduction_percent = std::numeric_limits<double>::quiet_NaN();   // short output-error cost reduction
  double equation_error_reduction_percent = std::numeric_limits<double>::quiet_NaN();
  double residual_correlation = std::numeric_limits<double>::quiet_NaN();       // force residual vs candidate force
  bool refit = false;
  ModelErrors errors;
  double holdout_score = std::numeric_limits<double>::quiet_NaN();
  double delta_bic = std::numeric_limits<double>::quiet_NaN();
  bool accepted = false;
  std::string decision;
  std::map<std::string, ParameterEstimate> parameters;
};

template <class Model>
struct Identification {
  FittedModel<Model> before, after;
  std::vector<std::string> effects_added, terms_dropped;
  std::vector<Step> steps;
  Diagnosis diagnosis_before, diagnosis_after;
  bool unexplained_residual = false;
  std::string rule;
  std::vector<std::string> notes;
  double seconds = 0;
  long simulations = 0;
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
}  // namespace detail

/// Fits and closes the loop on a prepared data set. Model is an IdentifiedModel<Laws...>.
template <class Model = DefaultModel<>>
Identification<Model> identify(const DataSet& d, const IdentifyOptions& o = {}) {
  const auto clock0 = std::chrono::steady_clock::now();
  Identification<Model> out;
  out.notes = d.notes;
  if (d.train.empty()) throw InvalidParameter("no training data");
  const auto names = Model::law_names();
  std::vector<std::size_t> start, candidates;
  for (const std::string& n : o.start_laws) {
    const int i = Model::law_index(n);
    if (i < 0) throw InvalidParameter("model: unknown law '" + n + "'");
    start.push_back(std::size_t(i));
  }
  if (o.candidates.empty()) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (std::find(start.begin(), start.end(), i) == start.end()) candidates.push_back(i);
  } else {
    for (const std::string& n : o.candidates) {
      const int i = Model::law_index(n);
      if (i < 0) throw InvalidParameter("candidates: unknown law '" + n + "'");
      candidates.push_back(std::size_t(i));
    }
  }

  // output-error fit window: as long as the preprocessing found the record's response needs
  // (cycles of its tone or slowest substantial component), not the whole of a long record
  std::vector<Segment> fit_segments;
  for (const Segment& s : d.train) {
    const PreparedRecord& p = d.prepared[s.record];
    const double window = std::max(o.fit_window_min_s, p.fit_window_s);
    Segment f = s;
    const std::size_t len = std::size_t(window * p.fs);
    if (f.end - f.begin > len) f.end = f.begin + len;
    fit_segments.push_back(f);
  }
  {
    double full = 0, used = 0;
    for (std::size_t k = 0; k < d.train.size(); ++k)
      full += double(d.train[k].end - d.train[k].begin), used += double(fit_segments[k].end - fit_segments[k].begin);
    if (used < full)
      out.notes.push_back("output-error fits use the first " + std::to_string(int(std::round(100 * used / full))) +
                          "% of the training samples (" + std::to_string(int(d.preprocessing.fit_window_cycles)) +
                          " cycles of each record's tone or slowest substantial response component, at least " +
                          std::to_string(int(std::max(o.fit_window_min_s, d.preprocessing.fit_window_min_s))) +
                          " s per record), decimated to at most " + std::to_string(o.output_error.max_fit_samples) +
                          " samples per record; errors are computed on every sample");
  }
  std::vector<Segment> screen_segments;
  for (const Segment& f : fit_segments) {
    const PreparedRecord& p = d.prepared[f.record];
    Segment s = f;
    const std::size_t len = std::max(std::size_t(2.0 * p.fs), std::size_t(o.screen_window_fraction * double(f.end - f.begin)));
    if (s.end - s.begin > len) s.end = s.begin + len;
    screen_segments.push_back(s);
  }
  OutputErrorOptions screen_options = o.output_error;
  screen_options.max_fit_samples = o.screen_samples;
  screen_options.lm.max_iterations = o.screen_iterations;
  screen_options.lm.broyden_every = o.screen_iterations;
  screen_options.rtol = std::max(o.screen_rtol, o.output_error.rtol);
  screen_options.standard_errors = false;
  const EquationErrorData ee = equation_error_data(d, d.train);
  if (ee.samples.size() < 16) throw InvalidParameter("too few moving samples to identify from (the mass hardly moves)");

  auto refit = [&](Model m, const std::vector<std::size_t>& pinned, FittedModel<Model>& fm) {
    const auto scale = parameter_scales(m, ee);
    const OutputErrorFit fit = fit_output_error(m, d, fit_segments, scale, pinned, o.output_error);
    out.simulations += fit.simulations + long(d.size());
    fm.model = m;
    fm.standard_error = fit.standard_error;
    fm.parameters = detail::estimates(m, fit.standard_error);
    fm.train_cost = fit.cost;
    fm.residuals = fit.residuals;
    fm.inflation = fit.autocorrelation_inflation;
    fm.free_count = int(fit.free.size());
    fm.evaluation = evaluate(m, d, o.output_error.threads, 1e-7, o.output_error.method);
    fm.errors = fm.evaluation.errors;
  };
  auto bic_delta = [](const FittedModel<Model>& a, const FittedModel<Model>& b) {
    const double n = double(a.residuals) / std::max(1.0, a.inflation);
    return n * std::log(b.train_cost / a.train_cost) + double(b.free_count - a.free_count) * std::log(n);
  };
  // collinear parameters of a newly added law are pinned (the existing term already carries them)
  auto collinear = [&](const Model& m, std::size_t law) {
    std::vector<std::size_t> pinned;
    Model probe = m;
    EquationErrorProblem<Model> prob{probe, &ee, free_parameters(probe), probe.parameters()};
    Eigen::MatrixXd J;
    Eigen::VectorXd r;
    const Eigen::VectorXd q = prob.start();
    prob.residual(q, r);
    prob.jacobian(q, r, J);
    for (std::size_t a = 0; a < prob.free.size(); ++a) {
      const auto& pa = prob.info[prob.free[a]];
      if (pa.law != int(law) || pa.shape) continue;
      for (std::size_t b = 0; b < prob.free.size(); ++b) {
        const auto& pb = prob.info[prob.free[b]];
        if (pb.law == int(law)) continue;
        const double na = J.col(Eigen::Index(a)).norm(), nb = J.col(Eigen::Index(b)).norm();
        if (na > 0 && nb > 0 && std::abs(J.col(Eigen::Index(a)).dot(J.col(Eigen::Index(b)))) / (na * nb) > 0.995) {
          pinned.push_back(prob.free[a]);
          break;
        }
      }
    }
    return pinned;
  };
  auto shape_params = [&](const Model& m, std::size_t law) {
    std::vector<std::size_t> s;
    const auto info = m.parameters();
    for (std::size_t j = 0; j < info.size(); ++j)
      if (info[j].law == int(law) && info[j].shape) s.push_back(j);
    return s;
  };
  std::vector<std::size_t> pinned;   // parameters held at their value (collinear with others)

  // ---- the starting model ----
  Model m0;
  m0.m = d.m;
  m0.M = d.m;
  for (std::size_t i : start) m0.set_active(i, true);
  {
    std::vector<std::size_t> ms;
    for (std::size_t i : start) for (std::size_t j : shape_params(m0, i)) ms.push_back(j);
    fit_equation_error(m0, d, ee, pinned, ms);
  }
  refit(m0, pinned, out.before);
  FittedModel<Model> current = out.before;

  out.diagnosis_before = diagnose(current.model, d, current.evaluation);

  // ---- add effects while significant ----
  for (int round = 1; round <= o.max_effects; ++round) {
    // equation-error baseline of the current structure (same data, same criterion as the screen)
    Model base = current.model;
    const EquationErrorFit base_fit = fit_equation_error(base, d, ee, pinned);
    const Eigen::VectorXd residual_now = force_residual(current.model, ee);
    const double screen_base = output_error_cost(current.model, d, screen_segments, screen_options);
    struct Screen {
      std::size_t law;
      double reduction, ee_reduction, correlation;
      Model model;
      std::vector<std::size_t> pinned;
    };
    std::vector<Screen> screened;
    for (std::size_t c : candidates) {
      if (current.model.active(c)) continue;
      Model m = base;   // from the equation-error optimum of the current structure: the screen compares like with like
      m.set_active(c, true);
      std::vector<std::size_t> pin = pinned;
      for (std::size_t j : collinear(m, c)) pin.push_back(j);
      const auto shapes = shape_params(m, c);
      Model ee_best = m;
      const EquationErrorFit f = fit_equation_error(ee_best, d, ee, pin, shapes);
      const double ee_reduction = base_fit.cost > 0 ? 1.0 - f.cost / base_fit.cost : 0.0;
      const double corr = detail::correlation(residual_now, law_force_column(ee_best, c, ee));
      // Output-error starts: the current output-error values with the candidate's
      // equation-error parameters - at its equation-error optimum and, for a law
      // with one shape parameter, at every point of a data-scaled grid of that
      // shape (amplitudes by equation error at each). The equation error is
      // biased by the filter where the candidate matters most (velocity
      // reversals, displacement extremes), so the simulation picks the start.
      std::vector<Model> starts;
      auto with_candidate = [&](const Model& from_ee) {
        Model s0 = current.model;
        s0.set_active(c, true);
        const auto info_m = s0.parameters();
        auto p = s0.values();
        const auto pe = from_ee.values();
        for (std::size_t j = 0; j < info_m.size(); ++j)
          if (info_m[j].law == int(c)) p[j] = pe[j];
        s0.set_values(p);
        return s0;
      };
      starts.push_back(with_candidate(ee_best));
      // ... and the whole equation-error model: better when the current output-error
      // fit sits in a poor local minimum the missing effect pushed it into
      starts.push_back(ee_best);
      if (shapes.size() == 1) {
        const auto info_m = m.parameters();
        for (double g : shape_grid(ee)) {
          Model mg = m;
          mg.set_value(info_m[shapes[0]].name, g);
          std::vector<std::size_t> pin_g = pin;
          pin_g.push_back(shapes[0]);
          fit_equation_error(mg, d, ee, pin_g);
          starts.push_back(with_candidate(mg));
          starts.push_back(mg);
        }
      }
      // A shape start whose amplitudes the equation error left at zero (an effect it
      // cannot see) is scored after one output-error step in those amplitudes alone:
      // otherwise every shape value scores the same and the grid picks nothing.
      std::vector<std::size_t> amplitudes, others;
      {
        const auto info_m = m.parameters();
        for (std::size_t j = 0; j < info_m.size(); ++j) {
          const bool free_amp = info_m[j].law == int(c) && !info_m[j].shape &&
                                std::find(pin.begin(), pin.end(), j) == pin.end();
          (free_amp ? amplitudes : others).push_back(j);
        }
      }
      OutputErrorOptions probe_options = screen_options;
      probe_options.lm.max_iterations = 1;
      probe_options.lm.broyden_every = 0;
      const auto probe_scale = parameter_scales(m, ee);
      for (Model& s0 : starts) {
        if (shapes.size() != 1 || amplitudes.empty() || !s0.active(c)) continue;
        const auto p = s0.values();
        bool zero = true;
        for (std::size_t j : amplitudes) zero = zero && p[j] == 0.0;
        if (!zero || s0.M != current.model.M) continue;   // only the current-values variants
        try {
          const OutputErrorFit pf = fit_output_error(s0, d, screen_segments, probe_scale, others, probe_options);
          out.simulations += pf.simulations;
        } catch (const IntegrationError&) {
        }
      }
      double best_cost = std::numeric_limits<double>::infinity();
      Model start_model = starts.front();
      for (const Model& s0 : starts) {
        const double cost = output_error_cost(s0, d, screen_segments, screen_options);
        out.simulations += long(screen_segments.size());
        if (cost < best_cost) best_cost = cost, start_model = s0;
      }
      // a short output-error fit from the best start decides the ranking
      Model sm = start_model;
      double reduction = 0.0;
      try {
        const auto scale = parameter_scales(sm, ee);
        const OutputErrorFit sf = fit_output_error(sm, d, screen_segments, scale, pin, screen_options);
        out.simulations += sf.simulations;
        reduction = screen_base > 0 ? 1.0 - sf.cost / screen_base : 0.0;
      } catch (const IntegrationError&) {
        sm = start_model;
        reduction = std::isfinite(best_cost) && screen_base > 0 ? 1.0 - best_cost / screen_base : 0.0;
      }
      screened.push_back({c, reduction, ee_reduction, corr, sm, pin});
    }
    if (screened.empty()) break;
    std::sort(screened.begin(), screened.end(), [](const Screen& a, const Screen& b) { return a.reduction > b.reduction; });
    int best = -1;
    FittedModel<Model> best_fit;
    std::vector<std::size_t> best_pinned;
    std::vector<std::size_t> step_index;
    for (std::size_t k = 0; k < screened.size(); ++k) {
      Step st;
      st.step = round;
      st.action = "add";
      st.law = names[screened[k].law];
      st.screen_reduction_percent = 100 * screened[k].reduction;
      st.equation_error_reduction_percent = 100 * screened[k].ee_reduction;
      st.residual_correlation = screened[k].correlation;
      // a runner-up is refitted only when it is a look-alike of the leader (its short fit
      // explains at least `runner_up_fraction` of what the leader's does)
      const bool contender = k == 0 || screened[k].reduction >= o.runner_up_fraction * screened[0].reduction;
      if (int(k) < o.refit_per_step && contender && screened[k].reduction > o.min_screen_reduction) {
        // start: the short output-error fit of the screen
        Model m = screened[k].model;
        FittedModel<Model> fm;
        try {
          refit(m, screened[k].pinned, fm);
        } catch (const IntegrationError& e) {
          st.decision = std::string("rejected: the refitted model fails to simulate (") + e.what() + ")";
          out.steps.push_back(st);
          continue;
        }
        st.refit = true;
        st.errors = fm.errors;
        st.holdout_score = fm.score_holdout();
        st.delta_bic = bic_delta(current, fm);
        st.parameters = fm.parameters;
        if (best < 0 || fm.score_holdout() < best_fit.score_holdout()) {
          best = int(out.steps.size());
          best_fit = fm;
          best_pinned = screened[k].pinned;
        }
      } else {
        st.decision = "not refitted: a short output-error fit explains less than the refitted candidates";
      }
      step_index.push_back(out.steps.size());
      out.steps.push_back(st);
    }
    bool accepted = false;
    for (std::size_t idx : step_index) {
      Step& st = out.steps[idx];
      if (!st.refit) continue;
      const double gain = 1.0 - st.holdout_score / current.score_holdout();
      const bool significant = gain > o.min_holdout_improvement && st.delta_bic < 0;
      char buf[200];
      std::snprintf(buf, sizeof buf, "held-out error %+.1f%%, training BIC %+.1f", -100 * gain, st.delta_bic);
      if (int(idx) == best && significant) {
        st.accepted = true;
        st.decision = std::string("added: ") + buf;
        accepted = true;
      } else if (significant) {
        st.decision = std::string("rejected: another candidate explains more (") + buf + ")";
      } else {
        st.decision = std::string("rejected: not significant (") + buf + ")";
      }
    }
    if (!accepted) break;
    {
      // A candidate whose amplitudes all end within drop_sigmas standard errors of
      // zero did not earn its gain: the refit of the other parameters did (the
      // previous fit had not converged). Keep that refit without the candidate.
      const std::size_t law = std::size_t(Model::law_index(out.steps[std::size_t(best)].law));
      const auto info_b = best_fit.model.parameters();
      const auto p_b = best_fit.model.values();
      bool any = false, insignificant = true;
      for (std::size_t j = 0; j < info_b.size(); ++j) {
        if (info_b[j].law != int(law) || info_b[j].shape) continue;
        if (std::find(best_pinned.begin(), best_pinned.end(), j) != best_pinned.end()) continue;
        any = true;
        const double se = best_fit.standard_error[j];
        if (!(std::abs(p_b[j]) <= o.drop_sigmas * (std::isfinite(se) ? se : 0.0))) insignificant = false;
      }
      if (any && insignificant) {
        Step& st = out.steps[std::size_t(best)];
        st.accepted = false;
        st.decision = "rejected: its amplitudes are within " + std::to_string(o.drop_sigmas).substr(0, 3) +
                      " standard errors of zero (the gain came from refitting the others, kept without it)";
        Model m = best_fit.model;
        m.set_active(law, false);
        FittedModel<Model> fm;
        refit(m, pinned, fm);
        if (fm.score_holdout() < current.score_holdout()) current = fm;
        continue;
      }
    }
    out.effects_added.push_back(out.steps[std::size_t(best)].law);
    current = best_fit;
    pinned = best_pinned;
  }
  // ---- drop starting terms the data shows absent (tested on the final model, when the misfit
  // of a missing effect no longer inflates the standard errors) ----
  const auto info = current.model.parameters();
  const int drop_round = int(out.effects_added.size()) + 1;
  for (std::size_t law : start) {
    if (!current.model.active(law)) continue;
    bool absent = true, any = false;
    const auto p = current.model.values();
    for (std::size_t j = 0; j < info.size(); ++j) {
      if (info[j].law != int(law) || info[j].shape) continue;
      any = true;
      const double se = current.standard_error[j];
      if (!(std::abs(p[j]) <= o.drop_sigmas * (std::isfinite(se) ? se : 0.0)) && p[j] != 0.0) absent = false;
    }
    if (!any || !absent) continue;
    Step st;
    st.step = drop_round;
    st.action = "drop";
    st.law = names[law];
    Model m = current.model;
    m.set_active(law, false);
    FittedModel<Model> fm;
    refit(m, pinned, fm);
    st.refit = true;
    st.errors = fm.errors;
    st.holdout_score = fm.score_holdout();
    st.delta_bic = bic_delta(current, fm);
    st.parameters = fm.parameters;
    // keep the drop unless the held-out error clearly worsens
    st.accepted = fm.score_holdout() <= current.score_holdout() * (1.0 + 0.5 * o.min_holdout_improvement);
    st.decision = st.accepted ? "dropped: every amplitude within " + std::to_string(o.drop_sigmas).substr(0, 3) +
                                    " standard errors of zero and the held-out error does not worsen"
                              : "kept: its amplitude is insignificant but removing it worsens the held-out error";
    if (st.accepted) {
      out.terms_dropped.push_back(names[law]);
      current = fm;
    }
    out.steps.push_back(st);
  }
  out.after = current;
  out.diagnosis_after = diagnose(current.model, d, current.evaluation);
  out.unexplained_residual = out.diagnosis_after.residual_to_noise > o.unexplained_ratio;
  char rule[400];
  std::snprintf(rule, sizeof rule,
                "a candidate is kept when its held-out error falls by more than %.0f%% and the training BIC "
                "(n_eff ln cost + k ln n_eff, n_eff = residuals / autocorrelation inflation) falls; a starting "
                "term is dropped when all its amplitudes are within %.1f standard errors of zero; the residual "
                "is unexplained when its rms exceeds %.1f times the noise floor after the loop",
                100 * o.min_holdout_improvement, o.drop_sigmas, o.unexplained_ratio);
  out.rule = rule;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - clock0).count();
  return out;
}

}  // namespace nlh
